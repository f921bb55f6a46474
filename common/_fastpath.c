/* common._fastpath: the compiled hot path of every message hop (see common/fastpath.py).
 *
 * Codec: a message class's msgpack codec, built in Python from the class's field specs, so
 * the schema has one source, common/messages.py. decode() parses a msgpack map, checks every
 * field against its spec and builds the message straight into its slots; encode() writes
 * the message's map. Sender: Publisher.put. Receiver: Subscriber._on_sample. Window: the
 * ring of LatencyWindow. Each mirrors the Python code named, which stays the reference.
 *
 * The fast path only ever says yes: any payload it does not accept as it is (a wrong type,
 * NaN, a bound, a missing, repeated or unknown key, an integer where floats are sent, a
 * quaternion near the tolerance edge, trailing bytes) goes to the Python decoder it was
 * given, which decides every rejection and its reason. Likewise encode() hands any value it
 * does not write as it is (a numpy scalar, a list, a non-native array) to the Python encoder,
 * and the Receiver hands hooks, conflation and failures to the Subscriber's methods. So the
 * two paths can only differ in speed; tests/unit/test_fastpath.py holds them to that.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

/* The length checks below hold a 32-bit msgpack length, and 9 * that, in a Py_ssize_t. */
_Static_assert(sizeof(Py_ssize_t) >= 8, "common._fastpath needs a 64-bit build");

enum { K_INT, K_FLOAT, K_BOOL, K_STR, K_VEC, K_STRS, K_MAP };

#define MAX_FIELDS 32

typedef struct {
    const char *name;      /* UTF-8, owned by name_obj */
    Py_ssize_t name_len;
    PyObject *name_obj;
    PyObject *slot;        /* the member descriptor that stores the field's value */
    descrgetfunc slot_get;
    descrsetfunc slot_set;
    int kind;
    Py_ssize_t length;     /* exact element count of a vec, -1: any multiple of stride */
    Py_ssize_t stride;
    int quat;
    int has_lo, has_hi;
    double lo, hi;         /* float bounds (vec elements, float) */
    long long ilo, ihi;    /* int bounds, exact (common.messages clamps them to int64) */
    PyObject *choices;     /* frozenset of str, or NULL */
} Field;

typedef struct {
    PyObject_HEAD
    PyObject *cls;
    long long version;
    Py_ssize_t nfields;
    Field fields[MAX_FIELDS];
    PyTypeObject *wirefloats;
    PyTypeObject *ndarray;
    PyObject *post_init;   /* cls.__post_init__ or NULL */
    PyObject *fallback_decode;
    PyObject *fallback_encode;
    double quat_sq_lo, quat_sq_hi;
    int init_called, ready;  /* __init__ runs once, and only a finished one is used */
} Codec;

/* ------------------------------------------------------------------------ reading */

typedef struct {
    const unsigned char *p;
    const unsigned char *end;
} Reader;

static inline int need(Reader *r, Py_ssize_t n) { return r->end - r->p >= n; }

static inline uint16_t be16(const unsigned char *p) { return (uint16_t)((p[0] << 8) | p[1]); }
static inline uint32_t be32(const unsigned char *p) {
    return ((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | p[3];
}
static inline uint64_t be64(const unsigned char *p) {
    return ((uint64_t)be32(p) << 32) | be32(p + 4);
}

/* A container header: 0 with *n set, -1 if the next object is not that container. */
static int read_map_len(Reader *r, Py_ssize_t *n) {
    if (!need(r, 1)) return -1;
    unsigned char b = *r->p;
    if ((b & 0xf0) == 0x80) { *n = b & 0x0f; r->p += 1; return 0; }
    if (b == 0xde && need(r, 3)) { *n = be16(r->p + 1); r->p += 3; return 0; }
    if (b == 0xdf && need(r, 5)) { *n = be32(r->p + 1); r->p += 5; return 0; }
    return -1;
}

static int read_array_len(Reader *r, Py_ssize_t *n) {
    if (!need(r, 1)) return -1;
    unsigned char b = *r->p;
    if ((b & 0xf0) == 0x90) { *n = b & 0x0f; r->p += 1; return 0; }
    if (b == 0xdc && need(r, 3)) { *n = be16(r->p + 1); r->p += 3; return 0; }
    if (b == 0xdd && need(r, 5)) { *n = be32(r->p + 1); r->p += 5; return 0; }
    return -1;
}

static int read_str(Reader *r, const char **s, Py_ssize_t *n) {
    if (!need(r, 1)) return -1;
    unsigned char b = *r->p;
    Py_ssize_t len, head;
    if ((b & 0xe0) == 0xa0) { len = b & 0x1f; head = 1; }
    else if (b == 0xd9 && need(r, 2)) { len = r->p[1]; head = 2; }
    else if (b == 0xda && need(r, 3)) { len = be16(r->p + 1); head = 3; }
    else if (b == 0xdb && need(r, 5)) { len = be32(r->p + 1); head = 5; }
    else return -1;
    if (!need(r, head + len)) return -1;
    *s = (const char *)r->p + head;
    *n = len;
    r->p += head + len;
    return 0;
}

/* An integer: 1 with *v set (fits int64), 2 with *u set (above INT64_MAX), -1 otherwise. */
static int read_int(Reader *r, long long *v, unsigned long long *u) {
    if (!need(r, 1)) return -1;
    unsigned char b = *r->p;
    if (b <= 0x7f) { *v = b; r->p += 1; return 1; }
    if (b >= 0xe0) { *v = (signed char)b; r->p += 1; return 1; }
    switch (b) {
    case 0xcc: if (!need(r, 2)) return -1; *v = r->p[1]; r->p += 2; return 1;
    case 0xcd: if (!need(r, 3)) return -1; *v = be16(r->p + 1); r->p += 3; return 1;
    case 0xce: if (!need(r, 5)) return -1; *v = be32(r->p + 1); r->p += 5; return 1;
    case 0xcf: {
        if (!need(r, 9)) return -1;
        uint64_t x = be64(r->p + 1);
        r->p += 9;
        if (x > (uint64_t)INT64_MAX) { *u = x; return 2; }
        *v = (long long)x;
        return 1;
    }
    case 0xd0: if (!need(r, 2)) return -1; *v = (int8_t)r->p[1]; r->p += 2; return 1;
    case 0xd1: if (!need(r, 3)) return -1; *v = (int16_t)be16(r->p + 1); r->p += 3; return 1;
    case 0xd2: if (!need(r, 5)) return -1; *v = (int32_t)be32(r->p + 1); r->p += 5; return 1;
    case 0xd3: if (!need(r, 9)) return -1; *v = (int64_t)be64(r->p + 1); r->p += 9; return 1;
    default: return -1;
    }
}

/* A float32 or float64 (not an integer: those take the Python path). */
static int read_float(Reader *r, double *d) {
    if (!need(r, 1)) return -1;
    unsigned char b = *r->p;
    if (b == 0xcb && need(r, 9)) {
        uint64_t x = be64(r->p + 1);
        memcpy(d, &x, 8);
        r->p += 9;
        return 0;
    }
    if (b == 0xca && need(r, 5)) {
        uint32_t x = be32(r->p + 1);
        float f;
        memcpy(&f, &x, 4);
        *d = (double)f;
        r->p += 5;
        return 0;
    }
    return -1;
}

/* --------------------------------------------------------------- field values */

/* Each reader returns a new reference, or NULL: with an exception set only for a real
 * error (memory); without one for "not accepted here, ask the Python decoder". */

static PyObject *read_bool(Reader *r) {
    if (!need(r, 1) || (*r->p != 0xc2 && *r->p != 0xc3)) return NULL;
    PyObject *value = *r->p == 0xc3 ? Py_True : Py_False;
    r->p += 1;
    Py_INCREF(value);
    return value;
}

static PyObject *read_int_field(Reader *r, const Field *f) {
    long long v;
    unsigned long long u;
    int got = read_int(r, &v, &u);
    if (got == 1) {
        if ((f->has_lo && v < f->ilo) || (f->has_hi && v > f->ihi)) return NULL;
        return PyLong_FromLongLong(v);
    }
    if (got == 2) {
        if (f->has_hi) return NULL;  /* int bounds are int64: above any of them */
        return PyLong_FromUnsignedLongLong(u);
    }
    return NULL;
}

static inline int float_ok(const Field *f, double d) {
    return isfinite(d) && !(f->has_lo && d < f->lo) && !(f->has_hi && d > f->hi);
}

static PyObject *read_float_field(Reader *r, const Field *f) {
    double d;
    if (read_float(r, &d) < 0 || !float_ok(f, d)) return NULL;
    return PyFloat_FromDouble(d);
}

static PyObject *read_str_value(Reader *r) {
    const char *s;
    Py_ssize_t n;
    if (read_str(r, &s, &n) < 0) return NULL;
    PyObject *str = PyUnicode_DecodeUTF8(s, n, NULL);
    if (str == NULL && PyErr_ExceptionMatches(PyExc_UnicodeDecodeError)) PyErr_Clear();
    return str;
}

static PyObject *read_str_field(Reader *r, const Field *f) {
    PyObject *str = read_str_value(r);
    if (str == NULL || f->choices == NULL) return str;
    int known = PySet_Contains(f->choices, str);
    if (known == 1) return str;
    Py_DECREF(str);
    return NULL;  /* -1 (an error) cannot happen for a str in a frozenset of str */
}

static PyObject *read_vec_field(Codec *c, Reader *r, const Field *f) {
    Py_ssize_t n;
    if (read_array_len(r, &n) < 0) return NULL;
    /* an empty vector is a numpy array on the Python path: leave it to that path */
    if (n == 0 || (f->length >= 0 && n != f->length) || (f->stride > 1 && n % f->stride)
        || !need(r, 5 * n))  /* 5 bytes a float at least: a lying header allocates nothing */
        return NULL;
    PyTypeObject *wf = c->wirefloats;
    PyObject *out = wf->tp_alloc(wf, 0);
    if (out == NULL) return NULL;
    PyObject **items = PyMem_New(PyObject *, n);
    if (items == NULL) { Py_DECREF(out); return PyErr_NoMemory(); }
    double q[4];
    Py_ssize_t i = 0;
    for (; i < n; i++) {
        double d;
        if (read_float(r, &d) < 0 || !float_ok(f, d)) goto refuse;
        if (f->quat) {
            q[i & 3] = d;
            if ((i & 3) == 3) {
                double sq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
                if (!(c->quat_sq_lo < sq && sq < c->quat_sq_hi)) goto refuse;
            }
        }
        items[i] = PyFloat_FromDouble(d);
        if (items[i] == NULL) goto refuse;
    }
    /* hand the filled array to the list (WireFloats is a list subclass without slots) */
    PyListObject *list = (PyListObject *)out;
    list->ob_item = items;
    list->allocated = n;
    Py_SET_SIZE(list, n);
    return out;
refuse:
    for (Py_ssize_t k = 0; k < i; k++) Py_DECREF(items[k]);
    PyMem_Free(items);
    Py_DECREF(out);
    return NULL;
}

static PyObject *read_strs_field(Reader *r) {
    Py_ssize_t n;
    if (read_array_len(r, &n) < 0 || !need(r, n)) return NULL;
    PyObject *out = PyList_New(n);
    if (out == NULL) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *s = read_str_value(r);
        if (s == NULL) { Py_DECREF(out); return NULL; }
        PyList_SET_ITEM(out, i, s);
    }
    return out;
}

static PyObject *read_map_field(Reader *r) {
    Py_ssize_t n;
    if (read_map_len(r, &n) < 0 || !need(r, 2 * n)) return NULL;
    PyObject *out = PyDict_New();
    if (out == NULL) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *key = read_str_value(r);
        if (key == NULL) { Py_DECREF(out); return NULL; }
        PyObject *value = NULL;
        if (need(r, 1)) {
            unsigned char b = *r->p;
            if (b == 0xc2 || b == 0xc3) {
                value = read_bool(r);
            } else if (b == 0xca || b == 0xcb) {
                double d;
                if (read_float(r, &d) == 0 && isfinite(d)) value = PyFloat_FromDouble(d);
            } else if ((b & 0xe0) == 0xa0 || (b >= 0xd9 && b <= 0xdb)) {
                value = read_str_value(r);
            } else {
                long long v;
                unsigned long long u;
                int got = read_int(r, &v, &u);
                if (got == 1) value = PyLong_FromLongLong(v);
                else if (got == 2) value = PyLong_FromUnsignedLongLong(u);
            }
        }
        int stored = -1;
        if (value != NULL && PyDict_Contains(out, key) == 0)  /* a repeated key: Python says */
            stored = PyDict_SetItem(out, key, value);
        Py_DECREF(key);
        Py_XDECREF(value);
        if (stored < 0) { Py_DECREF(out); return NULL; }
    }
    return out;
}

/* ------------------------------------------------------------------------- decode */

static PyObject *fallback_decode(Codec *c, PyObject *payload) {
    return PyObject_CallOneArg(c->fallback_decode, payload);
}

static int find_field(const Codec *c, const char *key, Py_ssize_t n) {
    for (Py_ssize_t i = 0; i < c->nfields; i++) {
        const Field *f = &c->fields[i];
        if (f->name_len == n && memcmp(f->name, key, (size_t)n) == 0) return (int)i;
    }
    return -1;
}

/* Parse the payload into values[]: 0 when every field is there and accepted, -1 otherwise
 * (with an exception set only for a real error). */
static int parse(Codec *c, Reader *r, PyObject **values) {
    Py_ssize_t entries;
    int have_version = 0;
    if (read_map_len(r, &entries) < 0) return -1;
    for (Py_ssize_t e = 0; e < entries; e++) {
        const char *key;
        Py_ssize_t key_len;
        if (read_str(r, &key, &key_len) < 0) return -1;
        if (key_len == 1 && key[0] == 'v') {
            long long v;
            unsigned long long u;
            if (have_version || read_int(r, &v, &u) != 1 || v != c->version) return -1;
            have_version = 1;
            continue;
        }
        /* an unknown key (a newer schema's field): the checkers validate its value as msgpack
         * and ignore it; that rare case is theirs */
        int i = find_field(c, key, key_len);
        if (i < 0) return -1;
        if (values[i] != NULL) return -1;  /* a repeated key */
        const Field *f = &c->fields[i];
        PyObject *value = NULL;
        switch (f->kind) {
        case K_INT: value = read_int_field(r, f); break;
        case K_FLOAT: value = read_float_field(r, f); break;
        case K_BOOL: value = read_bool(r); break;
        case K_STR: value = read_str_field(r, f); break;
        case K_VEC: value = read_vec_field(c, r, f); break;
        case K_STRS: value = read_strs_field(r); break;
        case K_MAP: value = read_map_field(r); break;
        }
        if (value == NULL) return -1;
        values[i] = value;
    }
    if (!have_version || r->p != r->end) return -1;
    for (Py_ssize_t i = 0; i < c->nfields; i++)
        if (values[i] == NULL) return -1;
    return 0;
}

static PyObject *not_ready(const char *what) {
    PyErr_Format(PyExc_RuntimeError, "%s used before __init__", what);
    return NULL;
}

static PyObject *Codec_decode(Codec *c, PyObject *payload) {
    if (!c->ready) return not_ready("Codec");
    Py_buffer view;
    if (PyObject_GetBuffer(payload, &view, PyBUF_SIMPLE) < 0) {
        PyErr_Clear();
        return fallback_decode(c, payload);
    }
    PyObject *values[MAX_FIELDS] = {NULL};
    Reader r = {(const unsigned char *)view.buf, (const unsigned char *)view.buf + view.len};
    int parsed = parse(c, &r, values);
    PyBuffer_Release(&view);
    PyObject *msg = NULL;
    if (parsed == 0) {
        PyTypeObject *type = (PyTypeObject *)c->cls;  /* object.__new__(cls), without the call */
        msg = type->tp_alloc(type, 0);
        for (Py_ssize_t i = 0; msg != NULL && i < c->nfields; i++) {
            const Field *f = &c->fields[i];
            if (f->slot_set(f->slot, msg, values[i]) < 0) Py_CLEAR(msg);
        }
    }
    for (Py_ssize_t i = 0; i < c->nfields; i++) Py_XDECREF(values[i]);
    if (msg == NULL) {
        if (PyErr_Occurred()) return NULL;
        return fallback_decode(c, payload);
    }
    if (c->post_init != NULL) {  /* its MessageError is the rejection, as on the Python path */
        PyObject *res = PyObject_CallOneArg(c->post_init, msg);
        if (res == NULL) { Py_DECREF(msg); return NULL; }
        Py_DECREF(res);
    }
    return msg;
}

/* ------------------------------------------------------------------------- writing */

typedef struct {
    char *buf;
    Py_ssize_t len, cap;
    char inline_buf[1024];
} Writer;

static int grow(Writer *w, Py_ssize_t extra) {
    if (w->len + extra <= w->cap) return 0;
    Py_ssize_t cap = w->cap * 2;
    while (cap < w->len + extra) cap *= 2;
    char *buf;
    if (w->buf == w->inline_buf) {
        buf = PyMem_Malloc((size_t)cap);
        if (buf != NULL) memcpy(buf, w->buf, (size_t)w->len);
    } else {
        buf = PyMem_Realloc(w->buf, (size_t)cap);
    }
    if (buf == NULL) { PyErr_NoMemory(); return -1; }
    w->buf = buf;
    w->cap = cap;
    return 0;
}

static inline void put_be16(char *p, uint16_t x) { p[0] = (char)(x >> 8); p[1] = (char)x; }
static inline void put_be32(char *p, uint32_t x) {
    p[0] = (char)(x >> 24); p[1] = (char)(x >> 16); p[2] = (char)(x >> 8); p[3] = (char)x;
}
static inline void put_be64(char *p, uint64_t x) { put_be32(p, (uint32_t)(x >> 32)); put_be32(p + 4, (uint32_t)x); }

static int write_bytes(Writer *w, const char *s, Py_ssize_t n) {
    if (grow(w, n) < 0) return -1;
    memcpy(w->buf + w->len, s, (size_t)n);
    w->len += n;
    return 0;
}

/* Containers and strings: the smallest header msgpack allows, as msgspec and msgpack write. */
static int write_header(Writer *w, Py_ssize_t n, unsigned char fix, Py_ssize_t fix_max,
                        unsigned char b8, unsigned char b16, unsigned char b32) {
    if (grow(w, 5) < 0) return -1;
    char *p = w->buf + w->len;
    if (n <= fix_max) { p[0] = (char)(fix | n); w->len += 1; }
    else if (b8 && n <= 0xff) { p[0] = (char)b8; p[1] = (char)n; w->len += 2; }
    else if (n <= 0xffff) { p[0] = (char)b16; put_be16(p + 1, (uint16_t)n); w->len += 3; }
    else { p[0] = (char)b32; put_be32(p + 1, (uint32_t)n); w->len += 5; }
    return 0;
}

static int write_map_header(Writer *w, Py_ssize_t n) { return write_header(w, n, 0x80, 15, 0, 0xde, 0xdf); }
static int write_array_header(Writer *w, Py_ssize_t n) { return write_header(w, n, 0x90, 15, 0, 0xdc, 0xdd); }

static int write_str(Writer *w, const char *s, Py_ssize_t n) {
    if (write_header(w, n, 0xa0, 31, 0xd9, 0xda, 0xdb) < 0) return -1;
    return write_bytes(w, s, n);
}

static int write_bool(Writer *w, PyObject *value) {
    return write_bytes(w, value == Py_True ? "\xc3" : "\xc2", 1);
}

static int write_double(Writer *w, double d) {
    if (grow(w, 9) < 0) return -1;
    uint64_t x;
    memcpy(&x, &d, 8);
    w->buf[w->len] = (char)0xcb;
    put_be64(w->buf + w->len + 1, x);
    w->len += 9;
    return 0;
}

static int write_signed(Writer *w, long long v) {
    if (grow(w, 9) < 0) return -1;
    char *p = w->buf + w->len;
    if (v >= 0) {
        if (v <= 0x7f) { p[0] = (char)v; w->len += 1; }
        else if (v <= 0xff) { p[0] = (char)0xcc; p[1] = (char)v; w->len += 2; }
        else if (v <= 0xffff) { p[0] = (char)0xcd; put_be16(p + 1, (uint16_t)v); w->len += 3; }
        else if (v <= 0xffffffffLL) { p[0] = (char)0xce; put_be32(p + 1, (uint32_t)v); w->len += 5; }
        else { p[0] = (char)0xcf; put_be64(p + 1, (uint64_t)v); w->len += 9; }
    } else {
        if (v >= -32) { p[0] = (char)(int8_t)v; w->len += 1; }
        else if (v >= -128) { p[0] = (char)0xd0; p[1] = (char)(int8_t)v; w->len += 2; }
        else if (v >= -32768) { p[0] = (char)0xd1; put_be16(p + 1, (uint16_t)(int16_t)v); w->len += 3; }
        else if (v >= INT32_MIN) { p[0] = (char)0xd2; put_be32(p + 1, (uint32_t)(int32_t)v); w->len += 5; }
        else { p[0] = (char)0xd3; put_be64(p + 1, (uint64_t)v); w->len += 9; }
    }
    return 0;
}

/* 0 written, 1 "not written as it is: ask the Python encoder", -1 error. */
static int write_pylong(Writer *w, PyObject *value) {
    int overflow;
    long long v = PyLong_AsLongLongAndOverflow(value, &overflow);
    if (v == -1 && PyErr_Occurred()) return -1;
    if (!overflow) return write_signed(w, v);
    if (overflow < 0) return 1;
    unsigned long long u = PyLong_AsUnsignedLongLong(value);
    if (u == (unsigned long long)-1 && PyErr_Occurred()) { PyErr_Clear(); return 1; }
    if (grow(w, 9) < 0) return -1;
    w->buf[w->len] = (char)0xcf;
    put_be64(w->buf + w->len + 1, u);
    w->len += 9;
    return 0;
}

static int write_pystr(Writer *w, PyObject *value) {
    Py_ssize_t n;
    const char *s = PyUnicode_AsUTF8AndSize(value, &n);
    if (s == NULL) { PyErr_Clear(); return 1; }  /* a lone surrogate: the Python path says */
    return write_str(w, s, n);
}

/* The writers below write as they check: a value not written as it is (status 1) makes
 * Codec_encode drop the whole buffer and ask the Python encoder, so nothing half-written
 * is ever sent. None of them runs Python code, so nothing changes under them meanwhile. */

static int write_vec(Codec *c, Writer *w, PyObject *value) {
    PyTypeObject *t = Py_TYPE(value);
    if (t == c->wirefloats) {
        Py_ssize_t n = PyList_GET_SIZE(value);
        if (write_array_header(w, n) < 0 || grow(w, 9 * n) < 0) return -1;
        for (Py_ssize_t i = 0; i < n; i++) {
            PyObject *item = PyList_GET_ITEM(value, i);
            if (!PyFloat_CheckExact(item)) return 1;
            write_double(w, PyFloat_AS_DOUBLE(item));
        }
        return 0;
    }
    if (t != c->ndarray) return 1;
    Py_buffer view;
    if (PyObject_GetBuffer(value, &view, PyBUF_STRIDES | PyBUF_FORMAT) < 0) { PyErr_Clear(); return 1; }
    int status = 1;
    if (view.ndim == 1 && view.itemsize == 8 && view.format != NULL && strcmp(view.format, "d") == 0) {
        Py_ssize_t n = view.shape[0], stride = view.strides[0];
        status = (write_array_header(w, n) < 0 || grow(w, 9 * n) < 0) ? -1 : 0;
        const char *p = (const char *)view.buf;
        for (Py_ssize_t i = 0; status == 0 && i < n; i++, p += stride) {
            double d;
            memcpy(&d, p, 8);
            write_double(w, d);
        }
    }
    PyBuffer_Release(&view);
    return status;
}

static int write_strs(Writer *w, PyObject *value) {
    if (!PyList_CheckExact(value)) return 1;
    Py_ssize_t n = PyList_GET_SIZE(value);
    if (write_array_header(w, n) < 0) return -1;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = PyList_GET_ITEM(value, i);
        int status = PyUnicode_CheckExact(item) ? write_pystr(w, item) : 1;
        if (status) return status;
    }
    return 0;
}

static int write_map(Writer *w, PyObject *value) {
    if (!PyDict_CheckExact(value)) return 1;
    if (write_map_header(w, PyDict_GET_SIZE(value)) < 0) return -1;
    Py_ssize_t pos = 0;
    PyObject *k, *v;
    while (PyDict_Next(value, &pos, &k, &v)) {
        int status = PyUnicode_CheckExact(k) ? write_pystr(w, k) : 1;
        if (status == 0) {
            if (v == Py_True || v == Py_False) status = write_bool(w, v);
            else if (PyLong_CheckExact(v)) status = write_pylong(w, v);
            else if (PyFloat_CheckExact(v)) status = write_double(w, PyFloat_AS_DOUBLE(v));
            else if (PyUnicode_CheckExact(v)) status = write_pystr(w, v);
            else status = 1;
        }
        if (status) return status;
    }
    return 0;
}

static int write_field(Codec *c, Writer *w, const Field *f, PyObject *value) {
    switch (f->kind) {
    case K_INT: return PyLong_CheckExact(value) ? write_pylong(w, value) : 1;
    case K_FLOAT: return PyFloat_CheckExact(value) ? write_double(w, PyFloat_AS_DOUBLE(value)) : 1;
    case K_BOOL: return (value == Py_True || value == Py_False) ? write_bool(w, value) : 1;
    case K_STR: return PyUnicode_CheckExact(value) ? write_pystr(w, value) : 1;
    case K_VEC: return write_vec(c, w, value);
    case K_STRS: return write_strs(w, value);
    case K_MAP: return write_map(w, value);
    }
    return 1;
}

static PyObject *Codec_encode(Codec *c, PyObject *msg) {
    if (!c->ready) return not_ready("Codec");
    Writer w;
    w.buf = w.inline_buf;
    w.len = 0;
    w.cap = (Py_ssize_t)sizeof(w.inline_buf);
    int status = write_map_header(&w, c->nfields + 1);
    if (status == 0) status = write_str(&w, "v", 1);
    if (status == 0) status = write_signed(&w, c->version);
    for (Py_ssize_t i = 0; status == 0 && i < c->nfields; i++) {
        const Field *f = &c->fields[i];
        PyObject *value = f->slot_get(f->slot, msg, (PyObject *)Py_TYPE(msg));
        if (value == NULL) { status = -1; break; }  /* an unset slot: AttributeError, as in Python */
        status = write_str(&w, f->name, f->name_len);
        if (status == 0) status = write_field(c, &w, f, value);
        Py_DECREF(value);
    }
    PyObject *out = NULL;
    if (status == 0) out = PyBytes_FromStringAndSize(w.buf, w.len);
    if (w.buf != w.inline_buf) PyMem_Free(w.buf);
    if (status > 0) return PyObject_CallOneArg(c->fallback_encode, msg);
    return out;
}

/* ------------------------------------------------------------------------- type */

static void Codec_dealloc(Codec *c) {
    for (Py_ssize_t i = 0; i < c->nfields; i++) {
        Py_XDECREF(c->fields[i].name_obj);
        Py_XDECREF(c->fields[i].slot);
        Py_XDECREF(c->fields[i].choices);
    }
    Py_XDECREF(c->cls);
    Py_XDECREF(c->wirefloats);
    Py_XDECREF(c->ndarray);
    Py_XDECREF(c->post_init);
    Py_XDECREF(c->fallback_decode);
    Py_XDECREF(c->fallback_encode);
    Py_TYPE(c)->tp_free((PyObject *)c);
}

static int optional_double(PyObject *obj, int *has, double *out) {
    *has = obj != Py_None;
    if (!*has) return 0;
    *out = PyFloat_AsDouble(obj);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int optional_ll(PyObject *obj, int *has, long long *out) {
    *has = obj != Py_None;
    if (!*has) return 0;
    if (!PyLong_Check(obj)) {
        PyErr_SetString(PyExc_TypeError, "an int field's bounds must be ints");
        return -1;
    }
    *out = PyLong_AsLongLong(obj);
    return (*out == -1 && PyErr_Occurred()) ? -1 : 0;
}

static const char *KIND_NAMES[] = {"int", "float", "bool", "str", "vec", "strs", "map"};

/* Codec(cls, version, fields, wirefloats, ndarray, post_init, fallback_decode,
 *       fallback_encode, quat_sq_lo, quat_sq_hi)
 * fields: a tuple of (name, kind, length|None, stride, quat, lo|None, hi|None,
 *         choices|None, slot) with kind one of KIND_NAMES. A quaternion is accepted here when
 *         its squared norm lies strictly between quat_sq_lo and quat_sq_hi. */
static int Codec_init(Codec *c, PyObject *args, PyObject *kwargs) {
    PyObject *cls, *fields, *wirefloats, *ndarray, *post_init, *dec, *enc;
    long long version;
    static char *names[] = {"cls", "version", "fields", "wirefloats", "ndarray",
                            "post_init", "fallback_decode", "fallback_encode", "quat_sq_lo",
                            "quat_sq_hi", NULL};
    if (c->init_called) {
        PyErr_SetString(PyExc_TypeError, "a Codec is initialised once");
        return -1;
    }
    c->init_called = 1;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O!LO!O!O!OOOdd", names, &PyType_Type, &cls, &version,
                                     &PyTuple_Type, &fields, &PyType_Type, &wirefloats,
                                     &PyType_Type, &ndarray, &post_init, &dec, &enc,
                                     &c->quat_sq_lo, &c->quat_sq_hi))
        return -1;
    if (!PyType_IsSubtype((PyTypeObject *)wirefloats, &PyList_Type)) {
        PyErr_SetString(PyExc_TypeError, "wirefloats must be a list subclass");
        return -1;
    }
    Py_ssize_t n = PyTuple_GET_SIZE(fields);
    if (n > MAX_FIELDS) {
        PyErr_Format(PyExc_ValueError, "at most %d fields per message, got %zd", MAX_FIELDS, n);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        Field *f = &c->fields[i];
        PyObject *name, *kind, *length, *lo, *hi, *choices, *slot;
        Py_ssize_t stride;
        int quat;
        if (!PyArg_ParseTuple(PyTuple_GET_ITEM(fields, i), "UUOnpOOOO;a field is (name, kind, "
                              "length, stride, quat, lo, hi, choices, slot)", &name, &kind, &length, &stride, &quat, &lo, &hi, &choices, &slot))
            return -1;
        c->nfields = i + 1;  /* from here on dealloc releases this field */
        Py_INCREF(name);
        f->name_obj = name;
        f->name = PyUnicode_AsUTF8AndSize(name, &f->name_len);
        if (f->name == NULL) return -1;
        f->kind = -1;
        for (int k = 0; k < (int)(sizeof(KIND_NAMES) / sizeof(*KIND_NAMES)); k++)
            if (PyUnicode_CompareWithASCIIString(kind, KIND_NAMES[k]) == 0) f->kind = k;
        if (f->kind < 0) {
            PyErr_Format(PyExc_ValueError, "field %U: unknown kind %R", name, kind);
            return -1;
        }
        f->length = length == Py_None ? -1 : PyLong_AsSsize_t(length);
        if (f->length == -1 && PyErr_Occurred()) return -1;
        f->stride = stride < 1 ? 1 : stride;
        f->quat = quat;
        if (f->kind == K_INT) {  /* exact int bounds (int64), made by common.messages */
            if (optional_ll(lo, &f->has_lo, &f->ilo) < 0) return -1;
            if (optional_ll(hi, &f->has_hi, &f->ihi) < 0) return -1;
        } else {
            if (optional_double(lo, &f->has_lo, &f->lo) < 0) return -1;
            if (optional_double(hi, &f->has_hi, &f->hi) < 0) return -1;
        }
        if (choices != Py_None) {
            if (!PyFrozenSet_CheckExact(choices)) {
                PyErr_Format(PyExc_TypeError, "field %U: choices must be a frozenset", name);
                return -1;
            }
            Py_INCREF(choices);
            f->choices = choices;
        }
        descrgetfunc get = Py_TYPE(slot)->tp_descr_get;
        descrsetfunc set = Py_TYPE(slot)->tp_descr_set;
        if (get == NULL || set == NULL) {
            PyErr_Format(PyExc_TypeError, "field %U: slot must be a data descriptor", name);
            return -1;
        }
        Py_INCREF(slot);
        f->slot = slot;
        f->slot_get = get;
        f->slot_set = set;
    }
    c->nfields = n;
    c->version = version;
    Py_INCREF(cls); c->cls = cls;
    Py_INCREF(wirefloats); c->wirefloats = (PyTypeObject *)wirefloats;
    Py_INCREF(ndarray); c->ndarray = (PyTypeObject *)ndarray;
    if (post_init != Py_None) { Py_INCREF(post_init); c->post_init = post_init; }
    Py_INCREF(dec); c->fallback_decode = dec;
    Py_INCREF(enc); c->fallback_encode = enc;
    c->ready = 1;
    return 0;
}

static PyMethodDef Codec_methods[] = {
    {"decode", (PyCFunction)Codec_decode, METH_O,
     "decode(payload) -> message: the fast path, else the Python decoder's answer"},
    {"encode", (PyCFunction)Codec_encode, METH_O,
     "encode(message) -> bytes: the fast path, else the Python encoder's answer"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject CodecType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "common._fastpath.Codec",
    .tp_basicsize = sizeof(Codec),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "The compiled codec of one message class (built by common.messages).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Codec_init,
    .tp_dealloc = (destructor)Codec_dealloc,
    .tp_methods = Codec_methods,
};

/* ======================================================================== clocks */

static inline long long realtime_ns(void) {  /* time.time_ns() */
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static inline double monotonic_s(void) {  /* time.monotonic() */
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* ======================================================================== Window */

/* The ring of common.transport.metrics.LatencyWindow: the last `size` durations [ms], how
 * many were ever recorded and the largest. The Python subclass adds the percentiles. */
typedef struct {
    PyObject_HEAD
    double *buf;
    Py_ssize_t size, n, i;
    long long count;
    double max_ms;
} Window;

static PyTypeObject WindowType;

static int Window_init(Window *w, PyObject *args, PyObject *kwargs) {
    Py_ssize_t size = 4096;
    static char *names[] = {"size", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "|n", names, &size)) return -1;
    if (size < 1) {
        PyErr_Format(PyExc_ValueError, "a latency window holds at least 1 sample, not %zd", size);
        return -1;
    }
    double *buf = PyMem_New(double, size);
    if (buf == NULL) { PyErr_NoMemory(); return -1; }
    PyMem_Free(w->buf);
    w->buf = buf;
    w->size = size;
    w->n = w->i = 0;
    w->count = 0;
    w->max_ms = 0.0;
    return 0;
}

static inline int window_record(Window *w, double value_ms) {
    if (w->buf == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "latency window used before __init__");
        return -1;
    }
    w->buf[w->i] = value_ms;
    if (++w->i == w->size) w->i = 0;
    if (w->n < w->size) w->n++;
    w->count++;
    if (value_ms > w->max_ms) w->max_ms = value_ms;
    return 0;
}

static PyObject *Window_record(Window *w, PyObject *value) {
    double v = PyFloat_AsDouble(value);
    if (v == -1.0 && PyErr_Occurred()) return NULL;
    if (window_record(w, v) < 0) return NULL;
    Py_RETURN_NONE;
}

static PyObject *Window_samples(Window *w, PyObject *Py_UNUSED(ignored)) {
    PyObject *out = PyList_New(w->n);
    if (out == NULL) return NULL;
    for (Py_ssize_t k = 0; k < w->n; k++) {
        PyObject *f = PyFloat_FromDouble(w->buf[k]);
        if (f == NULL) { Py_DECREF(out); return NULL; }
        PyList_SET_ITEM(out, k, f);
    }
    return out;
}

static PyObject *Window_get_count(Window *w, void *Py_UNUSED(closure)) { return PyLong_FromLongLong(w->count); }
static PyObject *Window_get_max(Window *w, void *Py_UNUSED(closure)) { return PyFloat_FromDouble(w->max_ms); }

static void Window_dealloc(Window *w) {
    PyMem_Free(w->buf);
    Py_TYPE(w)->tp_free((PyObject *)w);
}

static PyMethodDef Window_methods[] = {
    {"record", (PyCFunction)Window_record, METH_O, "record(value_ms): add one duration [ms]"},
    {"samples", (PyCFunction)Window_samples, METH_NOARGS, "samples() -> the recorded window [ms]"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef Window_getset[] = {
    {"count", (getter)Window_get_count, NULL, "samples ever recorded", NULL},
    {"max_ms", (getter)Window_get_max, NULL, "the largest sample ever recorded [ms]", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject WindowType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "common._fastpath.Window",
    .tp_basicsize = sizeof(Window),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_BASETYPE,
    .tp_doc = "Window(size=4096): a ring of the last size durations [ms].",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Window_init,
    .tp_dealloc = (destructor)Window_dealloc,
    .tp_methods = Window_methods,
    .tp_getset = Window_getset,
};

/* ======================================================================== Sender */

/* Publisher.put of common/transport/pubsub.py, compiled: stamp seq, t_ns and src_t_ns,
 * encode, hand the bytes to the Zenoh publisher. It runs with the GIL held up to that call,
 * so the stamping and the count need no lock. */
typedef struct {
    PyObject_HEAD
    PyObject *key;
    PyTypeObject *msg_type;
    PyObject *encode;     /* exactly msg_type's encoder */
    PyObject *put;        /* the Zenoh publisher's put */
    PyObject *seq_slot, *t_slot, *src_slot;
    long long seq;
    long long published;  /* "value": the publisher's counter handle */
    int init_called, ready;
} Sender;

static PyObject *str_encode;  /* interned names, set at module init */
static PyObject *str_payload, *str_to_bytes, *str_src_t_ns, *str_latest, *str_latest_rx_s;
static PyObject *str_rejected, *str_handler_failed, *str_acquire, *str_release;

static int set_slot(PyObject *slot, PyObject *obj, PyObject *value) {
    return Py_TYPE(slot)->tp_descr_set(slot, obj, value);
}

static PyObject *Sender_put(Sender *s, PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames) {
    if (!s->ready) return not_ready("Sender");
    PyObject *msg = NULL, *src = Py_None;
    Py_ssize_t nkw = kwnames == NULL ? 0 : PyTuple_GET_SIZE(kwnames);
    if (nargs + nkw < 1 || nargs + nkw > 2) {
        PyErr_SetString(PyExc_TypeError, "put(msg, src_t_ns=None)");
        return NULL;
    }
    if (nargs >= 1) msg = args[0];
    if (nargs == 2) src = args[1];
    for (Py_ssize_t k = 0; k < nkw; k++) {
        PyObject *name = PyTuple_GET_ITEM(kwnames, k), *value = args[nargs + k];
        if (PyUnicode_CompareWithASCIIString(name, "src_t_ns") == 0 && nargs < 2) src = value;
        else if (PyUnicode_CompareWithASCIIString(name, "msg") == 0 && nargs < 1) msg = value;
        else {
            PyErr_Format(PyExc_TypeError, "put() got an unexpected keyword argument %R", name);
            return NULL;
        }
    }
    if (msg == NULL) {
        PyErr_SetString(PyExc_TypeError, "put() missing the message");
        return NULL;
    }
    int exact = Py_TYPE(msg) == s->msg_type;
    if (!exact && !PyObject_TypeCheck(msg, s->msg_type)) {
        PyErr_Format(PyExc_TypeError, "%U carries %s, not %s", s->key, s->msg_type->tp_name,
                     Py_TYPE(msg)->tp_name);
        return NULL;
    }
    long long t_ns = realtime_ns();
    PyObject *seq = PyLong_FromLongLong(++s->seq);
    PyObject *t = PyLong_FromLongLong(t_ns);
    int failed = seq == NULL || t == NULL || set_slot(s->seq_slot, msg, seq) < 0
                 || set_slot(s->t_slot, msg, t) < 0;
    if (!failed) {
        if (src != Py_None) {
            failed = set_slot(s->src_slot, msg, src) < 0;
        } else {  /* a source sample: it is its own origin */
            PyObject *old = Py_TYPE(s->src_slot)->tp_descr_get(s->src_slot, msg, NULL);
            int truth = old == NULL ? -1 : PyObject_IsTrue(old);
            Py_XDECREF(old);
            failed = truth < 0 || (truth == 0 && set_slot(s->src_slot, msg, t) < 0);
        }
    }
    Py_XDECREF(seq);
    Py_XDECREF(t);
    if (failed) return NULL;
    /* a subclass: its own fields, through its own encoder */
    PyObject *payload = exact ? PyObject_CallOneArg(s->encode, msg)
                              : PyObject_CallMethodNoArgs(msg, str_encode);
    if (payload == NULL) return NULL;
    s->published++;
    PyObject *res = PyObject_CallOneArg(s->put, payload);
    Py_DECREF(payload);
    if (res == NULL) return NULL;
    Py_DECREF(res);
    Py_RETURN_NONE;
}

static int Sender_init(Sender *s, PyObject *args, PyObject *kwargs) {
    PyObject *key, *msg_type, *encode, *put, *seq_slot, *t_slot, *src_slot;
    static char *names[] = {"key", "msg_type", "encode", "put", "seq_slot", "t_slot",
                            "src_slot", NULL};
    if (s->init_called) {
        PyErr_SetString(PyExc_TypeError, "a Sender is initialised once");
        return -1;
    }
    s->init_called = 1;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "UO!OOOOO", names, &key, &PyType_Type,
                                     &msg_type, &encode, &put, &seq_slot, &t_slot, &src_slot))
        return -1;
    PyObject *slots[3] = {seq_slot, t_slot, src_slot};
    for (int k = 0; k < 3; k++) {
        if (Py_TYPE(slots[k])->tp_descr_get == NULL || Py_TYPE(slots[k])->tp_descr_set == NULL) {
            PyErr_SetString(PyExc_TypeError, "the header slots must be data descriptors");
            return -1;
        }
    }
    Py_INCREF(key); s->key = key;
    Py_INCREF(msg_type); s->msg_type = (PyTypeObject *)msg_type;
    Py_INCREF(encode); s->encode = encode;
    Py_INCREF(put); s->put = put;
    Py_INCREF(seq_slot); s->seq_slot = seq_slot;
    Py_INCREF(t_slot); s->t_slot = t_slot;
    Py_INCREF(src_slot); s->src_slot = src_slot;
    s->ready = 1;
    return 0;
}

static void Sender_dealloc(Sender *s) {
    Py_XDECREF(s->key);
    Py_XDECREF(s->msg_type);
    Py_XDECREF(s->encode);
    Py_XDECREF(s->put);
    Py_XDECREF(s->seq_slot);
    Py_XDECREF(s->t_slot);
    Py_XDECREF(s->src_slot);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

static PyObject *Sender_get_value(Sender *s, void *Py_UNUSED(c)) { return PyLong_FromLongLong(s->published); }
static PyObject *Sender_get_seq(Sender *s, void *Py_UNUSED(c)) { return PyLong_FromLongLong(s->seq); }

static PyMethodDef Sender_methods[] = {
    {"put", (PyCFunction)(void (*)(void))Sender_put, METH_FASTCALL | METH_KEYWORDS,
     "put(msg, src_t_ns=None): stamp, encode and publish (Publisher.put, compiled)"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef Sender_getset[] = {
    {"value", (getter)Sender_get_value, NULL, "messages published (a counter handle)", NULL},
    {"seq", (getter)Sender_get_seq, NULL, "the last sequence number stamped", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject SenderType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "common._fastpath.Sender",
    .tp_basicsize = sizeof(Sender),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Sender(key, msg_type, encode, put, seq_slot, t_slot, src_slot): Publisher.put.",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Sender_init,
    .tp_dealloc = (destructor)Sender_dealloc,
    .tp_methods = Sender_methods,
    .tp_getset = Sender_getset,
};

/* ======================================================================== Receiver */

/* Subscriber._on_sample of common/transport/pubsub.py, compiled: the Zenoh callback. Decode
 * (a MessageError goes to sub._rejected), count, record the age, then either hand over to
 * sub._dispatch (a per-sample hook or conflation: Python) or deliver here: under the node's
 * lock, set sub.latest / sub.latest_rx_s and run the handler (a failure goes to
 * sub._handler_failed). */
typedef struct {
    PyObject_HEAD
    PyObject *sub;
    PyObject *decode;
    Window *window;
    PyObject *acquire, *release;  /* the node lock's bound methods; NULL: no lock */
    PyObject *handler;       /* NULL: none */
    PyObject *dispatch;      /* NULL: deliver here */
    PyObject *message_error;
    long long received;      /* "value": the subscriber's received counter handle */
    int init_called, ready;
} Receiver;

/* Call sub.<method>(exception, *extra) with the raised exception; 0 on success. */
static int report(Receiver *rc, PyObject *method, PyObject *extra) {
    PyObject *type, *value, *tb;
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    if (tb != NULL && value != NULL) PyException_SetTraceback(value, tb);
    /* as inside Python's ``except ... as exc``: sys.exc_info() is the exception, and one
     * the method raises chains to it */
    PyObject *handled = PyErr_GetHandledException();
    PyErr_SetHandledException(value);
    PyObject *res = value == NULL ? NULL
                  : PyObject_CallMethodObjArgs(rc->sub, method, value, extra, NULL);
    PyErr_SetHandledException(handled);
    Py_XDECREF(handled);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(tb);
    if (res == NULL) return -1;
    Py_DECREF(res);
    return 0;
}

static PyObject *Receiver_call(Receiver *rc, PyObject *args, PyObject *kwargs) {
    if (!rc->ready) return not_ready("Receiver");
    PyObject *sample;
    if (kwargs != NULL || !PyArg_UnpackTuple(args, "Receiver", 1, 1, &sample)) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "Receiver(sample)");
        return NULL;
    }
    PyObject *zbytes = PyObject_GetAttr(sample, str_payload);
    if (zbytes == NULL) return NULL;
    PyObject *payload = PyObject_CallMethodNoArgs(zbytes, str_to_bytes);
    Py_DECREF(zbytes);
    if (payload == NULL) return NULL;
    PyObject *msg = PyObject_CallOneArg(rc->decode, payload);
    Py_DECREF(payload);
    if (msg == NULL) {
        if (!PyErr_ExceptionMatches(rc->message_error)) return NULL;
        if (report(rc, str_rejected, sample) < 0) return NULL;
        Py_RETURN_NONE;
    }
    double now_s = monotonic_s();
    rc->received++;
    PyObject *result = NULL, *now = NULL;
    PyObject *src = PyObject_GetAttr(msg, str_src_t_ns);
    if (src == NULL) goto done;
    int has_src = PyObject_IsTrue(src);
    if (has_src < 0) { Py_DECREF(src); goto done; }
    if (has_src) {  /* a decoded src_t_ns is an int >= 0; beyond int64, in floats */
        int overflow;
        long long src_ns = PyLong_AsLongLongAndOverflow(src, &overflow);
        double age_ms = overflow ? ((double)realtime_ns() - PyLong_AsDouble(src)) * 1e-6
                                 : (double)(realtime_ns() - src_ns) * 1e-6;
        if (PyErr_Occurred() || window_record(rc->window, age_ms) < 0) {
            Py_DECREF(src);
            goto done;
        }
    }
    Py_DECREF(src);
    now = PyFloat_FromDouble(now_s);
    if (now == NULL) goto done;
    if (rc->dispatch != NULL) {
        result = PyObject_CallFunctionObjArgs(rc->dispatch, msg, now, NULL);
        goto done;
    }
    if (rc->acquire != NULL) {
        PyObject *r = PyObject_CallNoArgs(rc->acquire);
        if (r == NULL) goto done;
        Py_DECREF(r);
    }
    int ok = PyObject_SetAttr(rc->sub, str_latest, msg) == 0
             && PyObject_SetAttr(rc->sub, str_latest_rx_s, now) == 0;
    if (ok && rc->handler != NULL) {
        PyObject *r = PyObject_CallOneArg(rc->handler, msg);
        /* never let a handler bug kill the thread; a BaseException (SystemExit) passes on */
        if (r == NULL)
            ok = PyErr_ExceptionMatches(PyExc_Exception) && report(rc, str_handler_failed, NULL) == 0;
        Py_XDECREF(r);
    }
    if (rc->release != NULL) {
        /* release even after a failure, keeping that failure for the caller */
        PyObject *type, *value, *tb;
        PyErr_Fetch(&type, &value, &tb);
        PyObject *r = PyObject_CallNoArgs(rc->release);
        if (r == NULL) {
            Py_XDECREF(type); Py_XDECREF(value); Py_XDECREF(tb);
            ok = 0;
        } else {
            Py_DECREF(r);
            PyErr_Restore(type, value, tb);
        }
    }
    if (ok) { result = Py_None; Py_INCREF(result); }
done:
    Py_XDECREF(now);
    Py_DECREF(msg);
    return result;
}

static int Receiver_init(Receiver *rc, PyObject *args, PyObject *kwargs) {
    PyObject *sub, *decode, *window, *lock, *handler, *dispatch, *message_error;
    static char *names[] = {"sub", "decode", "window", "lock", "handler", "dispatch",
                            "message_error", NULL};
    if (rc->init_called) {
        PyErr_SetString(PyExc_TypeError, "a Receiver is initialised once");
        return -1;
    }
    rc->init_called = 1;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOO!OOOO", names, &sub, &decode,
                                     &WindowType, &window, &lock, &handler, &dispatch,
                                     &message_error))
        return -1;
    Py_INCREF(sub); rc->sub = sub;
    Py_INCREF(decode); rc->decode = decode;
    Py_INCREF(window); rc->window = (Window *)window;
    if (lock != Py_None) {
        rc->acquire = PyObject_GetAttr(lock, str_acquire);
        rc->release = PyObject_GetAttr(lock, str_release);
        if (rc->acquire == NULL || rc->release == NULL) return -1;
    }
    if (handler != Py_None) { Py_INCREF(handler); rc->handler = handler; }
    if (dispatch != Py_None) { Py_INCREF(dispatch); rc->dispatch = dispatch; }
    Py_INCREF(message_error); rc->message_error = message_error;
    rc->ready = 1;
    return 0;
}

static int Receiver_traverse(Receiver *rc, visitproc visit, void *arg) {
    Py_VISIT(rc->sub);
    Py_VISIT(rc->decode);
    Py_VISIT(rc->window);
    Py_VISIT(rc->acquire);
    Py_VISIT(rc->release);
    Py_VISIT(rc->handler);
    Py_VISIT(rc->dispatch);
    Py_VISIT(rc->message_error);
    return 0;
}

static int Receiver_clear(Receiver *rc) {
    Py_CLEAR(rc->sub);
    Py_CLEAR(rc->decode);
    Py_CLEAR(rc->window);
    Py_CLEAR(rc->acquire);
    Py_CLEAR(rc->release);
    Py_CLEAR(rc->handler);
    Py_CLEAR(rc->dispatch);
    Py_CLEAR(rc->message_error);
    return 0;
}

static void Receiver_dealloc(Receiver *rc) {
    PyObject_GC_UnTrack(rc);
    Receiver_clear(rc);
    Py_TYPE(rc)->tp_free((PyObject *)rc);
}

static PyObject *Receiver_get_value(Receiver *rc, void *Py_UNUSED(c)) { return PyLong_FromLongLong(rc->received); }

static PyGetSetDef Receiver_getset[] = {
    {"value", (getter)Receiver_get_value, NULL, "valid samples received (a counter handle)", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject ReceiverType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "common._fastpath.Receiver",
    .tp_basicsize = sizeof(Receiver),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_doc = "Receiver(sub, decode, window, lock, handler, dispatch, message_error): "
              "Subscriber._on_sample.",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Receiver_init,
    .tp_dealloc = (destructor)Receiver_dealloc,
    .tp_traverse = (traverseproc)Receiver_traverse,
    .tp_clear = (inquiry)Receiver_clear,
    .tp_call = (ternaryfunc)Receiver_call,
    .tp_getset = Receiver_getset,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_fastpath",
    .m_doc = "The compiled hot path of every message hop: Codec, Sender, Receiver, Window "
             "(see common/fastpath.py). It accepts only; Python decides every rejection.",
    .m_size = -1,
};

static int add_type(PyObject *m, const char *name, PyTypeObject *type) {
    if (PyType_Ready(type) < 0) return -1;
    Py_INCREF(type);
    if (PyModule_AddObject(m, name, (PyObject *)type) < 0) {
        Py_DECREF(type);
        return -1;
    }
    return 0;
}

static int intern(PyObject **slot, const char *text) {
    *slot = PyUnicode_InternFromString(text);
    return *slot == NULL ? -1 : 0;
}

PyMODINIT_FUNC PyInit__fastpath(void) {
    if (intern(&str_encode, "encode") < 0 || intern(&str_payload, "payload") < 0
        || intern(&str_to_bytes, "to_bytes") < 0 || intern(&str_src_t_ns, "src_t_ns") < 0
        || intern(&str_latest, "latest") < 0 || intern(&str_latest_rx_s, "latest_rx_s") < 0
        || intern(&str_rejected, "_rejected") < 0
        || intern(&str_handler_failed, "_handler_failed") < 0
        || intern(&str_acquire, "acquire") < 0 || intern(&str_release, "release") < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    if (add_type(m, "Codec", &CodecType) < 0 || add_type(m, "Window", &WindowType) < 0
        || add_type(m, "Sender", &SenderType) < 0 || add_type(m, "Receiver", &ReceiverType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
