"""The compiled hot path (common/_fastpath.c) against its Python reference.

Codec decode/encode against the generated Python codec, Sender against ``Publisher.put``,
Receiver against ``Subscriber._on_sample``, Window against ``_PythonRing``, plus reference
count and allocation checks. Everything but the pure-Python run below is skipped when the
extension is not built (or ``DEXTELEOP_PURE_PYTHON=1``).
"""

from __future__ import annotations

import dataclasses
import enum
import gc
import logging
import math
import os
import struct
import subprocess
import sys
import threading
import time
import tracemalloc
from collections import OrderedDict
from pathlib import Path

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common import messages as m
from common.fastpath import compiled
from common.messages import ALL_MESSAGES, MessageError, WireFloats
from common.transport.metrics import LatencyWindow, MetricsRegistry, _PythonRing
from common.transport.pubsub import Publisher, Subscriber
from tests.fake_zenoh import FakeSample, FakeSession

REPO = Path(__file__).resolve().parents[2]
needs_compiled = pytest.mark.skipif(
    compiled is None, reason="common._fastpath is not built (or DEXTELEOP_PURE_PYTHON=1): "
                             "nothing compiled to compare with the Python path")
_FUZZ = settings(max_examples=150, deadline=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# --------------------------------------------------------------------------- helpers


def _example(cls: type[m.Message]) -> m.Message:
    """A valid, non-default message of ``cls`` whose values the C path takes as they are."""
    rng = np.random.default_rng(1)
    if cls is m.ImuSample:
        q = rng.normal(size=4)
        return m.ImuSample(hand_quat=q / np.linalg.norm(q), src_t_ns=123)
    if cls is m.SceneState:
        return m.SceneState(names=["bottle", "phone"],
                            poses=np.array([0.5, 0, 0.8, 1, 0, 0, 0, 0.6, 0.1, 0.8, 0, 0, 0, 1.0]))
    if cls is m.Metrics:
        return m.Metrics(service="x", counters={"a.received": 3, "big": 2**64 - 1},
                         latency_ms={"age_p50": 0.2}, values={"mode": "running", "on": True})
    if cls is m.ControlRequest:
        return m.ControlRequest(action="arm", args={"seed": 3, "neg": -40000})
    if cls is m.ControlReply:
        return m.ControlReply(ok=False, message="nö ✓", mode="idle")
    msg = cls()
    for f in _specs(cls):
        if f[1].kind == "vec":
            setattr(msg, f[0], rng.uniform(0.0, 0.5, size=len(getattr(msg, f[0]))))
    if cls is m.HandTarget:
        msg.pinch_mask, msg.mode, msg.solve_ok = 5, "direct_joint", False
    if cls is m.RobotState:
        msg.mode, msg.reason, msg.applied_t_ns = "running", "r" * 40, 2**63 + 5
    return msg


def _specs(cls: type) -> list[tuple[str, m.Spec]]:
    return [(f.name, f.metadata["spec"]) for f in dataclasses.fields(cls)]


def _raw(msg: m.Message, name: str):
    """The value stored in a field's slot (a vec field's _ArrayField converts on read)."""
    attr = type(msg).__dict__.get(name)
    return attr.slot.__get__(msg) if isinstance(attr, m._ArrayField) else getattr(msg, name)


def _raw_set(msg: m.Message, name: str, value) -> None:
    attr = type(msg).__dict__.get(name)
    (attr.slot.__set__ if isinstance(attr, m._ArrayField) else
     lambda obj, v: setattr(obj, name, v))(msg, value)


def _describe(value):
    """A comparable picture of a stored value: its type, element types, bytes-exact floats."""
    if isinstance(value, np.ndarray):
        return ("ndarray", value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, list):
        return (type(value).__name__, [_describe(v) for v in value])
    if isinstance(value, dict):
        return ("dict", [(k, _describe(v)) for k, v in value.items()])
    if isinstance(value, float):
        return ("float", struct.pack("<d", value))
    return (type(value).__name__, value)


def _outcome(decode, payload):
    """What a decoder makes of ``payload``: every raw slot (types included) and the message's
    bytes through the Python encoder, or the rejection (field, reason). Any other exception
    escapes and fails the test: decode raises MessageError and nothing else."""
    try:
        msg = decode(payload)
    except MessageError as exc:
        return ("rejected", exc.message_type, exc.field, exc.reason)
    raw = {name: _describe(_raw(msg, name)) for name, _ in _specs(type(msg))}
    return ("accepted", type(msg), raw, m._codec_of(type(msg)).encode_py(msg))


def _assert_c_decodes_as_python(cls, payload) -> None:
    codec = m._codec_of(cls)
    assert _outcome(codec.decode, payload) == _outcome(codec.decode_py, payload), payload


def _pack(value) -> bytes:
    return msgpack.packb(value, use_bin_type=True)


def _pack32(value) -> bytes:
    return msgpack.packb(value, use_bin_type=True, use_single_float=True)


def _map(pairs: list[tuple[bytes, bytes]]) -> bytes:
    """A msgpack map from already-encoded keys and values (any order, repeats allowed)."""
    head = msgpack.Packer().pack_map_header(len(pairs))
    return head + b"".join(k + v for k, v in pairs)


def _valid_pairs(cls) -> list[tuple[bytes, bytes]]:
    return [(_pack(k), _pack(v)) for k, v in _example(cls).stamped(3, 1_000).to_dict().items()]


def _as_float32(value: bytes) -> bytes:
    """A packed float vector re-packed with float32 elements (other values unchanged)."""
    try:
        obj = msgpack.unpackb(value)
    except Exception:  # not a complete msgpack value: nothing to re-pack
        return value
    is_vec = isinstance(obj, list) and obj and all(type(x) is float for x in obj)
    return _pack32(obj) if is_vec else value


def _no_python(*_args):
    raise AssertionError("the compiled codec fell back to the Python codec")


def _c_only_codec(cls):
    """The compiled codec of ``cls`` as messages.py builds it, but with no Python fallback."""
    return m._compiled_codec(cls, _specs(cls), _no_python, _no_python)


# --------------------------------------------------------------------------- decode

# adversarial values, as encoded bytes: what another implementation (or a bit flip) may send
_f32_vec = st.lists(st.floats(-1.5, 1.5, width=32), min_size=1, max_size=70).map(_pack32)
_float_ints = st.lists(st.one_of(st.floats(-1, 1), st.integers(-3, 3)), max_size=40).map(_pack)
_lying_arrays = st.sampled_from([
    b"\xdd\xff\xff\xff\xff" + b"\xcb" + b"\x00" * 8, b"\xdc\x00\x40" + b"\xca\x3f\x80\x00\x00" * 3,
    b"\xdd\x00\x00\x00\x13", b"\xdc\xff\xff", b"\xdf\xff\xff\xff\xff\xa1a\x01",
    b"\xdb\xff\xff\xff\xffabc", b"\xc6\xff\xff\xff\xff\x00", b"\xc9\x00\x01\x00\x00\x05"])
# negative ext codes (-1: msgpack's timestamp, which checks its length) and odd ext sizes
_raw_ext = st.sampled_from([b"\xd6\xff\x00\x00\x00\x01", b"\xd5\xff\x00\x00",
                            b"\xc7\x03\xfe\x01\x02\x03", b"\xd8\x80" + b"\x00" * 16])
_unicode = st.sampled_from([b"\xa2\xff\xfe", b"\xa3\xed\xa0\x80", b"\xd9\x01\xc3", b"\xa1\x80",
                            b"\x92\xa1a\xa1\xff", b"\x81\xa1\xff\x01", b"\x81\xa1a\xa1\xff"])
_leaf = st.one_of(st.none(), st.booleans(), st.integers(-(2**63), 2**64 - 1), st.floats(),
                  st.text(max_size=5), st.binary(max_size=5),
                  st.builds(msgpack.ExtType, st.integers(0, 127), st.binary(max_size=17)))
_nested = st.recursive(_leaf, lambda c: st.lists(c, max_size=4) | st.dictionaries(
    st.one_of(st.text(max_size=4), st.integers(0, 3)), c, max_size=3), max_leaves=12)
_float32_scalar = st.floats(width=32).map(lambda x: _pack32(float(x)))
_quat_edge = st.floats(0.99, 1.01).map(lambda n: _pack([n * 0.6, 0.0, n * 0.8, 0.0]))
_any_value = st.one_of(_nested.map(_pack), _f32_vec, _float_ints, _lying_arrays, _unicode, _raw_ext,
                       _float32_scalar, _quat_edge, st.just(b"\x90"), st.just(b"\x80"),
                       st.binary(min_size=1, max_size=12))


@st.composite
def _adversarial_payloads(draw):
    cls = draw(st.sampled_from(ALL_MESSAGES))
    pairs = _valid_pairs(cls)
    names = [k for k, _ in pairs]
    if draw(st.booleans()):  # the valid vectors re-sent as float32
        pairs = [(k, _as_float32(v)) for k, v in pairs]
    for _ in range(draw(st.integers(0, 2))):  # one value replaced (sometimes two)
        i = draw(st.sampled_from(range(len(pairs))))
        pairs[i] = (pairs[i][0], draw(_any_value))
    extra = draw(st.integers(0, 2))
    for _ in range(extra):  # a repeated key, or an unknown one with any value
        key = draw(st.one_of(st.sampled_from(names), st.text(max_size=6).map(_pack),
                             st.just(b"\xa2\xff\xfe")))
        pairs.insert(draw(st.integers(0, len(pairs))), (key, draw(_any_value)))
    if draw(st.booleans()):
        pairs = draw(st.permutations(pairs))
    payload = _map(pairs)
    tail = draw(st.sampled_from(["none"] * 4 + ["trailing", "cut"]))
    if tail == "trailing":
        payload += draw(st.binary(min_size=1, max_size=4))
    elif tail == "cut":
        payload = payload[:draw(st.integers(0, len(payload) - 1))]
    return cls, payload


@needs_compiled
@_FUZZ
@given(_adversarial_payloads())
def test_fuzzed_maps_decode_in_c_as_in_python(case):
    cls, payload = case
    _assert_c_decodes_as_python(cls, payload)


@needs_compiled
@_FUZZ
@given(st.binary(max_size=200))
def test_fuzzed_bytes_decode_in_c_as_in_python(payload):
    for cls in ALL_MESSAGES:
        _assert_c_decodes_as_python(cls, payload)


@needs_compiled
@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_every_truncation_and_trailing_byte_decodes_in_c_as_in_python(cls):
    payload = _map(_valid_pairs(cls))
    for cut in range(len(payload)):
        _assert_c_decodes_as_python(cls, payload[:cut])
    for tail in (b"\x00", b"\xc0", b"\x80", payload):
        _assert_c_decodes_as_python(cls, payload + tail)


_FIELD_VALUES = [math.nan, math.inf, -math.inf, 1e300, -1e-300, -0.0, 0.0, 7, -1, 2**63,
                 2**64 - 1, True, "x", "", None, b"\x00", [], {}, [1.0], [0.5] * 63, [0] * 19,
                 {"a": 1}, {"a": math.nan}, {"a": None}, {"a": [1]}, {1: 1},
                 msgpack.ExtType(1, b"x"), "direct_joint", "estop", "clamped", 15, 16]


@needs_compiled
@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_every_field_with_odd_values_decodes_in_c_as_in_python(cls):
    base = _valid_pairs(cls)
    for i, (key, value) in enumerate(base):
        variants = [_pack(v) for v in _FIELD_VALUES] + [_as_float32(value)]
        obj = msgpack.unpackb(value)
        length = len(obj) if isinstance(obj, list) and _as_float32(value) != value else 0
        if length:  # the right length, one element made odd
            for odd in (math.nan, 7, 2.0**70, -7.0, "x", None):
                vec = [0.25] * length
                vec[length // 2] = odd
                variants.append(_pack(vec))
        for v in variants:
            pairs = list(base)
            pairs[i] = (key, v)
            _assert_c_decodes_as_python(cls, _map(pairs))
        _assert_c_decodes_as_python(cls, _map(base[:i] + base[i + 1:]))  # missing
        _assert_c_decodes_as_python(cls, _map(base + [(key, value)]))  # repeated, same value


@needs_compiled
@pytest.mark.parametrize("norm", [0.998, 0.999, 0.9990001, 0.9995, 1.0, 1.0005, 1.000999,
                                  1.001, 1.0010001, 1.002])
def test_quaternions_at_the_tolerance_edge_decode_in_c_as_in_python(norm):
    quat = _pack([norm * 0.6, 0.0, 0.0, norm * 0.8])
    for cls, name in ((m.ImuSample, b"\xa9hand_quat"), (m.SceneState, b"\xa5poses")):
        pairs = _valid_pairs(cls)
        if cls is m.SceneState:
            quat = _pack([0.1, 0.2, 0.3, norm * 0.6, 0.0, 0.0, norm * 0.8] * 2)
        pairs = [(k, quat if k == name else v) for k, v in pairs]
        _assert_c_decodes_as_python(cls, _map(pairs))


@needs_compiled
@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_a_valid_payload_is_decoded_by_c_alone(cls):
    # the agreement tests would pass if the C path refused everything: here it has no
    # fallback, so a valid payload must be taken and built in C, as Python builds it
    payloads = [_example(cls).stamped(9, 1_000).encode(), _map(_valid_pairs(cls))]
    vec_pairs = [(k, _as_float32(v)) for k, v in _valid_pairs(cls)]
    payloads.append(_map(vec_pairs))  # float32 elements: taken as they are, too
    codec = _c_only_codec(cls)
    for payload in payloads:
        assert _outcome(codec.decode, payload) == _outcome(m._codec_of(cls).decode_py, payload)
        msg = codec.decode(payload)
        assert codec.encode(msg) == m._codec_of(cls).encode_py(msg)  # WireFloats: in C too
    # an unknown key is the one valid case C leaves to Python (its value is checked there)
    extra = _map(_valid_pairs(cls) + [(_pack("extra"), _pack({"n": [1, b"x"]}))])
    with pytest.raises(AssertionError):
        codec.decode(extra)
    assert cls.decode(extra).encode() == cls.decode_checked(extra).encode()


@needs_compiled
@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_a_message_of_native_values_is_encoded_by_c_alone(cls):
    msg = _example(cls).stamped(4, 2**62)
    assert _c_only_codec(cls).encode(msg) == m._codec_of(cls).encode_py(msg)


@needs_compiled
def test_unknown_keys_decode_as_the_checkers_decide():
    # decode_checked defines what is valid, and refuses these as "not msgpack": an unknown
    # key that is not UTF-8, or whose value holds a non-UTF-8 string, a map with an int key
    # or a timestamp ext of a bad length. Skipping an unknown key unchecked (as the C path and
    # msgspec both did) accepted them: both now hand an unknown key to the checkers.
    pairs = _valid_pairs(m.ArmTarget)
    for extra in [(b"\xa2\xff\xfe", b"\x01"), (b"\xa1z", b"\xa2\xff\xfe"),
                  (b"\xa1z", b"\x81\x01\x02"), (b"\xa1z", b"\xd5\xff\x00\x00")]:
        payload = _map(pairs + [extra])
        assert (_outcome(m.ArmTarget.decode, payload)
                == _outcome(m.ArmTarget.decode_checked, payload)), extra


# --------------------------------------------------------------------------- encode


class _IntEnum(enum.IntEnum):
    ONE = 1


class _Str(str):
    pass


class _Float(float):
    pass


class _Array(np.ndarray):
    pass


def _nan_with_payload() -> float:
    return struct.unpack("<d", b"\x01\x00\x00\x00\x00\x00\xf8\xff")[0]


def _vec_zoo(n: int) -> list:
    base = np.linspace(-0.5, 0.5, max(n, 1))
    readonly = base.copy()
    readonly.setflags(write=False)
    return [
        base, np.linspace(0, 1, 2 * n)[::2], base[::-1], base.astype(np.float32),
        base.astype(np.int64), base > 0, base.astype(">f8"), base.astype("<f8"),
        np.arange(2 * n, dtype=float).reshape(2, n), np.asfortranarray(np.ones((n, 2))),
        np.array(1.5), np.array([]), base.astype(np.longdouble), base.view(_Array), readonly,
        base.tolist(), tuple(base.tolist()), [1] * n, [True] * n, WireFloats(base.tolist()),
        WireFloats([1] * n), WireFloats([np.float64(0.5)] * n), WireFloats([_Float(1)] * n),
        WireFloats([]), np.array([math.nan, math.inf, -math.inf, -0.0, _nan_with_payload()]),
        WireFloats([math.nan, _nan_with_payload(), -0.0]), np.zeros(70_000), [object()],
        ["x"] * n, None, 3.0, "abc", {"a": 1},
    ]


_SCALARS = [0, 1, -1, 127, 128, -32, -33, 255, 256, 65535, 65536, -32768, -32769, 2**31,
            -(2**31) - 1, 2**32, 2**63 - 1, 2**63, 2**64 - 1, 2**64, -(2**63), -(2**63) - 1,
            10**30, -(10**30), True, False, np.int64(5), np.int32(-5), np.uint64(2**64 - 1),
            np.float64(2.5), np.float32(0.1), np.bool_(True), _IntEnum.ONE, 1.5, -0.0,
            math.nan, _nan_with_payload(), math.inf, -math.inf, _Float(2.5), 1e308, None,
            "s", b"b", [1]]
_STRINGS = ["", "ascii", "nö ✓ 漢字", "\ud800", "a\udfffb", "x" * 31, "x" * 32, "é" * 128,
            "x" * 255, "x" * 256, "x" * 65535, "x" * 65536, _Str("sub"), "idle", "hybrid"]
_STRS = [[], ["a", "b"], ["é", "x" * 40], ("a",), ["a", 1], ["\ud800"], [_Str("s")],
         ["a"] * 16, ["b"] * 70_000, "ab", None]
_MAPS = [{}, {"a": 1, "b": 2.5, "c": "x", "d": True, "e": False, "f": -(2**63)},
         {"n": math.nan, "i": -math.inf}, {"u": 2**64 - 1}, {"o": 2**64}, {"o": -(2**63) - 1},
         {"a": np.float64(1)}, {"a": None}, {1: 2}, {"a": [1]}, {"a": {"b": 1}},
         {"\ud800": 1}, {"a": "\ud800"}, {_Str("k"): 1}, {"a": _Str("v")}, {"a": _IntEnum.ONE},
         {f"k{i}": i for i in range(16)}, {f"k{i}": float(i) for i in range(70_000)},
         OrderedDict(a=1), {"é": "ü"}, {"a": b"x"}, [("a", 1)], None]
_ZOO = {"vec": None, "int": _SCALARS, "float": _SCALARS, "bool": _SCALARS,
        "str": _STRINGS + _SCALARS[:3], "strs": _STRS, "map": _MAPS}


def _encode_outcome(encode, msg):
    try:
        return ("bytes", encode(msg))
    except Exception as exc:  # the exception type is part of the contract
        return ("raised", type(exc))


@needs_compiled
@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_encode_in_c_gives_the_python_bytes_for_any_value_type(cls):
    codec = m._codec_of(cls)
    for name, spec in _specs(cls):
        n = spec.length or 7
        values = _vec_zoo(n) if spec.kind == "vec" else _ZOO[spec.kind] + [np.ones(3)]
        for value in values:
            msg = _example(cls)
            _raw_set(msg, name, value)
            c, py = _encode_outcome(codec.encode, msg), _encode_outcome(codec.encode_py, msg)
            assert c == py, (name, value if not hasattr(value, "__len__") or len(value) < 50
                             else type(value))


@needs_compiled
@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_encode_of_a_message_with_an_unset_field_raises_as_in_python(cls):
    msg = object.__new__(cls)  # no slot set: reading any field raises AttributeError
    codec = m._codec_of(cls)
    assert _encode_outcome(codec.encode, msg) == _encode_outcome(codec.encode_py, msg)
    assert _encode_outcome(codec.encode, msg)[1] is AttributeError


@needs_compiled
@_FUZZ
@given(st.sampled_from(ALL_MESSAGES), st.data())
def test_fuzzed_field_values_encode_in_c_as_in_python(cls, data):
    specs = _specs(cls)
    msg = _example(cls)
    for name, spec in data.draw(st.lists(st.sampled_from(specs), min_size=1, max_size=3)):
        if spec.kind == "vec":
            value = data.draw(st.one_of(
                st.sampled_from(_vec_zoo(spec.length or 7)),
                st.lists(st.floats(), max_size=40).map(WireFloats),
                st.lists(st.one_of(st.floats(), st.integers()), max_size=40)))
        else:
            value = data.draw(st.one_of(st.sampled_from(_ZOO[spec.kind]), _nested,
                                        st.dictionaries(st.text(max_size=3), _leaf, max_size=4)))
        _raw_set(msg, name, value)
    codec = m._codec_of(cls)
    assert _encode_outcome(codec.encode, msg) == _encode_outcome(codec.encode_py, msg)


# --------------------------------------------------------------------------- fakes


@dataclasses.dataclass(slots=True, kw_only=True)
class _TaggedReply(m.ControlReply):
    """A subclass with a field of its own: put must send it through its own encoder."""

    tag: str = m._scalar("str", "t")


@pytest.fixture()
def quiet_pubsub_log(monkeypatch):
    # thousands of handler failures: each one would be logged with its traceback
    monkeypatch.setattr(logging.getLogger("common.transport.pubsub"), "disabled", True)


# --------------------------------------------------------------------------- Sender


def _publishers(cls):
    """A compiled publisher and one to drive through the Python ``Publisher.put``."""
    out = []
    for _ in range(2):
        session, metrics = FakeSession(), MetricsRegistry()
        pub = Publisher(session, "teleop/x/k", cls, metrics, "k.published")
        out.append((pub, session.pub.sent, metrics))
    return out


def _put_both(pubs, make_msg, *args, **kwargs):
    """put a fresh message on both; the two messages after the put, or the two errors."""
    (c_pub, _, _), (py_pub, _, _) = pubs
    results = []
    for put in (c_pub.put, lambda msg, *a, **k: Publisher.put(py_pub, msg, *a, **k)):
        msg = make_msg()
        before = time.time_ns()
        try:
            put(msg, *args, **kwargs)
        except Exception as exc:
            results.append((type(exc), str(exc)))
            continue
        after = time.time_ns()
        assert before <= msg.t_ns <= after
        results.append(msg)
    return results


@needs_compiled
def test_compiled_put_is_the_sender():
    (c_pub, _, _), (py_pub, _, _) = _publishers(m.ArmTarget)
    assert type(c_pub.put.__self__) is compiled.Sender  # else nothing below tests the C


@needs_compiled
def test_sender_stamps_and_sends_as_python_put():
    pubs = _publishers(m.ArmTarget)
    calls = [((), {}), ((), {}), ((555,), {}), ((), {"src_t_ns": 0}), ((), {"src_t_ns": 2**63}),
             ((None,), {}), ((), {})]
    for i, (args, kwargs) in enumerate(calls):
        keep = i == 6  # a message already carrying its source time keeps it
        c, py = _put_both(pubs, lambda keep=keep: _example(m.ArmTarget) if not keep
                          else dataclasses.replace(_example(m.ArmTarget), src_t_ns=77),
                          *args, **kwargs)
        assert c.seq == py.seq == i + 1
        expected = (args[0] if args and args[0] is not None else
                    kwargs.get("src_t_ns", 77 if keep else None))
        for msg in (c, py):
            assert msg.src_t_ns == (msg.t_ns if expected is None else expected)
    (_, c_sent, _), (_, py_sent, _) = pubs
    assert len(c_sent) == len(py_sent) == len(calls)
    for a, b in zip(c_sent, py_sent, strict=True):
        da, db = msgpack.unpackb(a), msgpack.unpackb(b)
        if da["src_t_ns"] == da["t_ns"]:  # a source sample: src_t_ns is t_ns, on each side
            assert db["src_t_ns"] == db["t_ns"]
            da["src_t_ns"] = db["src_t_ns"] = None
        da["t_ns"] = db["t_ns"] = None
        assert da == db


@needs_compiled
def test_sender_rejects_a_wrong_type_as_python_put_without_counting_it():
    pubs = _publishers(m.ArmTarget)
    _put_both(pubs, lambda: _example(m.ArmTarget))
    for wrong in (lambda: _example(m.HandTarget), lambda: None, lambda: 5):
        c, py = _put_both(pubs, wrong)
        assert c == py and c[0] is TypeError and "teleop/x/k carries ArmTarget, not" in c[1]
    c, py = _put_both(pubs, lambda: _example(m.ArmTarget))
    assert c.seq == py.seq == 2  # a refused put takes no sequence number
    for _, sent, metrics in pubs:
        assert len(sent) == 2 and metrics.snapshot()[0]["k.published"] == 2


@needs_compiled
def test_sender_sends_a_subclass_through_its_own_encoder():
    pubs = _publishers(m.ControlReply)
    c, py = _put_both(pubs, lambda: _TaggedReply(tag="sub", message="m"), 9)
    assert (c.seq, c.src_t_ns) == (py.seq, py.src_t_ns) == (1, 9)
    (_, c_sent, _), (_, py_sent, _) = pubs
    assert msgpack.unpackb(c_sent[0])["tag"] == msgpack.unpackb(py_sent[0])["tag"] == "sub"
    assert c_sent[0].replace(_pack(c.t_ns), b"") == py_sent[0].replace(_pack(py.t_ns), b"")


@needs_compiled
def test_sender_counts_a_put_whose_encode_fails_as_python_put():
    # a lone surrogate cannot be encoded: the seq is taken, nothing sent, nothing counted
    pubs = _publishers(m.ControlReply)
    c, py = _put_both(pubs, lambda: m.ControlReply(message="\ud800"))
    assert c[0] is py[0] and issubclass(c[0], UnicodeEncodeError)
    c, py = _put_both(pubs, lambda: m.ControlReply(message="ok"))
    assert c.seq == py.seq == 2
    for _, sent, metrics in pubs:
        assert len(sent) == 1 and metrics.snapshot()[0]["k.published"] == 1


@needs_compiled
def test_sender_counts_each_put_once_in_the_snapshot():
    pubs = _publishers(m.ImuSample)
    for _ in range(25):
        _put_both(pubs, lambda: m.ImuSample())
    (c_pub, _, c_metrics), (_, _, py_metrics) = pubs
    assert c_metrics.snapshot()[0]["k.published"] == py_metrics.snapshot()[0]["k.published"] == 25
    assert c_pub.put.__self__.value == 25 and c_pub.put.__self__.seq == 25


# --------------------------------------------------------------------------- Receiver


def _subscribers(handler_factory, lock_factory=lambda: None, **kwargs):
    """A compiled subscriber (its Zenoh callback) and one driven by ``Subscriber._on_sample``."""
    out = []
    for path in ("c", "py"):
        session, metrics, seen = FakeSession(), MetricsRegistry(), []
        lock = lock_factory()
        sub = Subscriber(session, "teleop/x/k", m.ImuSample, handler_factory(seen, lock),
                         metrics, "k", lock, **kwargs)
        callback = (session.callback if path == "c"
                    else lambda sample, sub=sub: Subscriber._on_sample(sub, sample))
        out.append((sub, callback, metrics, seen, lock))
    assert type(out[0][1]) is compiled.Receiver  # else nothing here tests the C
    return out


def _held(lock) -> bool:
    return lock._is_owned() if hasattr(lock, "_is_owned") else lock.locked()


def _recording_handler(seen, lock):
    def handler(msg):
        if lock is not None:
            assert _held(lock)  # the handler runs under the node's lock
        seen.append(msg.seq)
        if msg.seq % 3 == 0:
            raise RuntimeError("handler bug")
    return handler


def _imu_payload(seq: int, src_t_ns: int) -> bytes:
    return m.ImuSample(src_t_ns=src_t_ns).stamped(seq, 1_000).encode()


def _bad_payloads() -> list[bytes]:
    d = m.ImuSample().stamped(1).to_dict()
    return [b"\x00garbage", _pack({**d, "v": 9}), _pack({**d, "seq": -1}),
            _pack({**d, "hand_quat": [1.0, 0.0, 0.0, 0.5]}), b""]


@needs_compiled
@pytest.mark.parametrize("lock_factory", [lambda: None, threading.Lock, threading.RLock],
                         ids=["no-lock", "lock", "rlock"])
def test_receiver_delivers_counts_and_rejects_as_python(lock_factory, quiet_pubsub_log):
    subs = _subscribers(_recording_handler, lock_factory)
    for sub, callback, metrics, _, lock in subs:
        for seq in range(1, 8):
            now_ns = time.time_ns()
            before = time.monotonic()
            callback(FakeSample(_imu_payload(seq, now_ns - 5_000_000 if seq % 2 else 0)))
            assert before <= sub.latest_rx_s <= time.monotonic()
            assert sub.latest.seq == seq
            if lock is not None:  # released, even after the handler raised
                assert lock.acquire(blocking=False)
                lock.release()
        latest = sub.latest
        for bad in _bad_payloads():
            callback(FakeSample(bad))
        assert sub.latest is latest  # a rejected sample changes nothing
        window = metrics.latencies["k.age"]
        assert window.count == 4  # odd seqs carry a source time: their age is recorded
        assert all(5.0 <= age < 5_000.0 for age in window.samples())
    (c_sub, _, c_metrics, c_seen, _), (py_sub, _, py_metrics, py_seen, _) = subs
    assert c_seen == py_seen == list(range(1, 8))
    latest = [msgpack.unpackb(sub.latest.encode()) for sub in (c_sub, py_sub)]
    assert latest[0].pop("src_t_ns") > 0 and latest[1].pop("src_t_ns") > 0  # now - 5 ms
    assert latest[0] == latest[1]
    assert c_metrics.snapshot()[0] == py_metrics.snapshot()[0] == {
        "k.received": 7, "k.handler_errors": 2, "k.rejected": 5, "k.rejected.<payload>": 2,
        "k.rejected.v": 1, "k.rejected.seq": 1, "k.rejected.hand_quat": 1}


@needs_compiled
def test_receiver_releases_the_lock_for_other_threads_after_a_handler_exception(
        quiet_pubsub_log):
    subs = _subscribers(_recording_handler, threading.RLock)
    for _, callback, _, seen, lock in subs:
        callback(FakeSample(_imu_payload(3, 1)))  # seq 3: the handler raises
        assert seen == [3]
        got: list[bool] = []
        thread = threading.Thread(target=lambda lock=lock, got=got: got.append(
            lock.acquire(timeout=1)))
        thread.start()
        thread.join()
        assert got == [True]  # an RLock still held by this thread would block the other


class _Stop(BaseException):
    """Not an Exception: Subscriber._deliver lets it through (``except Exception``)."""


@needs_compiled
def test_receiver_lets_a_base_exception_from_the_handler_through_as_python(quiet_pubsub_log):
    def stopping_handler(seen, lock):
        def handler(msg):
            seen.append(msg.seq)
            raise _Stop
        return handler

    outcomes = []
    for _, callback, metrics, seen, lock in _subscribers(stopping_handler, threading.Lock):
        try:
            callback(FakeSample(_imu_payload(1, 1)))
            raised = None
        except _Stop:
            raised = _Stop
        assert lock.acquire(blocking=False)
        lock.release()
        outcomes.append((raised, seen, metrics.snapshot()[0]))
    assert outcomes[0] == outcomes[1]


@needs_compiled
def test_receiver_hands_every_hook_and_handler_the_samples_as_python(quiet_pubsub_log):
    hooked = {"c": [], "py": []}
    subs = []
    for path in ("c", "py"):
        session, metrics, seen = FakeSession(), MetricsRegistry(), []

        def every(msg, path=path):
            hooked[path].append(msg.seq)
            if msg.seq == 2:
                raise ValueError("hook bug")

        sub = Subscriber(session, "k", m.ImuSample, lambda msg, seen=seen: seen.append(msg.seq),
                         metrics, "k", threading.Lock(), every=every)
        callback = (session.callback if path == "c"
                    else lambda sample, sub=sub: Subscriber._on_sample(sub, sample))
        for seq in (1, 2, 3):
            callback(FakeSample(_imu_payload(seq, 1)))
        callback(FakeSample(b"\xc1"))
        subs.append((sub, metrics, seen))
    assert hooked["c"] == hooked["py"] == [1, 2, 3]
    (c_sub, c_metrics, c_seen), (py_sub, py_metrics, py_seen) = subs
    assert c_seen == py_seen == [1, 2, 3] and c_sub.latest.seq == py_sub.latest.seq == 3
    assert c_metrics.snapshot()[0] == py_metrics.snapshot()[0]
    assert c_metrics.snapshot()[0]["k.handler_errors"] == 1


@needs_compiled
def test_receiver_of_a_conflating_subscriber_hands_samples_to_the_worker():
    got = threading.Event()
    subs = _subscribers(lambda seen, lock: lambda msg: (seen.append(msg.seq), got.set()),
                        threading.RLock, conflate=True)
    for sub, callback, metrics, seen, _ in subs:
        got.clear()
        callback(FakeSample(_imu_payload(4, 1)))
        assert got.wait(2.0)
        sub.undeclare()
        assert seen == [4] and sub.latest.seq == 4
        assert metrics.snapshot()[0]["k.received"] == 1


# --------------------------------------------------------------------------- leaks


def _refcounts(objects) -> list[int]:
    return [sys.getrefcount(o) for o in objects]


def _assert_no_leak(run, objects, n=10_000, max_growth=64 * 1024):
    """``run`` n times: the references to ``objects`` and the traced memory stay put."""
    run()  # warm up caches, interned strings, the logger's one-off state
    gc.collect()
    before = _refcounts(objects)
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        for _ in range(n):
            run()
        gc.collect()
        growth = tracemalloc.get_traced_memory()[0] - start
    finally:
        tracemalloc.stop()
    assert _refcounts(objects) == before
    assert growth < max_growth, f"{growth} bytes kept over {n} calls"


@needs_compiled
def test_decode_keeps_no_references_and_no_memory():
    cases = []
    for cls in ALL_MESSAGES:
        codec = m._codec_of(cls)
        valid = _example(cls).stamped(1, 1_000).encode()
        cases += [(codec.decode, valid), (codec.decode, valid[:-3]), (codec.decode, valid + b"!"),
                  (codec.decode, _map(_valid_pairs(cls)[1:]))]
    bad_vec = _map([(k, _pack([0.5] * 8 + [math.nan]) if k == b"\xa5q_rad" else v)
                    for k, v in _valid_pairs(m.ArmTarget)])
    cases.append((m._codec_of(m.ArmTarget).decode, bad_vec))  # refused mid-vector

    def run():
        for decode, payload in cases:
            try:
                decode(payload)
            except MessageError:
                pass

    payloads = [p for _, p in cases]
    _assert_no_leak(run, [*ALL_MESSAGES, WireFloats, *payloads], n=1_000)


@needs_compiled
def test_decode_of_one_valid_payload_ten_thousand_times_keeps_nothing():
    payload = _example(m.RobotState).stamped(1, 1_000).encode()
    decode = m._codec_of(m.RobotState).decode
    _assert_no_leak(lambda: decode(payload), [m.RobotState, WireFloats, payload])


@needs_compiled
def test_encode_keeps_no_references_and_no_memory():
    wire = WireFloats([0.25] * 9)
    arr = np.full(9, 0.5)
    msgs = [m.ArmTarget(q_rad=wire), m.ArmTarget(q_rad=arr), m.ArmTarget(q_rad=arr[::1]),
            m.ArmTarget(q_rad=[0.5] * 9), m.ArmTarget(q_rad=np.ones(9, np.float32)),
            _example(m.Metrics), m.ControlReply(message="\ud800"), _example(m.SceneState)]
    encodes = [m._codec_of(type(msg)).encode for msg in msgs]

    def run():
        for encode, msg in zip(encodes, msgs, strict=True):
            try:
                encode(msg)
            except UnicodeEncodeError:
                pass

    _assert_no_leak(run, [wire, arr, *msgs, m.ArmTarget, WireFloats], n=2_000)


@needs_compiled
def test_sender_put_keeps_no_references_and_no_memory():
    session, metrics = FakeSession(), MetricsRegistry()
    pub = Publisher(session, "k", m.ArmTarget, metrics, "k.published")
    msg, wrong, src = _example(m.ArmTarget), _example(m.HandTarget), 2**40 + 12345
    sent = session.pub.sent

    def run():
        pub.put(msg)
        pub.put(msg, src)
        pub.put(msg=msg, src_t_ns=src)
        try:
            pub.put(wrong)
        except TypeError:
            pass
        sent.clear()

    _assert_no_leak(run, [msg, wrong, src, m.ArmTarget, pub.put.__self__])
    assert metrics.snapshot()[0]["k.published"] == 3 * 10_001


@needs_compiled
def test_receiver_keeps_no_references_and_no_memory(quiet_pubsub_log):
    session, metrics = FakeSession(), MetricsRegistry()

    def handler(msg):
        if msg.seq == 2:
            raise RuntimeError("handler bug")

    lock = threading.RLock()
    Subscriber(session, "k", m.ImuSample, handler, metrics, "k", lock)
    samples = [FakeSample(_imu_payload(1, time.time_ns())), FakeSample(_imu_payload(2, 1)),
               FakeSample(b"\xc1"), FakeSample(_pack({**m.ImuSample().to_dict(), "seq": -1}))]
    callback = session.callback

    def run():
        for sample in samples:
            callback(sample)

    _assert_no_leak(run, [*samples, *(s.payload._data for s in samples), handler, lock,
                          m.ImuSample], n=5_000)
    counters = metrics.snapshot()[0]
    assert counters["k.received"] == 2 * 5_001 and counters["k.handler_errors"] == 5_001
    assert counters["k.rejected"] == 2 * 5_001


# --------------------------------------------------------------------------- Window


def _ring_state(ring):
    return ([struct.pack("<d", float(v)) for v in ring.samples()], ring.count,
            struct.pack("<d", float(ring.max_ms)))


_durations = st.lists(st.one_of(st.floats(), st.integers(-1000, 1000)), max_size=40)


@needs_compiled
@_FUZZ
@given(st.integers(1, 9), _durations)
def test_window_records_as_the_python_ring(size, values):
    c, py = compiled.Window(size), _PythonRing(size)
    for value in values:
        c.record(value)
        py.record(value)
        assert _ring_state(c) == _ring_state(py)


@needs_compiled
def test_window_wraps_around_as_the_python_ring():
    for size in (1, 2, 3, 4096):
        c, py, window = compiled.Window(size), _PythonRing(size), LatencyWindow(size)
        for i in range(3 * size + 1):
            for ring in (c, py, window):
                ring.record(float(i % 7) - 2.5)
        assert _ring_state(c) == _ring_state(py) == _ring_state(window)
        assert len(c.samples()) == size
    default_c, default_py = compiled.Window(), _PythonRing()
    for i in range(5000):
        default_c.record(float(i))
        default_py.record(float(i))
    assert _ring_state(default_c) == _ring_state(default_py)


@needs_compiled
@pytest.mark.parametrize("size", [0, -1, -(2**40)])
def test_window_of_fewer_than_one_sample_raises_as_the_python_ring(size):
    errors = []
    for make in (compiled.Window, _PythonRing, LatencyWindow):
        with pytest.raises(ValueError) as info:
            make(size)
        errors.append(str(info.value))
    assert errors[0] == errors[1] == errors[2]


@needs_compiled
def test_latency_window_is_the_compiled_ring():
    assert isinstance(LatencyWindow(), compiled.Window)


# --------------------------------------------------------------------------- pure Python


def test_pure_python_fallback_passes_the_codec_subscriber_and_metrics_tests():
    # always runs: with the extension built, this is what keeps its fallback tested
    env = {**os.environ, "DEXTELEOP_PURE_PYTHON": "1"}
    code = ("import sys, pytest, common.messages as m, common.fastpath as f; "
            "c = m._codec_of(m.ImuSample); "
            "print('python codec', c.decode is c.decode_py, f.compiled); "
            "sys.exit(pytest.main(['-q', '-p', 'no:cacheprovider', "
            "'tests/unit/test_messages.py', 'tests/unit/test_transport_subscriber.py', "
            "'tests/unit/test_transport_metrics.py']))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "python codec True None" in proc.stdout
    assert " passed" in proc.stdout and "skipped" not in proc.stdout


def test_a_checkout_whose_c_source_changed_after_the_build_is_told_to_rebuild(tmp_path):
    # an editable install builds the extension once; a pull that changes the C must not go
    # on testing the old binary unnoticed
    import os
    import types

    from common import fastpath

    built = tmp_path / "_fastpath.cpython-311-x86_64-linux-gnu.so"
    source = tmp_path / "_fastpath.c"
    built.write_bytes(b"")
    source.write_text("")
    module = types.ModuleType("_fastpath")
    module.__file__ = str(built)
    os.utime(source, (1_000, 1_000))
    os.utime(built, (2_000, 2_000))
    assert not fastpath._source_is_newer(module)
    os.utime(source, (3_000, 3_000))
    assert fastpath._source_is_newer(module)
