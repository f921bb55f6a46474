"""arm_mapper as its own process over Zenoh: one target per IMU sample with its src_t_ns,
held (engaged = false) until calibrated and engaged, engagement from the measured robot pose
without a jump, invalid IMU samples never answered with a target, solve times in metrics."""

from __future__ import annotations

import time

import numpy as np
import pytest

from common.human.arm import ArmShape, HumanArm
from common.messages import ArmTarget, ImuSample, RobotState
from common.models.robot import ROBOT_JOINT_NAMES, SLAVE_ARM_JOINT_NAMES
from common.rotations import quat_normalize
from tests.conftest import wait_for
from tests.service_process import ServiceProcess

pytestmark = pytest.mark.integration

HUMAN = HumanArm(ArmShape())  # the mapper's default operator
MOUNTS = quat_normalize(np.random.default_rng(5).normal(size=(3, 4)))
WORK_Q7 = np.array([0.35, 0.15, 0.0, 1.45, 0.0, 0.0, 0.0])
Q_ENGAGE = np.array([0.0, 0.1, 0.0, -1.8, 0.0, np.pi / 2 - 1.9, np.pi / 2, 0.0, 0.0])


def imu_sample(q7: np.ndarray) -> ImuSample:
    q = HUMAN.imu_readings(HUMAN.link_quats(q7), MOUNTS)
    return ImuSample(upper_arm_quat=q[0], forearm_quat=q[1], hand_quat=q[2])


class ArmMapperProc(ServiceProcess):
    def __init__(self, processes, rig: str) -> None:
        super().__init__(processes, rig, "arm_mapper", "robot/arm/target", ArmTarget)
        self.imu_pub = self.publisher("operator/imu", ImuSample)
        self.state_pub = self.publisher("robot/state", RobotState)
        self.wait_up(self.imu_pub, self.state_pub)

    @property
    def targets(self) -> list[ArmTarget]:
        return self.outputs

    def send(self, q7: np.ndarray, src_t_ns: int | None = None) -> None:
        self.imu_pub.put(imu_sample(q7), src_t_ns)

    def send_and_wait(self, q7: np.ndarray, src_t_ns: int) -> ArmTarget:
        self.send(q7, src_t_ns)
        return self.wait_output(src_t_ns, 5.0)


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
