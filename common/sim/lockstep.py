"""The closed loop of ``teleop up --task`` in one process and in simulated time.

The same pieces as the service stack — the simulated operator (``common.sim.operator``), the
glove calibration and hybrid hand mapper, the arm mapper, the safety guard, the MuJoCo
robot and eq 9 — wired in lockstep instead of over Zenoh: every 10 ms operator tick the
operator reads what it sees and feels, its glove and IMU readings are mapped, the targets
go through the guard, and the physics runs five 2 ms control ticks. The mappers get a large
solve budget, so a run ends the same way on a busy machine as on a quiet one (the service
stack's wall-clock budgets do not); that makes it the place to iterate on a task before
confirming it through ``teleop up``::

    result = run_task("grasp_bottle")     # LockstepResult(success=True, lift_height_m=…)

One core, about half real time for ``grasp_bottle``.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from common.force import ForceMapper
from common.human.glove import GloveCalibration, GloveCalibrationError, TwoPoseCalibrator
from common.human.hand import default_hand
from common.mapping.arm import ArmInputError, ArmMapper
from common.mapping.hand import create_mapper, load_mapping
from common.messages import SceneState
from common.models import (
    HAND_MAPPER_JOINT_NAMES,
    ROBOT_JOINT_NAMES,
    joint_limits_rad,
    velocity_limits_rad_s,
)
from common.safety import SafetyGuard
from common.safety.robot_guard import ARM_STREAM, HAND_STREAM, robot_guard
from common.service_configs import (
    ArmMapperConfig,
    ForceMapperConfig,
    HandMapperConfig,
    RobotDriverConfig,
)
from common.sim.operator import Event, Observation, OperatorParams, SimOperator
from common.sim.operator_tasks import build_task
from common.sim.robot_sim import RobotSim
from common.sim.robot_view import RobotHandView
from common.sim.tasks import LiftHoldCriterion, criterion_for

__all__ = ["LockstepResult", "run_task"]

OPERATOR_DT_S = 0.01  # capture and operator rate of `teleop up` (100 Hz)
SCENE_EVERY = 3  # robot/scene at ~31 Hz, as the robot driver publishes it

TickFn = Callable[[float, RobotSim, SimOperator, SafetyGuard, LiftHoldCriterion], None]


class LockstepResult(NamedTuple):
    """Outcome of one lockstep run (the fields of ``teleop up --json`` it can give)."""

    task: str
    success: bool
    lift_height_m: float
    hold_s: float
    operator_phase: str
    sim_time_s: float
    operator_result: dict[str, Any]


def run_task(task: str = "grasp_bottle", duration_s: float = 110.0, *,
             operator: OperatorParams | None = None, lift_m: float = 0.12, hold_s: float = 7.0,
             solve_budget_s: float = 0.1, stop_on_success_s: float | None = 0.5,
             on_tick: TickFn | None = None) -> LockstepResult:
    """Run ``task`` through the whole loop in simulated time.

    Args:
        task: a task of ``common.sim.operator_tasks.build_task``.
        duration_s: simulated time limit [s].
        operator: the operator's behaviour (default ``OperatorParams()``).
        lift_m, hold_s: how high and how long the operator lifts and holds [m], [s] (the
            capture service's ``SimOperatorConfig`` defaults).
        solve_budget_s: wall-clock budget of each hand and arm mapper solve [s]; large, so
            their evaluation caps end the solves and the run does not depend on the machine.
        stop_on_success_s: end this long after the criterion is met [s] (None: run on until
            the operator is done or ``duration_s``).
        on_tick: called after every operator tick with (sim time [s], robot, operator,
            guard, criterion), to record or inspect a run.

    Raises:
        KeyError: an unknown task (the message lists the tasks).
    """
    params = operator or OperatorParams()
    hand = default_hand()
    op = SimOperator(build_task(task, params, hand, lift_m=lift_m, hold_s=hold_s), params,
                     hand=hand)
    crit = criterion_for(task)
    view = RobotHandView()

    hm_cfg = HandMapperConfig()
    mapping = load_mapping(hm_cfg.mapping)
    mapping = mapping.model_copy(update={"solver": mapping.solver.model_copy(
        update={"max_time_s": solve_budget_s})})
    hand_mapper = create_mapper(mapping, hm_cfg.mode)
    hand_out = np.array([hand_mapper.joint_names.index(n) for n in HAND_MAPPER_JOINT_NAMES])
    am_cfg = ArmMapperConfig()
    arm_mapper = ArmMapper(am_cfg.mapping.model_copy(update={"max_solve_time_s": solve_budget_s}))
    force = ForceMapper(ForceMapperConfig().force_law)

    rd = RobotDriverConfig(objects=list(crit.spec.objects))
    sim = RobotSim(rd.objects)
    q_rad = np.zeros(len(ROBOT_JOINT_NAMES))
    sim.read_q(q_rad)
    guard = robot_guard(rd, joint_limits_rad(ROBOT_JOINT_NAMES),
                        velocity_limits_rad_s(ROBOT_JOINT_NAMES), q_rad, 0.0)
    slave = guard.streams[ARM_STREAM]  # the arm joints' indices in q_rad
    guard.arm(q_rad, 0.0)  # `teleop up` arms the robot at start (auto_arm)
    sim.command(guard.command_rad)

    glove = TwoPoseCalibrator(hm_cfg.calibration_samples, hand)
    imu_recent: deque[np.ndarray] = deque(maxlen=am_cfg.calibration_samples)
    glove_cal: GloveCalibration | None = None
    forces_n = np.zeros(15)
    poses = np.empty(7 * len(sim.scene_names))
    obs = Observation(t_s=0.0)
    n_sub = max(1, int(round(OPERATOR_DT_S / sim.timestep_s)))
    t_s, k, success_at_s = 0.0, 0, None

    def perform(ev: Event) -> None:
        """The control action the capture service would call, on the in-process pieces."""
        nonlocal glove_cal
        ok = True
        if ev.action == "calibrate" and ev.args.get("what") == "imu":
            try:  # as arm_mapper answers control/calibrate
                arm_mapper.calibrate(np.stack(imu_recent))
            except ArmInputError:
                ok = False
        elif ev.action == "calibrate" and ev.args.get("what") == "glove":
            try:  # as hand_mapper answers control/calibrate
                cal = glove.record(str(ev.args.get("pose", "")))
            except GloveCalibrationError:
                ok = False
            else:
                if cal is not None:
                    glove_cal = cal
                    hand_mapper.reset()
        elif ev.action == "clutch":
            if ev.args.get("engage", True):
                arm_mapper.engage(q_robot_rad=q_rad[slave].copy())
            else:
                arm_mapper.disengage()
        elif ev.action == "arm":
            guard.arm(q_rad, t_s)
        elif ev.action == "reset":
            guard.reset(t_s)
        op.acknowledge(ev, ok)

    while t_s < duration_s:
        # what the operator sees and feels
        sim.read_q(q_rad)
        obs.t_s = t_s
        obs.hand_pos_m, obs.hand_rot = view.palm_pose(q_rad)
        obs.robot_mode, obs.robot_reason = guard.mode.value, guard.reason
        if k % SCENE_EVERY == 0:
            sim.scene_poses(poses)
            scene = SceneState(names=sim.scene_names, poses=poses.copy())
            scene.t_ns = int(round(t_s * 1e9))
            crit.update(scene)
            obs.objects = dict(zip(sim.scene_names, poses.reshape(-1, 7).copy(), strict=True))
        sim.fingertip_forces_world_n(forces_n)
        obs.felt_force_n = force.update(forces_n.reshape(5, 3), t_s).copy()
        out = op.tick(obs)
        glove.add(out.glove_fibres)
        imu_recent.append(out.imu_quats)
        for ev in out.events:
            perform(ev)
        # the mappers
        arm = arm_mapper.step(out.imu_quats)
        if arm.engaged and arm.status != "uncalibrated":
            guard.submit(ARM_STREAM, arm.q_rad, t_s)
        else:
            guard.keepalive(ARM_STREAM, t_s)
        if glove_cal is not None:
            q20 = glove_cal.q20(out.glove_fibres, hand)
            r = hand_mapper.map(hand.keypoints_m(q20), q20)
            if r.ok:
                guard.submit(HAND_STREAM, r.q_rad[hand_out], t_s)
            else:
                guard.keepalive(HAND_STREAM, t_s)
        # the robot: control ticks of one physics step each
        for _ in range(n_sub):
            t_s += sim.timestep_s
            sim.command(guard.update(t_s))
            sim.step(1)
        k += 1
        if on_tick is not None:
            on_tick(t_s, sim, op, guard, crit)
        res = crit.result()
        if res.success and stop_on_success_s is not None:
            success_at_s = t_s if success_at_s is None else success_at_s
            if t_s - success_at_s >= stop_on_success_s:
                break
        if op.finished:
            break
    res = crit.result()
    return LockstepResult(task, bool(res.success), float(res.lift_height_m), float(res.hold_s),
                          op.phase, round(t_s, 3), dict(op.result))
