"""The arm mapper in a closed loop with the simulated operator and a kinematic robot.

No processes, no physics: the operator (``common.sim.operator``) calibrates, engages and
servos on the robot hand it sees; the real ``ArmMapper`` maps its IMU readings; the robot
follows the targets at the iiwa's joint speed limits. The grasp is kinematic (nothing is
lifted), so this checks the arm mapping and the operator's use of it: calibration,
engagement without a jump, and reaching, lifting and holding where the task wants.
"""

from __future__ import annotations

from collections import Counter, deque

import numpy as np
import pytest

from common.human.hand import default_hand
from common.mapping.arm import ArmMapper, ArmMapperParams
from common.models.robot import SLAVE_ARM_JOINT_NAMES, velocity_limits_rad_s
from common.sim.operator import Observation, OperatorParams, SimOperator
from common.sim.operator_tasks import build_task

DT_S = 0.01
ROBOT_HOME = (0.0, 0.2, 0.0, -1.7, 0.0, 0.6, 0.0, 0.0, 0.0)  # the hand over the table
BOTTLE_POSE = np.array([0.55, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0])  # as robot/scene reports it


@pytest.mark.slow
def test_simulated_operator_grasps_through_the_arm_mapper():
    params = OperatorParams()
    op = SimOperator(build_task("grasp_bottle", params, default_hand(), hold_s=1.0), params)
    mapper = ArmMapper(ArmMapperParams(q_home_rad=ROBOT_HOME, max_solve_time_s=0.05))
    q_robot = np.array(ROBOT_HOME)
    step_max = velocity_limits_rad_s(SLAVE_ARM_JOINT_NAMES) * DT_S
    recent: deque[np.ndarray] = deque(maxlen=10)
    statuses: Counter[str] = Counter()
    jump_at_engage = None
    target = q_robot.copy()
    for k in range(int(60.0 / DT_S)):
        pos, rot = mapper.ik.fk(q_robot)
        out = op.tick(Observation(t_s=k * DT_S, robot_mode="running", hand_pos_m=pos,
                                  hand_rot=rot, objects={"bottle": BOTTLE_POSE}))  # fmt: skip
        engaged_now = False
        for ev in out.events:
            if ev.action == "calibrate" and ev.args.get("what") == "imu":
                mapper.calibrate(np.stack(recent))
            elif ev.action == "clutch" and ev.args.get("engage", True):
                engaged_now = mapper.engage(q_robot_rad=q_robot)
            op.acknowledge(ev, True)  # what the capture service reports back
        recent.append(out.imu_quats)
        r = mapper.step(out.imu_quats)
        statuses[r.status] += 1
        if engaged_now:
            jump_at_engage = np.linalg.norm(r.target_pos_m - pos)
        if r.engaged:
            target = r.q_rad
        q_robot = q_robot + np.clip(target - q_robot, -step_max, step_max)
        if op.finished:
            break
    assert op.phase == "done", (op.phase, k * DT_S, dict(statuses))
    assert jump_at_engage is not None and jump_at_engage < 0.005
    # the operator's approach from above brushes the edge of the reach for a few frames
    # (best effort, flagged); more than 2 % would mean the mapping loses the workspace
    assert statuses["clamped"] == 0, dict(statuses)
    assert statuses["unreachable"] <= 0.02 * statuses["ok"], dict(statuses)
    assert statuses["ok"] > 500  # it did work engaged, not only wait
