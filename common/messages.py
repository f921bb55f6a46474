"""Every wire message: typed schema, version, msgpack encoding and validated decoding.

A message is a msgpack *map* (so any msgpack library in any language can read it) holding
the schema version ``v``, a sequence number ``seq``, the publish wall-clock time ``t_ns``
(int, ns since the epoch) and ``src_t_ns``, the capture time of the operator sample it
derives from. Units: angles rad, lengths m, forces N, quaternions ``[w, x, y, z]``.

Decoding validates types, lengths, finiteness, unit quaternions, ranges and the version;
anything wrong raises :class:`MessageError`, which names the field and the reason. No
other exception escapes :func:`decode`.

The common case, a valid message, is parsed, checked and built in C by the compiled codec
(:mod:`common.fastpath`), configured from the same field specs, so the schema has one
source: this module. Whatever it does not accept as it is goes to the generated Python
codec (msgspec's parse into a ``Struct`` made from the specs, then the rules msgspec cannot
express), and whatever that refuses to the Python checkers, which decide every rejection and
its reason. Both fast paths only ever say yes. Without the compiled part the Python codec
serves alone (``common.fastpath.compiled`` is None).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar, Literal, TypeVar

import msgpack
import msgspec
import numpy as np

from common.fastpath import compiled as _fastpath

SCHEMA_VERSION = 1
QUAT_NORM_TOLERANCE = 1e-3  # |‖q‖ − 1| allowed for a "unit" quaternion (float32 IMUs)

HAND_TARGET_DOF = 23  # hand joints owned by the hand mapper (all but the 2 wrist joints)
ARM_TARGET_DOF = 9  # iiwa_joint_1..7 + wrist_pitch, wrist_yaw
ROBOT_DOF = 32  # 7 arm + 25 hand
GLOVE_FIBRES = 19
HAND_KEYPOINTS = 21
FINGERTIPS = 5


class MessageError(ValueError):
    """A message failed validation. ``field`` names the offending field, ``reason`` says why."""

    def __init__(self, message_type: str, field_name: str, reason: str) -> None:
        self.message_type = message_type
        self.field = field_name
        self.reason = reason
        super().__init__(f"{message_type}.{field_name}: {reason}")

    @property
    def kind(self) -> str:
        """A short stable key for counting rejections (``"<Type>.<field>"``)."""
        return f"{self.message_type}.{self.field}"


# --------------------------------------------------------------------------- field kinds


@dataclass(frozen=True, slots=True)
class Spec:
    """How one field is validated.

    kind: ``int`` | ``float`` | ``str`` | ``bool`` | ``vec`` (float array) | ``strs`` (list of
    str) | ``map`` (str -> number/str/bool, one level).
    length: exact element count of a ``vec`` (None: any count that is a multiple of ``stride``).
    quat: a ``vec`` of 4·k elements, each group of 4 a unit quaternion.
    lo / hi: inclusive range for ``int``, ``float`` and every ``vec`` element.
    choices: allowed values of a ``str``.
    """

    kind: str
    length: int | None = None
    stride: int = 1
    quat: bool = False
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None


def _vec(length: int | None = None, *, stride: int = 1, quat: bool = False,
         lo: float | None = None, hi: float | None = None) -> Any:
    n = length or 0
    return field(default_factory=lambda: np.zeros(n),
                 metadata={"spec": Spec("vec", length, stride, quat, lo, hi)})


def _scalar(kind: str, default: Any, *, lo: float | None = None, hi: float | None = None,
            choices: tuple[str, ...] | None = None) -> Any:
    return field(default=default, metadata={"spec": Spec(kind, lo=lo, hi=hi, choices=choices)})


def _list(kind: str) -> Any:
    return field(default_factory=list if kind == "strs" else dict,
                 metadata={"spec": Spec(kind)})


_IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def _quat_default(count: int = 1) -> Any:
    return field(default_factory=lambda: np.tile(_IDENTITY_QUAT, count),
                 metadata={"spec": Spec("vec", 4 * count, 4, True)})


# --------------------------------------------------------------------------- base class

M = TypeVar("M", bound="Message")


@dataclass(slots=True, kw_only=True)
class Message:
    """Header shared by every message. Subclasses add typed fields with a :class:`Spec`."""

    seq: int = _scalar("int", 0, lo=0)
    t_ns: int = _scalar("int", 0, lo=0)
    src_t_ns: int = _scalar("int", 0, lo=0)

    VERSION: ClassVar[int] = SCHEMA_VERSION

    # -- encoding ---------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The msgpack-ready map: numpy arrays become lists of floats."""
        return _codec_of(type(self)).to_dict(self)

    def encode(self) -> bytes:
        """msgpack bytes of :meth:`to_dict`."""
        return _codec_of(type(self)).encode(self)

    # -- decoding ---------------------------------------------------------------------
    @classmethod
    def decode(cls: type[M], payload: bytes | bytearray | memoryview) -> M:
        """Decode and validate ``payload``. Raises :class:`MessageError` and nothing else."""
        return _codec_of(cls).decode(payload)

    @classmethod
    def decode_checked(cls: type[M], payload: bytes | bytearray | memoryview) -> M:
        """:meth:`decode` through the Python checkers alone (msgpack, then every field).

        This path defines what is valid: :meth:`decode` answers the same for every payload,
        only faster for valid ones. Raises :class:`MessageError` and nothing else.
        """
        try:
            obj = msgpack.unpackb(payload, raw=False, strict_map_key=True)
        except Exception as exc:  # msgpack raises many types: fold them into one
            raise MessageError(cls.__name__, "<payload>",
                               f"not msgpack ({type(exc).__name__})") from None
        return _codec_of(cls).from_dict(obj)

    @classmethod
    def from_dict(cls: type[M], obj: Any) -> M:
        """Validate a decoded map and build the message. Raises :class:`MessageError`."""
        return _codec_of(cls).from_dict(obj)

    def stamped(self: M, seq: int, t_ns: int | None = None) -> M:
        """Set ``seq`` and ``t_ns`` (now if None) in place and return self: what publishers do."""
        self.seq = seq
        self.t_ns = time.time_ns() if t_ns is None else t_ns
        return self


_MISSING = object()
_packb = msgpack.Packer(use_bin_type=True, autoreset=True).pack
# Messages are packed by msgspec's encoder (about 3x faster than msgpack's for these maps,
# the same bytes); msgpack's packer takes what msgspec will not take as it is (a numpy
# scalar in a ``map`` field), so what can be sent stays what it was.
_msgspec_encode = msgspec.msgpack.Encoder().encode
_NUMBER_TYPES = frozenset((float, int))
_FLOAT_ONLY = frozenset((float,))


class WireFloats(list):
    """A float vector exactly as it arrived and was validated (every element a finite float).

    Decoding keeps vectors in this form and the field turns it into a ``float64`` array on
    first access (see :class:`_ArrayField`): a message that is only forwarded, recorded or
    counted never pays for numpy, and re-encoding it is a pass-through.
    """

    __slots__ = ()


class _ArrayField:
    """Data descriptor over a ``vec`` field's slot: a :class:`WireFloats` value becomes a
    ``float64`` array on first read and stays one (so in-place edits persist). Two threads
    reading a fresh message at once may each build an array, and one is kept: a message is
    edited in place by one thread, as everywhere in this code."""

    __slots__ = ("slot",)

    def __init__(self, slot: Any) -> None:
        self.slot = slot

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        value = self.slot.__get__(obj, owner)
        if type(value) is WireFloats:
            value = np.array(value, dtype=np.float64)
            self.slot.__set__(obj, value)
        return value

    def __set__(self, obj: Any, value: Any) -> None:
        self.slot.__set__(obj, value)


@dataclass(frozen=True, slots=True)
class _Codec:
    """The hot functions of one message class, generated once (see :func:`_build_codec`).

    ``decode`` / ``encode``: the compiled codec's, which hand what they do not take as it is
    to ``decode_py`` / ``encode_py`` (the same functions when it is absent). ``decode_py``:
    msgspec's decoder into the class's wire ``Struct`` (types, lengths, bounds), then the few
    rules msgspec cannot express (unit quaternions, strides, map values), then the message;
    any payload msgspec refuses goes to ``decode_checked``. ``from_dict``: the full Python
    checkers over a plain decoded map.
    """

    to_dict: Callable[[Any], dict[str, Any]]
    from_dict: Callable[[Any], Any]
    encode: Callable[[Any], bytes]  # the message's msgpack bytes
    decode: Callable[[Any], Any]
    encode_py: Callable[[Any], bytes]
    decode_py: Callable[[Any], Any]


_CODEC_CACHE: dict[type, _Codec] = {}


def _codec_of(cls: type) -> _Codec:
    codec = _CODEC_CACHE.get(cls)
    if codec is None:
        codec = _CODEC_CACHE[cls] = _build_codec(cls)
    return codec


def _build_codec(cls: type) -> _Codec:
    """Generate straight-line ``to_dict``/``from_dict`` for ``cls`` (as dataclasses does).

    Every message crosses these on every hop, so they do no per-field dispatch. Each field
    gets an inline test that accepts only values its full checker (:func:`_checker`) would
    accept unchanged; anything else (wrong type, NaN, out of range, missing) goes to that
    checker, which returns the normalised value or raises the precise :class:`MessageError`.
    The inline tests are a fast path, never a second definition of what is valid.
    """
    mtype = cls.__name__
    specs = [(f.name, f.metadata["spec"]) for f in dataclasses.fields(cls)
             if "spec" in f.metadata]
    env: dict[str, Any] = {"cls": cls, "MessageError": MessageError, "MISSING": _MISSING,
                           "ndarray": np.ndarray, "encode_vec": _encode_vec,
                           "isfinite": math.isfinite, "VERSION": cls.VERSION}
    enc = ["def to_dict(self):"]
    dec = ["def from_dict(obj):",
           "    if type(obj) is not dict:",
           f"        raise MessageError({mtype!r}, '<payload>',",
           "                           f'expected a map, got {type(obj).__name__}')",
           "    get = obj.get",
           "    version = get('v')",
           "    if type(version) is not int or version != VERSION:",
           "        bad_version(version)"]
    env["bad_version"] = _version_error(cls)
    env["WireFloats"] = WireFloats
    # the float64 dtype is one object: an identity test is cheaper than reading .kind, and
    # any other float array still takes encode_vec's path to the same list of floats
    env["F64"] = np.dtype(np.float64)
    env["sqrt"] = math.sqrt
    for i, (name, spec) in enumerate(specs):
        check = _checker(mtype, name, spec)
        env[f"check{i}"] = check  # for a value known to be present
        env[f"slow{i}"] = _missing_or(mtype, name, check)  # a fast test's fallback
        if spec.kind == "vec":
            slot = _slot_of(cls, name)  # a base class's, for an inherited field
            if not isinstance(slot, _ArrayField):  # install once, over the dataclass's slot
                slot = _ArrayField(slot)
                setattr(cls, name, slot)
            env[f"raw{i}"] = slot.slot.__get__  # the stored value, not converted
            env[f"rawset{i}"] = slot.slot.__set__  # store without the descriptor's call
            enc.append(f"    a{i} = raw{i}(self)")
        else:
            enc.append(f"    a{i} = self.{name}")
        enc.extend(f"    {line}" for line in _encode_lines(f"a{i}", spec, env, i))
        dec.append(f"    x{i} = get({name!r}, MISSING)")
        if spec.kind == "vec" and spec.quat and spec.length == 4:
            dec.extend(f"    {line}" for line in _quat_fast_lines(f"x{i}", i))
            continue
        test = _fast_test(f"x{i}", spec, env, i)
        if test is None:
            dec.append(f"    if x{i} is MISSING:")
            dec.append(f"        raise MessageError({mtype!r}, {name!r}, 'missing')")
            dec.append(f"    x{i} = check{i}(x{i})")
        else:
            dec.append(f"    if not ({test}):")
            dec.append(f"        x{i} = slow{i}(x{i})")
    items = ", ".join(f"{name!r}: a{i}" for i, (name, _) in enumerate(specs))
    body = enc[1:]
    enc.append(f"    return {{'v': VERSION, {items}}}")
    # encode: to_dict's body and the packing in one function (one call less per message);
    # msgpack's packer takes what msgspec will not (see _msgspec_encode)
    enc.extend(["", "def encode(self):", *body,
                f"    d = {{'v': VERSION, {items}}}",
                "    try:",
                "        return msgspec_encode(d)",
                "    except (TypeError, OverflowError):",
                "        return packb(d)"])
    env["msgspec_encode"] = _msgspec_encode
    env["packb"] = _packb
    kwargs = ", ".join(f"{name}=x{i}" for i, (name, _) in enumerate(specs))
    dec.append(f"    return cls({kwargs})")
    # The message is built without its __init__ (the dataclass's, with a Python-level
    # descriptor call per vector field, cost more than the parse itself): every field is
    # set here, the vectors straight into their slots, and __post_init__ runs as it would.
    env["new"] = object.__new__
    build = []
    for i, (name, spec) in enumerate(specs):
        build.extend(_from_wire_lines(f"x{i}", name, spec, i))
    build.append("m = new(cls)")
    for i, (name, spec) in enumerate(specs):
        build.append(f"rawset{i}(m, x{i})" if spec.kind == "vec" else f"m.{name} = x{i}")
    if hasattr(cls, "__post_init__"):
        build.append("m.__post_init__()")
    build.append("return m")
    # decode: msgspec's parse, then the rules it cannot express, in one function
    wire = ["def decode(payload):",
            "    try:",
            "        s = parse(payload)",
            "    except Exception:  # msgspec refused it: the checkers say exactly why",
            "        return decode_checked(payload)",
            *(f"    {line}" for line in build)]
    struct = msgspec.defstruct(f"{mtype}Wire", [("v", Literal[cls.VERSION])]
                               + [(name, _wire_type(spec)) for name, spec in specs], gc=False,
                               # an unknown key goes to the checkers, which check its value
                               # as msgpack (msgspec would skip it unchecked)
                               forbid_unknown_fields=True)
    env["parse"] = msgspec.msgpack.Decoder(struct).decode
    env["decode_checked"] = cls.decode_checked
    source = "\n".join(enc + [""] + dec + [""] + wire)
    exec(compile(source, f"<codec {mtype}>", "exec"), env)  # noqa: S102
    encode_py, decode_py = env["encode"], env["decode"]
    encode, decode = encode_py, decode_py
    if _fastpath is not None:
        compiled = _compiled_codec(cls, specs, decode_py, encode_py)
        encode, decode = compiled.encode, compiled.decode
    return _Codec(env["to_dict"], env["from_dict"], encode, decode, encode_py, decode_py)


_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1  # the compiled codec's int bounds


def _compiled_codec(cls: type, specs: list[tuple[str, Spec]], decode_py: Callable[[Any], Any],
                    encode_py: Callable[[Any], bytes]) -> Any:
    """The C codec of ``cls``, configured from its specs; it falls back to the given
    Python functions for anything it does not take as it is (see common/_fastpath.c)."""
    fields = []
    for name, spec in specs:
        slot = _slot_of(cls, name)
        if isinstance(slot, _ArrayField):
            slot = slot.slot  # store the wire value itself; the descriptor converts on read
        if spec.kind == "int":  # the integers the checker's compare with lo / hi lets pass
            lo = None if spec.lo is None else max(math.ceil(spec.lo), _INT64_MIN)
            hi = None if spec.hi is None else min(math.floor(spec.hi), _INT64_MAX)
        else:
            lo = None if spec.lo is None else float(spec.lo)
            hi = None if spec.hi is None else float(spec.hi)
        fields.append((name, spec.kind, spec.length, spec.stride, spec.quat, lo, hi,
                       None if spec.choices is None else frozenset(spec.choices), slot))
    return _fastpath.Codec(cls, cls.VERSION, tuple(fields), WireFloats, np.ndarray,
                           getattr(cls, "__post_init__", None), decode_py, encode_py,
                           _QUAT_SQ_LO, _QUAT_SQ_HI)


def _slot_of(cls: type, name: str) -> Any:
    """The class attribute storing field ``name`` (a base class's for inherited fields)."""
    for klass in cls.__mro__:
        if name in klass.__dict__:
            return klass.__dict__[name]
    raise AssertionError(f"{cls.__name__}.{name} has no slot")  # a programming error


def decoder_for(cls: type[M]) -> Callable[[bytes | bytearray | memoryview], M]:
    """``cls.decode`` as a plain function, for a receive loop that calls it per sample."""
    return _codec_of(cls).decode


def encoder_for(cls: type[M]) -> Callable[[M], bytes]:
    """``msg.encode()`` for messages of exactly ``cls``, as a plain function."""
    return _codec_of(cls).encode


_FLOAT_MAX = sys.float_info.max
_QUAT_SQ_LO = (1.0 - QUAT_NORM_TOLERANCE) ** 2 * (1.0 + 1e-9)
_QUAT_SQ_HI = (1.0 + QUAT_NORM_TOLERANCE) ** 2 * (1.0 - 1e-9)


def _wire_type(spec: Spec) -> Any:
    """The msgspec type of one field: what msgspec can check in C (types, lengths, bounds,
    choices). A float always gets bounds, the finite range if none, as msgspec rejects NaN
    and Inf only through a bound. Anything a field also needs goes in :func:`_from_wire_lines`.
    """
    kind = spec.kind
    lo = -_FLOAT_MAX if spec.lo is None else float(spec.lo)
    hi = _FLOAT_MAX if spec.hi is None else float(spec.hi)
    if kind == "int":  # integer bounds: the same integers as the checker's float compare
        return Annotated[int, msgspec.Meta(ge=None if spec.lo is None else math.ceil(spec.lo),
                                           le=None if spec.hi is None else math.floor(spec.hi))]
    if kind == "float":
        return Annotated[float, msgspec.Meta(ge=lo, le=hi)]
    if kind == "bool":
        return bool
    if kind == "str":
        return str if spec.choices is None else Literal[spec.choices]
    if kind == "vec":
        element = Annotated[float, msgspec.Meta(ge=lo, le=hi)]
        return Annotated[list[element], msgspec.Meta(min_length=spec.length,
                                                     max_length=spec.length)]
    if kind == "strs":
        return list[str]
    if kind == "map":
        return dict[str, int | float | str | bool]
    raise AssertionError(f"unknown spec kind {kind}")  # a programming error, not bad input


def _from_wire_lines(var: str, name: str, spec: Spec, i: int) -> list[str]:
    """Statements taking field ``name`` from a parsed wire struct ``s`` into ``var``, with
    the checks msgspec could not do: each raises the field checker's :class:`MessageError`."""
    lines = [f"{var} = s.{name}"]
    if spec.kind == "vec":
        if spec.quat and spec.length == 4:  # four floats already: only the norm is left
            # on the squared norm, inside the tolerance band by a margin far above rounding,
            # so nothing the checker would refuse passes; the band's edges go to the checker
            lines.extend([f"q0, q1, q2, q3 = {var}",
                          f"if {_QUAT_SQ_LO!r} < q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3 "
                          f"< {_QUAT_SQ_HI!r}:",
                          f"    {var} = WireFloats({var})",
                          "else:",
                          f"    {var} = check{i}({var})"])
        elif spec.quat or spec.length is None:  # several quaternions, a stride: the checker
            lines.append(f"{var} = check{i}({var})")
        else:  # length, element types and bounds are checked: keep it as it came
            lines.append(f"{var} = WireFloats({var})")
    elif spec.kind == "map":  # msgspec takes NaN and Inf as values of a map
        lines.append(f"{var} = check{i}({var})")
    return lines


def _version_error(cls: type) -> Callable[[Any], None]:
    def bad_version(version: Any) -> None:
        reason = ("missing schema version" if version is None else
                  f"unknown schema version {version!r} (this build speaks {cls.VERSION})")
        raise MessageError(cls.__name__, "v", reason)
    return bad_version


def _missing_or(mtype: str, name: str, check: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def check_present(value: Any) -> Any:
        if value is _MISSING:
            raise MessageError(mtype, name, "missing")
        return check(value)
    return check_present


def _bounds_test(var: str, spec: Spec) -> str:
    parts = []
    if spec.lo is not None:
        parts.append(f"{var} >= {float(spec.lo)!r}")
    if spec.hi is not None:
        parts.append(f"{var} <= {float(spec.hi)!r}")
    return "".join(f" and {p}" for p in parts)


def _fast_test(var: str, spec: Spec, env: dict[str, Any], i: int) -> str | None:
    """An expression true only for a value the field's checker accepts as it is."""
    kind = spec.kind
    if kind == "int":
        return f"type({var}) is int{_bounds_test(var, spec)}"
    if kind == "float":
        return f"type({var}) is float and isfinite({var}){_bounds_test(var, spec)}"
    if kind == "bool":
        return f"type({var}) is bool"
    if kind == "str":
        if spec.choices is None:
            return f"type({var}) is str"
        env[f"choices{i}"] = frozenset(spec.choices)
        return f"type({var}) is str and {var} in choices{i}"
    return None  # vec, strs, map: the checker itself (it has its own fast paths)


def _quat_fast_lines(var: str, i: int) -> list[str]:
    """One unit quaternion of four floats, inline (the commonest field on the wire)."""
    return [f"if type({var}) is list and len({var}) == 4:",
            f"    q0, q1, q2, q3 = {var}",
            "    if (type(q0) is float and type(q1) is float and type(q2) is float",
            "            and type(q3) is float",
            "            and abs(sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3) - 1.0)",
            f"            <= {QUAT_NORM_TOLERANCE!r}):",
            f"        {var} = WireFloats({var})",
            "    else:",
            f"        {var} = slow{i}({var})",
            "else:",
            f"    {var} = slow{i}({var})"]


def _encode_lines(var: str, spec: Spec, env: dict[str, Any], i: int) -> list[str]:
    """Statements turning attribute value ``var`` into its wire form, in place."""
    kind = spec.kind
    if kind == "vec":
        return [f"if type({var}) is WireFloats:",
                "    pass",
                f"elif type({var}) is ndarray and {var}.dtype is F64 and {var}.ndim == 1:",
                f"    {var} = {var}.tolist()",
                "else:",
                f"    {var} = encode_vec({var})"]
    if kind == "int":
        return [f"if type({var}) is not int:", f"    {var} = int({var})"]
    if kind == "float":
        return [f"if type({var}) is not float:", f"    {var} = float({var})"]
    return []


def _encode_vec(value: Any) -> list[float]:
    if type(value) is np.ndarray:
        if value.dtype.kind != "f":  # ints or bools: the wire carries floats
            value = value.astype(np.float64)
        return (value if value.ndim == 1 else value.ravel()).tolist()
    return [float(v) for v in value]


def _checker(mtype: str, fname: str, spec: Spec) -> Callable[[Any], Any]:
    """A function validating one field's decoded value (raises :class:`MessageError`)."""
    kind = spec.kind

    def fail(reason: str) -> MessageError:
        return MessageError(mtype, fname, reason)

    def in_range(value: float) -> None:
        if spec.lo is not None and value < spec.lo:
            raise fail(f"{value} below minimum {spec.lo}")
        if spec.hi is not None and value > spec.hi:
            raise fail(f"{value} above maximum {spec.hi}")

    if kind == "vec":
        return _vec_checker(spec, fail)
    if kind == "float":
        def check_float(value: Any) -> float:
            if type(value) is not float and type(value) is not int:
                raise fail(f"expected a number, got {type(value).__name__}")
            if not math.isfinite(value):
                raise fail(f"not finite ({value})")
            in_range(value)
            return float(value)
        return check_float
    if kind == "int":
        def check_int(value: Any) -> int:
            if type(value) is not int:
                raise fail(f"expected an int, got {type(value).__name__}")
            in_range(value)
            return value
        return check_int
    if kind == "str":
        def check_str(value: Any) -> str:
            if type(value) is not str:
                raise fail(f"expected a string, got {type(value).__name__}")
            if spec.choices is not None and value not in spec.choices:
                raise fail(f"{value!r} is not one of {list(spec.choices)}")
            return value
        return check_str
    if kind == "bool":
        def check_bool(value: Any) -> bool:
            if type(value) is not bool:
                raise fail(f"expected a bool, got {type(value).__name__}")
            return value
        return check_bool
    if kind == "strs":
        def check_strs(value: Any) -> list[str]:
            if type(value) is not list or any(type(v) is not str for v in value):
                raise fail("expected a list of strings")
            return value
        return check_strs
    if kind == "map":
        def check_map(value: Any) -> dict:
            if type(value) is not dict:
                raise fail(f"expected a map, got {type(value).__name__}")
            for k, v in value.items():
                if type(k) is not str or type(v) not in (int, float, str, bool):
                    raise MessageError(mtype, f"{fname}.{k}",
                                       "keys must be strings, values numbers, strings or bools")
                if type(v) is float and not math.isfinite(v):
                    raise MessageError(mtype, f"{fname}.{k}", f"not finite ({v})")
            return value
        return check_map
    raise AssertionError(f"unknown spec kind {kind}")  # a programming error, not bad input


def _vec_checker(spec: Spec, fail: Callable[[str], MessageError]
                 ) -> Callable[[Any], np.ndarray | WireFloats]:
    length, stride, lo, hi, quat = spec.length, spec.stride, spec.lo, spec.hi, spec.quat
    isfinite = math.isfinite

    def check_vec(value: Any) -> np.ndarray | WireFloats:
        if type(value) is not list:
            raise fail(f"expected an array, got {type(value).__name__}")
        n = len(value)
        if length is not None and n != length:
            raise fail(f"expected {length} elements, got {n}")
        if stride > 1 and n % stride:
            raise fail(f"length {n} is not a multiple of {stride}")
        types = set(map(type, value))
        if not types <= _NUMBER_TYPES:
            bad = next(t for t in types if t not in _NUMBER_TYPES)
            raise fail(f"elements must be numbers, got {bad.__name__}")
        if not all(map(isfinite, value)):
            raise fail("contains NaN or Inf")
        if n:
            if lo is not None and min(value) < lo:
                raise fail(f"element {min(value)} below minimum {lo}")
            if hi is not None and max(value) > hi:
                raise fail(f"element {max(value)} above maximum {hi}")
        if quat:
            for i in range(0, n, 4):
                w, x, y, z = value[i:i + 4]
                norm = math.sqrt(w * w + x * x + y * y + z * z)
                if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
                    raise fail(f"quaternion norm {norm:.6f} is not 1 "
                               f"(tolerance {QUAT_NORM_TOLERANCE})")
        if types == _FLOAT_ONLY:  # as sent: the field makes the array when it is read
            return WireFloats(value)
        try:
            return np.array(value, dtype=np.float64)
        except OverflowError:
            raise fail("integer element too large") from None

    return check_vec


# --------------------------------------------------------------------------- messages

@dataclass(slots=True, kw_only=True)
class GloveSample(Message):
    """``operator/glove``: raw readings of the 19 glove fibres (sensor units).

    Order: 15 flexion fibres (index, middle, ring, little: MCP, PIP, DIP; thumb: CMC, MCP,
    IP) then 4 abduction fibres (thumb–index, index–middle, middle–ring, ring–little).
    """

    fibres: np.ndarray = _vec(GLOVE_FIBRES)


@dataclass(slots=True, kw_only=True)
class HandKeypoints(Message):
    """``operator/hand_keypoints``: 21 keypoints (MANO/MediaPipe order) in the wrist frame [m].

    Flattened row-major: ``keypoints_m[3*i:3*i+3]`` is keypoint i.
    """

    keypoints_m: np.ndarray = _vec(3 * HAND_KEYPOINTS, lo=-1.0, hi=1.0)
    confidence: float = _scalar("float", 1.0, lo=0.0, hi=1.0)


@dataclass(slots=True, kw_only=True)
class ImuSample(Message):
    """``operator/imu``: orientation of the three arm IMUs in their world frame, ``[w,x,y,z]``."""

    upper_arm_quat: np.ndarray = _quat_default()
    forearm_quat: np.ndarray = _quat_default()
    hand_quat: np.ndarray = _quat_default()


@dataclass(slots=True, kw_only=True)
class HandTarget(Message):
    """``robot/hand/target``: the 23 hand joints the hand mapper owns [rad].

    Order: the hand joint list of docs/contracts.md without ``wrist_pitch``/``wrist_yaw``.
    ``pinch_mask`` bit i set: the thumb pinches finger i (0 index … 3 little).
    """

    q_rad: np.ndarray = _vec(HAND_TARGET_DOF, lo=-2 * math.pi, hi=2 * math.pi)
    mode: str = _scalar("str", "hybrid", choices=("hybrid", "direct_joint", "direct_cartesian"))
    pinch_mask: int = _scalar("int", 0, lo=0, hi=15)
    solve_ok: bool = _scalar("bool", True)


ARM_STATUSES = ("ok", "clamped", "unreachable", "disengaged", "uncalibrated")


@dataclass(slots=True, kw_only=True)
class ArmTarget(Message):
    """``robot/arm/target``: the 9 slave-arm joints (iiwa 1..7, wrist pitch, yaw) [rad]."""

    q_rad: np.ndarray = _vec(ARM_TARGET_DOF, lo=-2 * math.pi, hi=2 * math.pi)
    status: str = _scalar("str", "ok", choices=ARM_STATUSES)
    engaged: bool = _scalar("bool", True)


ROBOT_MODES = ("idle", "armed", "running", "hold", "estop")


@dataclass(slots=True, kw_only=True)
class RobotState(Message):
    """``robot/state``: measured joint positions/velocities of all 32 joints and the mode.

    ``src_t_ns`` is the capture time of the newest target applied; ``applied_t_ns`` when it
    was applied (what the end-to-end latency benchmark reads).
    """

    q_rad: np.ndarray = _vec(ROBOT_DOF)
    dq_rad_s: np.ndarray = _vec(ROBOT_DOF)
    mode: str = _scalar("str", "idle", choices=ROBOT_MODES)
    reason: str = _scalar("str", "")
    applied_t_ns: int = _scalar("int", 0, lo=0)


@dataclass(slots=True, kw_only=True)
class FingertipForce(Message):
    """``robot/fingertip_force``: 3-D force on each fingertip (thumb … little) [N], world frame.

    Flattened row-major: ``forces_n[3*i:3*i+3]`` is fingertip i.
    """

    forces_n: np.ndarray = _vec(3 * FINGERTIPS, lo=-1000.0, hi=1000.0)


@dataclass(slots=True, kw_only=True)
class FingertipFeedback(Message):
    """``operator/feedback``: force to render on each exoskeleton fingertip [N] (eq 9 output)."""

    forces_n: np.ndarray = _vec(FINGERTIPS, lo=0.0, hi=6.5)


@dataclass(slots=True, kw_only=True)
class SceneState(Message):
    """``robot/scene``: poses of the named objects in the robot base frame.

    ``poses[7*i:7*i+7]`` = position [m] then quaternion ``[w,x,y,z]`` of ``names[i]``.
    """

    names: list[str] = _list("strs")
    poses: np.ndarray = _vec(None, stride=7)

    def __post_init__(self) -> None:
        if len(self.poses) != 7 * len(self.names):
            raise MessageError("SceneState", "poses", f"{len(self.poses)} values for "
                                                      f"{len(self.names)} names (need 7 each)")
        quats = np.asarray(self.poses, dtype=float).reshape(-1, 7)[:, 3:]
        with np.errstate(over="ignore"):  # a huge component: an infinite norm, rejected
            norms = np.linalg.norm(quats, axis=1)
        if len(quats) and (np.abs(norms - 1) > QUAT_NORM_TOLERANCE).any():
            raise MessageError("SceneState", "poses", "object quaternion is not unit")


@dataclass(slots=True, kw_only=True)
class Metrics(Message):
    """``metrics/<service>``: a service's counters and latency/solve-time summaries."""

    service: str = _scalar("str", "")
    counters: dict = _list("map")
    latency_ms: dict = _list("map")
    values: dict = _list("map")


@dataclass(slots=True, kw_only=True)
class ControlRequest(Message):
    """Payload of a ``control/<action>`` query (may be empty: then defaults apply)."""

    action: str = _scalar("str", "")
    args: dict = _list("map")


@dataclass(slots=True, kw_only=True)
class ControlReply(Message):
    """Reply to a control query."""

    ok: bool = _scalar("bool", True)
    message: str = _scalar("str", "")
    mode: str = _scalar("str", "")


#: relative key (under ``teleop/<rig>/``) → message class; keys ending in ``/`` are prefixes.
KEY_TYPES: dict[str, type[Message]] = {
    "operator/glove": GloveSample,
    "operator/hand_keypoints": HandKeypoints,
    "operator/imu": ImuSample,
    "operator/feedback": FingertipFeedback,
    "robot/hand/target": HandTarget,
    "robot/arm/target": ArmTarget,
    "robot/state": RobotState,
    "robot/fingertip_force": FingertipForce,
    "robot/scene": SceneState,
    "metrics/": Metrics,
}


def message_type_for_key(relative_key: str) -> type[Message] | None:
    """The message class carried on ``relative_key`` (``teleop/<rig>/`` stripped), or None."""
    cls = KEY_TYPES.get(relative_key)
    if cls is not None:
        return cls
    for k, c in KEY_TYPES.items():
        if k.endswith("/") and relative_key.startswith(k):
            return c
    return None


def decode_any(payload: bytes, relative_key: str) -> Message:
    """Decode a payload by the key it arrived on. Raises :class:`MessageError`."""
    cls = message_type_for_key(relative_key)
    if cls is None:
        raise MessageError("<unknown>", "<key>", f"no message type is defined for {relative_key!r}")
    return cls.decode(payload)


ALL_MESSAGES: tuple[type[Message], ...] = (
    GloveSample, HandKeypoints, ImuSample, HandTarget, ArmTarget, RobotState, FingertipForce,
    FingertipFeedback, SceneState, Metrics, ControlRequest, ControlReply,
)

for _cls in ALL_MESSAGES:  # build the codecs (and field descriptors) at import, not mid-run
    _codec_of(_cls)
