"""arm_mapper as its own process over Zenoh: one target per IMU sample with its src_t_ns,
held (engaged = false) until calibrated and engaged, engagement from the measured robot pose
without a jump, invalid IMU samples never answered with a target, solve times in metrics."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from common.config import ZenohConfig
from common.human.arm import ArmShape, HumanArm
from common.messages import ArmTarget, ImuSample, Metrics, RobotState
from common.models.robot import ROBOT_JOINT_NAMES, SLAVE_ARM_JOINT_NAMES
from common.rotations import quat_normalize
from common.transport import MetricsRegistry, Publisher, call_control, full_key, open_session
from common.transport.session import close_session
from tests.conftest import free_port, wait_for

pytestmark = pytest.mark.integration

HUMAN = HumanArm(ArmShape())  # the mapper's default operator
MOUNTS = quat_normalize(np.random.default_rng(5).normal(size=(3, 4)))
WORK_Q7 = np.array([0.35, 0.15, 0.0, 1.45, 0.0, 0.0, 0.0])
Q_ENGAGE = np.array([0.0, 0.1, 0.0, -1.8, 0.0, np.pi / 2 - 1.9, np.pi / 2, 0.0, 0.0])


def imu_sample(q7: np.ndarray) -> ImuSample:
    q = HUMAN.imu_readings(HUMAN.link_quats(q7), MOUNTS)
    return ImuSample(upper_arm_quat=q[0], forearm_quat=q[1], hand_quat=q[2])


class ArmMapperProc:
    def __init__(self, processes, rig: str) -> None:
        self.rig = rig
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.proc = processes.teleop("run", "arm_mapper", "--rig", rig, "--mode", "peer",
                                     "--listen", endpoint, "--log-level", "warning")  # fmt: skip
        self.session = open_session(ZenohConfig(mode="peer", connect=[endpoint]))
        self.targets: list[ArmTarget] = []
        self.metrics: list[Metrics] = []
        self._lock = threading.Lock()
        self._subs = [
            self.session.declare_subscriber(full_key(rig, "robot/arm/target"), self._on_target),
            self.session.declare_subscriber(full_key(rig, "metrics/arm_mapper"), self._on_metrics),
        ]
        reg = MetricsRegistry()
        self.imu_pub = Publisher(self.session, full_key(rig, "operator/imu"), ImuSample, reg, "i")
        self.state_pub = Publisher(self.session, full_key(rig, "robot/state"), RobotState, reg,
                                   "s")  # fmt: skip
        wait_for(lambda: self.metrics or self.proc.poll() is not None, 30.0,
                 what="arm_mapper metrics")  # fmt: skip
        assert self.proc.poll() is None, self.proc.stderr.read().decode()[-2000:]

    def _on_target(self, sample) -> None:
        with self._lock:
            self.targets.append(ArmTarget.decode(sample.payload.to_bytes()))

    def _on_metrics(self, sample) -> None:
        with self._lock:
            self.metrics.append(Metrics.decode(sample.payload.to_bytes()))

    def count(self) -> int:
        with self._lock:
            return len(self.targets)

    def last(self) -> ArmTarget:
        with self._lock:
            return self.targets[-1]

    def send(self, q7: np.ndarray, src_t_ns: int | None = None) -> None:
        self.imu_pub.put(imu_sample(q7), src_t_ns)

    def send_and_wait(self, q7: np.ndarray, src_t_ns: int) -> ArmTarget:
        n = self.count()
        self.send(q7, src_t_ns)
        wait_for(lambda: self.count() > n and self.last().src_t_ns == src_t_ns, 5.0,
                 what="the target of the sample just sent")  # fmt: skip
        return self.last()

    def control(self, action: str, **args):
        return call_control(self.session, self.rig, action, args, timeout_s=5.0)

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        close_session(self.session)


@pytest.fixture
def mapper(processes, rig):
    m = ArmMapperProc(processes, rig)
    yield m
    m.close()


def test_arm_mapper_calibrates_engages_and_tracks_over_zenoh(mapper):
    t = mapper.send_and_wait(np.zeros(7), 111)
    assert (t.status, t.engaged) == ("uncalibrated", False)
    reply = mapper.control("clutch", engage=True)
    assert not reply.ok and "calibrat" in reply.message

    for k in range(5):  # the operator holds the calibration pose
        mapper.send_and_wait(np.zeros(7), 200 + k)
    reply = mapper.control("calibrate", what="imu")
    assert reply.ok, reply.message
    assert mapper.control("calibrate", what="glove").ok  # the hand mapper's business
    t = mapper.send_and_wait(WORK_Q7, 300)
    assert (t.status, t.engaged) == ("disengaged", False)

    robot_q = np.zeros(len(ROBOT_JOINT_NAMES))
    robot_q[[ROBOT_JOINT_NAMES.index(n) for n in SLAVE_ARM_JOINT_NAMES]] = Q_ENGAGE
    mapper.state_pub.put(RobotState(q_rad=robot_q, dq_rad_s=np.zeros_like(robot_q)))
    time.sleep(0.2)
    reply = mapper.control("clutch", engage=True)
    assert reply.ok and "robot/state" in reply.message, reply.message
    t = mapper.send_and_wait(WORK_Q7, 400)
    assert t.engaged and t.status == "ok"
    np.testing.assert_allclose(t.q_rad, Q_ENGAGE, atol=1e-3)  # engagement does not jump

    moved = WORK_Q7 + np.array([0.15, 0.05, 0.0, -0.2, 0.3, 0.1, 0.0])
    for k in range(1, 21):
        t = mapper.send_and_wait(WORK_Q7 + (moved - WORK_Q7) * k / 20, 500 + k)
        assert t.status == "ok"
    assert np.max(np.abs(t.q_rad - Q_ENGAGE)) > 0.05  # the robot follows

    assert mapper.control("clutch", engage=False).ok
    t = mapper.send_and_wait(WORK_Q7, 600)
    assert (t.status, t.engaged) == ("disengaged", False)

    def settled():
        with mapper._lock:
            m = mapper.metrics[-1]
        done = m.values.get("mapper.solves", 0) >= 21 and m.values["clutch"] == "disengaged"
        return m if done else None

    m = wait_for(settled, 5.0, what="metrics after the run")
    assert any(k.startswith("ik_solve") for k in m.latency_ms), m.latency_ms


def test_invalid_imu_samples_get_no_target(mapper):
    mapper.send_and_wait(np.zeros(7), 1)
    assert mapper.control("calibrate", what="imu").ok
    n = mapper.count()
    bad = imu_sample(WORK_Q7)
    bad.forearm_quat[1] = np.nan
    mapper.imu_pub.put(bad, 2)
    scaled = imu_sample(WORK_Q7)
    scaled.hand_quat *= 1.5  # non-unit
    mapper.imu_pub.put(scaled, 3)
    t = mapper.send_and_wait(WORK_Q7, 4)  # a good one after them is answered
    with mapper._lock:
        seen = [x.src_t_ns for x in mapper.targets[n:]]
    assert seen == [4], seen
    assert t.status == "disengaged"
