"""Wire messages: round trips, every rejection class, fuzzed bytes, plain-msgpack readability."""

from __future__ import annotations

import dataclasses
import math

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common import messages as m
from common.messages import (
    ALL_MESSAGES,
    ArmTarget,
    FingertipFeedback,
    HandKeypoints,
    ImuSample,
    MessageError,
    SceneState,
)


def _example(cls: type[m.Message]) -> m.Message:
    """A non-default instance of every message type."""
    rng = np.random.default_rng(0)
    if cls is ImuSample:
        q = rng.normal(size=4)
        return ImuSample(hand_quat=q / np.linalg.norm(q), src_t_ns=123)
    if cls is SceneState:
        return SceneState(names=["bottle", "phone"],
                          poses=np.array([0.5, 0, 0.8, 1, 0, 0, 0, 0.6, 0.1, 0.8, 0, 0, 0, 1.0]))
    if cls is m.Metrics:
        return m.Metrics(service="x", counters={"a.received": 3}, latency_ms={"age_p50": 0.2},
                         values={"mode": "running"})
    if cls is m.ControlRequest:
        return m.ControlRequest(action="arm", args={"seed": 3})
    if cls is m.ControlReply:
        return m.ControlReply(ok=False, message="no", mode="idle")
    msg = cls()
    for name in ("q_rad", "fibres", "keypoints_m", "forces_n", "dq_rad_s"):
        if hasattr(msg, name):
            arr = getattr(msg, name)
            setattr(msg, name, rng.uniform(0.0, 0.5, size=len(arr)))
    return msg


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_every_message_round_trips(cls):
    msg = _example(cls).stamped(7)
    back = cls.decode(msg.encode())
    assert back.seq == 7 and back.t_ns == msg.t_ns
    for name, value in msg.to_dict().items():
        if name == "v":
            continue
        got = getattr(back, name)
        if isinstance(got, np.ndarray):
            np.testing.assert_array_equal(got, np.asarray(value))
        else:
            assert got == value


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_plain_msgpack_reads_what_we_send(cls):
    msg = _example(cls).stamped(1)
    obj = msgpack.unpackb(msg.encode())  # no project code: what another language sees
    assert obj["v"] == m.SCHEMA_VERSION
    assert isinstance(obj["t_ns"], int)
    for value in obj.values():
        assert isinstance(value, int | float | str | bool | list | dict)


def _imu_dict(**changes):
    d = ImuSample().stamped(1).to_dict()
    d.update(changes)
    return d


@pytest.mark.parametrize(
    ("changes", "field", "reason"),
    [
        ({"hand_quat": [1.0, 0.0, 0.0]}, "hand_quat", "expected 4 elements"),
        ({"hand_quat": [1.0, 0.0, 0.0, "x"]}, "hand_quat", "must be numbers"),
        ({"hand_quat": [math.nan, 0.0, 0.0, 0.0]}, "hand_quat", "NaN or Inf"),
        ({"hand_quat": [math.inf, 0.0, 0.0, 0.0]}, "hand_quat", "NaN or Inf"),
        ({"hand_quat": [1.0, 0.0, 0.0, 0.5]}, "hand_quat", "is not 1"),
        ({"hand_quat": "1,0,0,0"}, "hand_quat", "expected an array"),
        ({"v": 99}, "v", "unknown schema version"),
        ({"v": None}, "v", "missing schema version"),
        ({"seq": 1.5}, "seq", "expected an int"),
        ({"seq": -1}, "seq", "below minimum"),
    ],
)
def test_each_rejection_class_names_field_and_reason(changes, field, reason):
    with pytest.raises(MessageError) as info:
        ImuSample.decode(msgpack.packb(_imu_dict(**changes)))
    assert info.value.field == field
    assert reason in info.value.reason
    assert field in str(info.value)


@pytest.mark.parametrize(("cls", "field"), [
    (ImuSample, "forearm_quat"),  # a quaternion
    (ArmTarget, "q_rad"),  # any other vector
    (ArmTarget, "seq"),  # a scalar
])
def test_missing_field_is_named(cls, field):
    d = cls().stamped(1).to_dict()
    del d[field]
    with pytest.raises(MessageError, match=f"{field}: missing"):
        cls.decode(msgpack.packb(d))


def test_out_of_range_feedback_force_is_rejected():
    d = FingertipFeedback().stamped(1).to_dict()
    d["forces_n"] = [0.0, 0.0, 7.0, 0.0, 0.0]  # above the exoskeleton's 6.5 N
    with pytest.raises(MessageError, match="above maximum"):
        FingertipFeedback.decode(msgpack.packb(d))
    d["forces_n"] = [0.0, -0.1, 0.0, 0.0, 0.0]
    with pytest.raises(MessageError, match="below minimum"):
        FingertipFeedback.decode(msgpack.packb(d))


def test_unknown_choice_is_rejected_with_the_valid_ones():
    d = ArmTarget().stamped(1).to_dict()
    d["status"] = "fine"
    with pytest.raises(MessageError, match="not one of"):
        ArmTarget.decode(msgpack.packb(d))


def test_scene_poses_must_match_names():
    d = SceneState(names=["a"], poses=np.array([0, 0, 0, 1, 0, 0, 0.0])).to_dict()
    d["names"] = ["a", "b"]
    with pytest.raises(MessageError, match="need 7 each"):
        SceneState.decode(msgpack.packb(d))


@pytest.mark.parametrize("payload", [b"", b"\xc1", b"\x93\x01\x02\x03", b"garbage bytes!",
                                     msgpack.packb([1, 2]), msgpack.packb({1: 2})])
def test_non_message_bytes_are_rejected(payload):
    with pytest.raises(MessageError) as info:
        HandKeypoints.decode(payload)
    assert info.value.field in ("<payload>", "v")


_leaf = st.one_of(st.none(), st.booleans(), st.integers(-(2**63), 2**64 - 1), st.floats(),
                  st.text(max_size=5), st.binary(max_size=5))
_values = st.recursive(_leaf, lambda c: st.lists(c, max_size=5) | st.dictionaries(
    st.text(max_size=5), c, max_size=4), max_leaves=20)


def test_key_table_finds_message_types():
    assert m.message_type_for_key("robot/state") is m.RobotState
    assert m.message_type_for_key("metrics/hand_mapper") is m.Metrics
    assert m.message_type_for_key("nothing/here") is None
    with pytest.raises(MessageError):
        m.decode_any(b"", "nothing/here")


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_decoded_vectors_read_as_float_arrays_and_forward_unchanged(cls):
    payload = _example(cls).stamped(7, 1_000).encode()
    msg = cls.decode(payload)
    assert msg.encode() == payload  # forwarded untouched: the same bytes
    for f in dataclasses.fields(cls):
        if f.metadata["spec"].kind == "vec":
            value = getattr(msg, f.name)
            assert type(value) is np.ndarray and value.dtype == np.float64, f.name
            assert getattr(msg, f.name) is value  # converted once, then kept
    assert msg.encode() == payload  # and read: still the same bytes


def test_an_edit_to_a_decoded_vector_is_what_gets_sent():
    msg = ArmTarget.decode(ArmTarget(q_rad=np.full(9, 0.5)).stamped(1).encode())
    msg.q_rad[3] = -1.25
    assert ArmTarget.decode(msg.encode()).q_rad[3] == -1.25


def test_integer_elements_decode_to_float_arrays():
    d = ArmTarget().stamped(1).to_dict()
    d["q_rad"] = [0, 1, 0, 0, 0, 0, 0, 0, 2]  # another language may send ints
    q = ArmTarget.decode(msgpack.packb(d)).q_rad
    assert q.dtype == np.float64 and q.tolist() == [0.0, 1.0, 0, 0, 0, 0, 0, 0, 2.0]
    assert type(msgpack.unpackb(ArmTarget(q_rad=q).encode())["q_rad"][1]) is float


def _outcome(decode, payload):
    """What a decoder makes of ``payload``: the message's map, its bytes (they carry each
    scalar's type: ``7 == 7.0 == True`` in a map, not in msgpack) and vector types, or the
    error."""
    try:
        msg = decode(payload)
    except MessageError as exc:
        return ("rejected", exc.field, exc.reason)
    vec_types = {f.name: (type(getattr(msg, f.name)), getattr(msg, f.name).dtype)
                 for f in dataclasses.fields(msg) if f.metadata["spec"].kind == "vec"}
    return ("accepted", msg.to_dict(), msg.encode(), vec_types)


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_a_valid_message_is_decoded_by_msgspec_alone(cls, monkeypatch):
    # The agreement tests below would pass if msgspec refused everything (the checkers would
    # decode it all): here the checkers' path is broken, and a valid payload still decodes.
    payload = _example(cls).stamped(1).encode()

    def no_checkers(*args, **kwargs):
        raise AssertionError("a valid payload fell back to the Python checkers")

    monkeypatch.setattr(m.msgpack, "unpackb", no_checkers)
    assert cls.decode(payload).encode() == payload


def _assert_decode_agrees_with_the_checkers(cls, payload):
    assert _outcome(cls.decode, payload) == _outcome(cls.decode_checked, payload)


_BAD_LEAVES = [math.nan, math.inf, -math.inf, 1e300, -1e300, -1, 2**64 - 1, True, 0.5, 7, "x",
               b"x", None, [], {}, [math.nan], [1.0, 0.0, 0.0, 0.0], [1, 0, 0, 0], {"a": math.inf}]


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.__name__)
def test_fast_decode_rejects_exactly_what_the_checkers_reject(cls):
    # msgspec parses first; if it ever let through a value the field checker refuses (a NaN,
    # a bound, a type), the two outcomes differ here
    base = _example(cls).stamped(1).to_dict()
    for key in base:
        for leaf in _BAD_LEAVES:
            for value in (leaf, [leaf] * len(base[key]) if isinstance(base[key], list) else leaf):
                d = dict(base)
                d[key] = value
                _assert_decode_agrees_with_the_checkers(cls, msgpack.packb(d, use_bin_type=True))
        d = dict(base)
        del d[key]
        _assert_decode_agrees_with_the_checkers(cls, msgpack.packb(d))


def _map_with_duplicate(d: dict, key: str, first, last) -> bytes:
    packer = msgpack.Packer(use_bin_type=True)
    out = packer.pack_map_header(len(d) + 1)
    for k, v in d.items():
        out += packer.pack(k) + packer.pack(first if k == key else v)
    return out + packer.pack(key) + packer.pack(last)


@pytest.mark.parametrize(("first", "last"), [(1, 2), (-1, 2), (2, -1), (2.5, 3)])
def test_a_repeated_key_decodes_as_the_checkers_decode_it(first, last):
    d = ImuSample().stamped(1).to_dict()
    _assert_decode_agrees_with_the_checkers(ImuSample, _map_with_duplicate(d, "seq", first, last))


# The fuzz tests below also hold the rejection contract: _outcome catches MessageError only,
# so any other exception out of decode (or decode_checked) fails them.
@settings(max_examples=300, deadline=None)
@given(st.sampled_from(ALL_MESSAGES), st.data())
def test_fuzzed_maps_decode_as_the_checkers_decode_them(cls, data):
    d = _example(cls).stamped(1).to_dict()
    key = data.draw(st.sampled_from(sorted(d)))
    d[key] = data.draw(_values)
    _assert_decode_agrees_with_the_checkers(cls, msgpack.packb(d, use_bin_type=True))


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=300))
def test_fuzzed_bytes_decode_as_the_checkers_decode_them(payload):
    for cls in ALL_MESSAGES:
        _assert_decode_agrees_with_the_checkers(cls, payload)


@pytest.mark.parametrize("norm_offset", [0.0, 0.5, 0.999, 0.9999999, 1.0, 1.0000001, 1.001, 2.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_quaternion_norms_at_the_tolerance_edge_decode_as_the_checkers_decide(norm_offset, sign):
    norm = 1.0 + sign * norm_offset * m.QUAT_NORM_TOLERANCE
    d = _imu_dict(hand_quat=[norm * 0.6, 0.0, norm * 0.8, 0.0])
    _assert_decode_agrees_with_the_checkers(ImuSample, msgpack.packb(d))


@pytest.mark.parametrize("dtype", ["<f8", ">f8", "<f4", "<i8", "?"])
def test_any_numeric_array_is_sent_as_floats(dtype):
    q = np.array([0, 1, 0, 0, 0, 0, 0, 0, 1], dtype=dtype)
    wire = msgpack.unpackb(ArmTarget(q_rad=q).encode())["q_rad"]
    assert wire == [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    assert all(type(v) is float for v in wire)


@dataclasses.dataclass(slots=True, kw_only=True)
class _TaggedArmTarget(ArmTarget):
    """A lab's own message: ArmTarget plus a field (it inherits the vector field q_rad)."""

    tag: str = m._scalar("str", "")


def test_a_subclass_inheriting_a_vector_field_round_trips():
    # the codec once looked the vector's slot up in the subclass's own __dict__ only: KeyError
    msg = _TaggedArmTarget(q_rad=np.linspace(0.0, 0.8, 9), tag="left").stamped(3)
    back = _TaggedArmTarget.decode(msg.encode())
    assert back.tag == "left"
    np.testing.assert_array_equal(back.q_rad, msg.q_rad)
    assert back.encode() == msg.encode()
