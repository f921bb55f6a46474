"""hand_mapper as its own process over Zenoh: nothing published until the glove is calibrated
(flat hand, then fist, through control/calibrate), then one HandTarget per glove sample with
its src_t_ns and the pinch closed; keypoint input works without calibration; solve times and
counters reach the metrics."""

from __future__ import annotations

import numpy as np
import pytest

from common.human.glove import GloveSimulator
from common.human.hand import HandModel
from common.messages import GloveSample, HandKeypoints, HandTarget
from common.models import HAND_MAPPER_JOINT_NAMES, load_hand_pinocchio
from tests.conftest import wait_for
from tests.service_process import ServiceProcess

pytestmark = pytest.mark.integration

HAND = HandModel()


class HandMapperProc(ServiceProcess):
    def __init__(self, processes, rig: str, *extra: str) -> None:
        super().__init__(processes, rig, "hand_mapper", "robot/hand/target", HandTarget, *extra)
        self.glove_pub = self.publisher("operator/glove", GloveSample)
        self.kp_pub = self.publisher("operator/hand_keypoints", HandKeypoints)
        keypoint_input = any("input=" in a and "keypoints" in a for a in extra)
        self.wait_up(self.kp_pub if keypoint_input else self.glove_pub)

    @property
    def targets(self) -> list[HandTarget]:
        return self.outputs

    def wait_target(self, src_t_ns: int) -> HandTarget:
        return self.wait_output(src_t_ns)


@pytest.fixture
def glove_mapper(processes, rig):
    m = HandMapperProc(processes, rig)
    yield m
    m.close()


def _pinch_gap_m(q23: np.ndarray) -> float:
    import pinocchio as pin

    model = load_hand_pinocchio()
    data = model.createData()
    q = pin.neutral(model)
    for name, v in zip(HAND_MAPPER_JOINT_NAMES, q23, strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = v
    pin.framesForwardKinematics(model, data, q)
    tip = {n: data.oMf[model.getFrameId(n)].translation for n in ("thumb_tip", "index_tip")}
    return float(np.linalg.norm(tip["thumb_tip"] - tip["index_tip"]))


def test_glove_is_calibrated_then_mapped_with_src_t_ns(glove_mapper):
    m = glove_mapper
    glove = GloveSimulator(seed=3, noise_units=0.5)
    for k in range(5):  # uncalibrated: no target
        m.glove_pub.put(GloveSample(fibres=glove.read(HAND.pose("flat"))), 10 + k)
    # the operator holds the pose until the mapper has it (a query may overtake samples)
    wait_for(lambda: m.metrics and m.metrics[-1].counters.get("operator/glove.received", 0)
             >= 5, 10.0, what="flat-hand samples received")
    reply = m.control("calibrate", what="glove", pose="flat")
    assert reply.ok and "fist" in reply.message, reply.message
    assert m.count() == 0
    for k in range(25):
        m.glove_pub.put(GloveSample(fibres=glove.read(HAND.pose("fist"))), 100 + k)
    wait_for(lambda: m.metrics and m.metrics[-1].counters.get("operator/glove.received", 0)
             >= 30, 10.0, what="glove samples received")
    reply = m.control("calibrate", what="glove", pose="fist")
    assert reply.ok and "calibrated" in reply.message, reply.message
    assert m.count() == 0  # nothing went out before the calibration

    pinch = HAND.pose("pinch_index")
    for k in range(40):  # open -> pinch over 40 samples
        q = (k / 39) * pinch
        m.glove_pub.put(GloveSample(fibres=glove.read(q)), 1000 + k)
        t = m.wait_target(1000 + k)
    assert t.q_rad.shape == (len(HAND_MAPPER_JOINT_NAMES),)
    assert t.mode == "hybrid"
    assert t.pinch_mask & 1  # thumb-index pinch detected
    assert _pinch_gap_m(t.q_rad) < 0.008  # glove calibration error included

    def reported():
        with m._lock:
            last = m.metrics[-1]
        return last if last.values.get("mapper.frames", 0) >= 40 else None

    last = wait_for(reported, 5.0, what="mapper counters in metrics")
    assert last.values["calibrated"] == "yes"
    assert any(k.startswith("solve") for k in last.latency_ms), last.latency_ms


def test_keypoint_input_needs_no_calibration(processes, rig):
    m = HandMapperProc(processes, rig, "--set", 'input="keypoints"',
                       "--set", 'mode="direct_cartesian"')
    try:
        kp = HAND.keypoints_m(HAND.pose("fist"))
        # From the open hand to a fist in one step: the eq 1 smoothness term (w3) lets the
        # mapper cover it over a few frames, as a glove streaming at its rate would give.
        for src in range(70, 78):
            m.kp_pub.put(HandKeypoints(keypoints_m=kp.reshape(-1)), src)
            t = m.wait_target(src)
        assert t.mode == "direct_cartesian"
        names = list(HAND_MAPPER_JOINT_NAMES)
        assert t.q_rad[names.index("index_pip")] > 0.5  # the fist is followed
        bad = kp.copy()
        bad[5, 0] = np.nan
        m.kp_pub.put(HandKeypoints(keypoints_m=bad.reshape(-1)), 78)
        m.kp_pub.put(HandKeypoints(keypoints_m=kp.reshape(-1)), 79)
        m.wait_target(79)
        with m._lock:
            assert 78 not in [x.src_t_ns for x in m.targets]  # NaN dropped before the mapper
    finally:
        m.close()
