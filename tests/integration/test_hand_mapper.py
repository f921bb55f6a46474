"""hand_mapper as its own process over Zenoh: nothing published until the glove is calibrated
(flat hand, then fist, through control/calibrate), then one HandTarget per glove sample with
its src_t_ns and the pinch closed; keypoint input works without calibration; solve times and
counters reach the metrics."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from common.config import ZenohConfig
from common.human.glove import GloveSimulator
from common.human.hand import HandModel
from common.messages import GloveSample, HandKeypoints, HandTarget, Metrics
from common.models import HAND_MAPPER_JOINT_NAMES, load_hand_pinocchio
from common.transport import MetricsRegistry, Publisher, call_control, full_key, open_session
from common.transport.session import close_session
from tests.conftest import free_port, wait_for

pytestmark = pytest.mark.integration

HAND = HandModel()


class HandMapperProc:
    def __init__(self, processes, rig: str, *extra: str) -> None:
        self.rig = rig
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.proc = processes.teleop("run", "hand_mapper", "--rig", rig, "--mode", "peer",
                                     "--listen", endpoint, "--log-level", "warning",
                                     "--set", "metrics_period_s=0.2", *extra)
        self.session = open_session(ZenohConfig(mode="peer", connect=[endpoint]))
        self.targets: list[HandTarget] = []
        self.metrics: list[Metrics] = []
        self._lock = threading.Lock()
        self._subs = [
            self.session.declare_subscriber(full_key(rig, "robot/hand/target"), self._on_target),
            self.session.declare_subscriber(full_key(rig, "metrics/hand_mapper"),
                                            self._on_metrics),
        ]
        reg = MetricsRegistry()
        self.glove_pub = Publisher(self.session, full_key(rig, "operator/glove"), GloveSample,
                                   reg, "g")
        self.kp_pub = Publisher(self.session, full_key(rig, "operator/hand_keypoints"),
                                HandKeypoints, reg, "k")
        wait_for(lambda: self.metrics or self.proc.poll() is not None, 30.0,
                 what="hand_mapper metrics")
        assert self.proc.poll() is None, self.proc.stderr.read().decode()[-2000:]

    def _on_target(self, sample) -> None:
        with self._lock:
            self.targets.append(HandTarget.decode(sample.payload.to_bytes()))

    def _on_metrics(self, sample) -> None:
        with self._lock:
            self.metrics.append(Metrics.decode(sample.payload.to_bytes()))

    def count(self) -> int:
        with self._lock:
            return len(self.targets)

    def last(self) -> HandTarget:
        with self._lock:
            return self.targets[-1]

    def wait_target(self, src_t_ns: int) -> HandTarget:
        wait_for(lambda: self.count() and self.last().src_t_ns == src_t_ns, 10.0,
                 what=f"the target of sample {src_t_ns}")
        return self.last()

    def control(self, action: str, **args):
        return call_control(self.session, self.rig, action, args, timeout_s=5.0)

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        close_session(self.session)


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
