"""A simulated operator: looks at the scene, plans in human coordinates, moves arm and hand.

Like a person at the operator station, the :class:`SimOperator` sees the robot hand and
the objects (``robot/scene``, ``robot/state``), feels the exoskeleton
(``operator/feedback``) and moves its own body: a 7-DoF arm (→ three IMU quaternions) and
a 20-DoF hand (→ 19 glove fibres). It knows the arm mapping only as a person would — its
belief of eq 7's per-axis scale ρ and of the body→robot rotation — and inverts that belief
to turn a wanted robot-hand displacement into a human-hand displacement, then solves its
own arm IK. It corrects from what it sees (a closed loop on the observed robot hand, like
visual feedback), so mapping errors still show as slower or curved approaches, not as a
perfect replay of the robot's own targets.

Pure logic: :meth:`SimOperator.tick` takes an :class:`Observation` and returns the human
posture, the device readings and any control :class:`Event` (calibrate, clutch) that the
capture service should perform. No zenoh here; unit tests drive it directly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from common.human.arm import HAND_FRAME_IN_PALM, ArmShape
from common.human.hand import HandModel, default_hand
from common.rotations import (
    quat_from_axis_angle,
    quat_from_matrix,
    quat_multiply,
    quat_normalize,
    quat_slerp,
    quat_to_matrix,
)
from common.sim.operator_arm import READY_POSE_RAD, HumanArmIK, rotvec
from common.sim.operator_devices import SimWearables, WearableParams

__all__ = [
    "Event",
    "Observation",
    "OperatorBeliefs",
    "OperatorOutput",
    "OperatorParams",
    "SimOperator",
]


class OperatorBeliefs(BaseModel):
    """What the operator believes the arm mapping (eq 7) does: its model to invert.

    ``robot Δp = diag(rho) · R_robot_from_body · human Δp``. A person learns roughly this
    from practice; leaving it slightly wrong shows how visual correction copes.
    """

    model_config = ConfigDict(extra="forbid")

    rho: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Eq 7 per-axis scale (robot axes)."""
    q_robot_from_body: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """Rotation from the operator's body frame to the robot base frame [w, x, y, z]."""

    def rotation(self) -> np.ndarray:
        """``R_robot_from_body`` (3×3)."""
        return quat_to_matrix(np.asarray(self.q_robot_from_body, float))

    def matrix(self) -> np.ndarray:
        """``M`` (3×3) with robot Δp = M · human Δp."""
        return np.diag(self.rho) @ self.rotation()


class OperatorParams(BaseModel):
    """How the simulated operator behaves (gains, speeds, calibration timing, force loop)."""

    model_config = ConfigDict(extra="forbid")

    beliefs: OperatorBeliefs = Field(default_factory=OperatorBeliefs)
    wearables: WearableParams = Field(default_factory=WearableParams)
    visual_gain_per_s: float = Field(
        2.5, gt=0.0, description="closed-loop correction rate on the observed robot hand [1/s]")
    hand_speed_m_s: float = Field(0.25, gt=0.0, description="largest human hand speed [m/s]")
    turn_speed_rad_s: float = Field(
        1.0, gt=0.0, description="largest human hand turning speed [rad/s]")
    joint_speed_rad_s: float = Field(3.0, gt=0.0, description="largest human joint speed [rad/s]")
    rearm_on_hold: bool = Field(
        True, description="re-arm the robot (control/arm) when it stops in hold mid-task, as "
                          "an operator pressing 'arm' again would")
    force_feedback: bool = Field(
        True, description="close the hand until the felt force reaches force_threshold_n")
    force_threshold_n: float = Field(
        1.2, gt=0.0, le=6.5, description="felt fingertip force that ends a grasp closure [N]")
    calibration_hold_s: float = Field(1.0, gt=0.0, description="time in each calibration pose")
    robot_wait_s: float = Field(
        30.0, gt=0.0, description="how long to wait for the robot to be armed [s]")
    grasp_squeeze: float = Field(
        0.3, ge=0.0, le=1.0,
        description="extra closure past first felt contact, fraction of what is left (0..1)")


class Event(NamedTuple):
    """A control action the operator performs now (``teleop/<rig>/control/<action>``)."""

    action: str
    args: dict[str, Any]

    @property
    def key(self) -> tuple:
        """A hashable identity (action and arguments), for acknowledgements."""
        return (self.action, tuple(sorted(self.args.items())))


@dataclass
class Observation:
    """What the operator sees and feels at one instant.

    Attributes:
        t_s: session time [s] (monotonic, from the operator's start).
        robot_mode: mode on ``robot/state`` ("" until one arrived).
        robot_reason: why the robot is in that mode (``RobotState.reason``).
        hand_pos_m: robot palm centre in the robot base frame [m] (None until seen).
        hand_rot: robot palm frame axes (3×3 columns) in the base frame (None until seen).
        objects: name → pose ``[x, y, z, qw, qx, qy, qz]`` in the base frame ([m]).
        felt_force_n: fingertip forces the exoskeleton renders (thumb … little) [N].
    """

    t_s: float
    robot_mode: str = ""
    robot_reason: str = ""
    hand_pos_m: np.ndarray | None = None
    hand_rot: np.ndarray | None = None
    objects: dict[str, np.ndarray] = field(default_factory=dict)
    felt_force_n: np.ndarray = field(default_factory=lambda: np.zeros(5))


class OperatorOutput(NamedTuple):
    """One tick of the operator: posture [rad], device readings, phase and events."""

    q7_rad: np.ndarray
    q20_rad: np.ndarray
    imu_quats: np.ndarray
    glove_fibres: np.ndarray
    phase: str
    events: list[Event]


class SimOperator:
    """The operator's state machine: runs a task (a list of steps) tick by tick.

    Args:
        task: the steps to perform (``common.sim.operator_tasks.build_task``).
        params: behaviour and device imperfections.
        arm_shape, hand: the operator's body (adult defaults).
    """

    def __init__(self, task: list, params: OperatorParams | None = None,
                 arm_shape: ArmShape | None = None, hand: HandModel | None = None) -> None:
        self.params = params or OperatorParams()
        self.ik = HumanArmIK(arm_shape)
        self.hand = hand or default_hand()
        self.wearables = SimWearables(self.params.wearables, self.ik.arm)
        self.M = self.params.beliefs.matrix()
        self.M_inv = np.linalg.inv(self.M)
        self.R_rb = self.params.beliefs.rotation()
        self.q7 = np.zeros(7)  # the calibration pose: arm hanging, palm toward the body
        self.q20 = self.hand.pose("flat")
        self.hand_cmd_m, _, _ = self.ik.forward(self.q7)
        self.palm_quat_cmd = self.ik.palm_quat(READY_POSE_RAD)
        self.arm_in_cartesian = False  # joint-space moves (calibration) until engaged
        self.robot_target_m: np.ndarray | None = None
        self.robot_rot_target: np.ndarray | None = None  # wanted robot palm frame (3×3)
        self.speed_scale = 1.0  # slower near objects, as people are
        self._rot_err_rad = 0.0
        self._prev_hand_m = np.zeros(3)
        self._hold_since_s: float | None = None
        self._last_rearm_s = -np.inf
        self.comfort_m = self.ik.forward(READY_POSE_RAD)[0]  # where the hand likes to work
        self._stuck_since_s: float | None = None
        self._reclutch: tuple[float, np.ndarray, np.ndarray] | None = None  # t0, from, to
        self.steps = list(task)
        self.index = -1
        self.events: list[Event] = []
        self.acks: dict[tuple, bool] = {}  # control results reported back (calibrations)
        self.result: dict[str, Any] = {"failed_step": None}
        self.finished = False
        self._reach_m = 0.97 * (self.ik.arm.shape.upper_arm_m + self.ik.arm.shape.forearm_m
                                + self.ik.arm.shape.hand_m)
        self._shoulder = np.asarray(self.ik.arm.shape.shoulder_pos_m, float)
        self._last_t_s: float | None = None

    # ------------------------------------------------------------------ public
    @property
    def phase(self) -> str:
        """Name of the step being performed ("done" at the end, "failed:<step>" on timeout)."""
        if self.finished:
            failed = self.result["failed_step"]
            return "done" if failed is None else f"failed:{failed}"
        if self.index < 0:
            return "start"
        return self.steps[self.index].name

    def acknowledge(self, event: Event, ok: bool) -> None:
        """The capture service's report of a control action: done (True) or refused."""
        self.acks[event.key] = ok

    def emit(self, action: str, **args: Any) -> None:
        """Queue a control action for the capture service to perform."""
        self.events.append(Event(action, args))

    def sample(self, t_s: float) -> OperatorOutput:
        """The devices read again with the posture unchanged (fresh noise and drift): what a
        capture running faster than the operator's motion updates publishes in between."""
        return OperatorOutput(self.q7.copy(), self.q20.copy(),
                              self.wearables.imu_quats(self.q7, t_s),
                              self.wearables.glove_fibres(self.q20), self.phase, [])

    def tick(self, obs: Observation) -> OperatorOutput:
        """Advance by one control period: perceive, decide, move; returns the readings."""
        dt = 0.0 if self._last_t_s is None else max(0.0, obs.t_s - self._last_t_s)
        self._last_t_s = obs.t_s
        if self.index < 0:
            self._next_step(obs)
        while not self.finished:
            step = self.steps[self.index]
            status = step.update(self, obs, dt)
            if status is None:  # still running
                break
            if status is False:
                self.result["failed_step"] = step.name
                self.finished = True
                break
            self._next_step(obs)
        if self.arm_in_cartesian:
            self._servo(obs, dt)
        self._watch_robot(obs)
        events, self.events = self.events, []
        return OperatorOutput(self.q7.copy(), self.q20.copy(),
                              self.wearables.imu_quats(self.q7, obs.t_s),
                              self.wearables.glove_fibres(self.q20), self.phase, events)

    # ------------------------------------------------------------------ motion
    def hand_pos_body_m(self) -> np.ndarray:
        """Where the operator's palm centre is now (body frame [m])."""
        return self.ik.forward(self.q7)[0]

    def robot_error_m(self, obs: Observation) -> float:
        """Distance between the robot-frame target and the observed robot hand [m]."""
        if self.robot_target_m is None or obs.hand_pos_m is None:
            return float("inf")
        return float(np.linalg.norm(self.robot_target_m - obs.hand_pos_m))

    def clamp_reach(self, pos_body_m: np.ndarray, margin: float = 1.0) -> np.ndarray:
        """``pos_body_m`` pulled inside ``margin`` × the arm's reach around the shoulder."""
        off = np.asarray(pos_body_m, float) - self._shoulder
        dist = float(np.linalg.norm(off))
        limit = margin * self._reach_m
        return self._shoulder + off * (limit / dist) if dist > limit else self._shoulder + off

    def palm_quat_for_robot_frame(self, robot_rot: np.ndarray) -> np.ndarray:
        """The human palm orientation q_BP whose hand frame, mapped through the believed
        body→robot rotation, has the robot palm's orientation ``robot_rot`` (3×3, base)."""
        R_bh = self.R_rb.T @ robot_rot  # the hand frame the operator wants, in its body
        return quat_from_matrix(R_bh @ HAND_FRAME_IN_PALM.T)

    def _watch_robot(self, obs: Observation) -> None:
        """Re-arm a robot that stopped by itself after 0.3 s, as an operator would: after a
        hold (commands were late), ``arm``; after a watchdog e-stop (no command for the e-stop
        timeout), ``reset`` then ``arm``. An e-stop someone pressed stays (its reason names
        ``control/estop``)."""
        stalled = obs.robot_mode == "hold" or (
            obs.robot_mode == "estop" and "control/estop" not in obs.robot_reason)
        if not stalled or not self.params.rearm_on_hold:
            self._hold_since_s = None
            return
        if self._hold_since_s is None:
            self._hold_since_s = obs.t_s
        if obs.t_s - self._hold_since_s > 0.3 and obs.t_s - self._last_rearm_s > 2.0:
            if obs.robot_mode == "estop":
                self.emit("reset")
            self.emit("arm")
            self._last_rearm_s = obs.t_s
            self.result["rearms"] = self.result.get("rearms", 0) + 1

    def _turn(self, obs: Observation, dt: float) -> None:
        """Turn the palm so that the observed robot palm frame nears ``robot_rot_target``."""
        if self.robot_rot_target is None or obs.hand_rot is None or dt <= 0.0:
            self._rot_err_rad = 0.0
            return
        if obs.robot_mode != "running":  # the robot does not follow now: wait for it
            return
        w_base = rotvec(self.robot_rot_target @ obs.hand_rot.T)  # base frame [rad]
        self._rot_err_rad = float(np.linalg.norm(w_base))
        w_body = self.R_rb.T @ w_base * self.params.visual_gain_per_s
        speed = float(np.linalg.norm(w_body))
        if speed > self.params.turn_speed_rad_s:
            w_body *= self.params.turn_speed_rad_s / speed
        angle = float(np.linalg.norm(w_body)) * dt
        if angle > 1e-9:
            turn = quat_from_axis_angle(w_body, np.array(angle))
            self.palm_quat_cmd = quat_normalize(quat_multiply(turn, self.palm_quat_cmd))

    def _servo(self, obs: Observation, dt: float) -> None:
        """Visual servo: move the human hand so that the observed robot hand nears the target."""
        p = self.params
        if self._reclutch is not None:
            self._reclutching(obs)
        elif self.robot_target_m is not None and obs.hand_pos_m is not None and dt > 0.0 \
                and obs.robot_mode == "running":  # a robot that does not follow: wait for it
            err_robot = self.robot_target_m - obs.hand_pos_m
            v_human = p.visual_gain_per_s * (self.M_inv @ err_robot)
            speed = float(np.linalg.norm(v_human))
            limit = p.hand_speed_m_s * self.speed_scale
            if self._rot_err_rad > 0.4:  # turn the hand first, then move it
                limit *= 0.15
            if speed > limit:
                v_human *= limit / speed
            self.hand_cmd_m = self.hand_cmd_m + v_human * dt
        # A person cannot reach past arm's length: keep the command inside the reach.
        self.hand_cmd_m = self.clamp_reach(self.hand_cmd_m)
        self._turn(obs, dt)
        step = self.params.joint_speed_rad_s * dt if dt > 0.0 else None
        res = self.ik.solve(self.q7, self.hand_cmd_m, self.palm_quat_cmd, iterations=2,
                            max_step_rad=step)
        self.q7 = res.q7_rad
        # Orientation anti-windup: the wanted palm never runs > 0.3 rad ahead of the real one.
        if res.rot_err_rad > 0.3:
            actual = self.ik.palm_quat(self.q7)
            self.palm_quat_cmd = quat_slerp(actual, self.palm_quat_cmd, 0.3 / res.rot_err_rad)
        # Anti-windup: the command never runs more than 3 cm ahead of the real hand.
        actual = self.ik.forward(self.q7)[0]
        lead = self.hand_cmd_m - actual
        n = float(np.linalg.norm(lead))
        if n > 0.03:
            self.hand_cmd_m = actual + lead * (0.03 / n)
        moved_m_s = float(np.linalg.norm(actual - self._prev_hand_m)) / max(dt, 1e-3)
        self._prev_hand_m = actual
        self._check_stuck(obs, res.pos_err_m, moved_m_s)

    def _check_stuck(self, obs: Observation, ik_err_m: float, hand_speed_m_s: float) -> None:
        """At the edge of its own reach, a person re-clutches: release, move back, engage.

        Stuck: the robot is not there, the own hand wants to go on (the command leads it
        by > 1.5 cm) but has stopped moving (< 1 cm/s), for a second.
        """
        far = self.robot_error_m(obs) > 0.015
        if self._reclutch is not None or not far or ik_err_m < 0.015 or hand_speed_m_s > 0.01:
            self._stuck_since_s = None
            return
        if self._stuck_since_s is None:
            self._stuck_since_s = obs.t_s
        elif obs.t_s - self._stuck_since_s > 1.0:
            here = self.hand_pos_body_m()
            self.emit("clutch", engage=False)
            self._reclutch = (obs.t_s, here, here + 0.6 * (self.comfort_m - here))
            self._stuck_since_s = None
            self.result["reclutches"] = self.result.get("reclutches", 0) + 1

    def _reclutching(self, obs: Observation) -> None:
        """Disengaged: bring the hand back toward the comfortable spot, then engage again."""
        t0, start, goal = self._reclutch
        s = min(1.0, (obs.t_s - t0) / 1.0)
        self.hand_cmd_m = start + (goal - start) * (s * s * (3.0 - 2.0 * s))
        if obs.t_s - t0 >= 1.3:  # moved and settled: engage where the hand is now
            self.emit("clutch", engage=True)
            self.hand_cmd_m = self.hand_pos_body_m()
            self._reclutch = None

    def _next_step(self, obs: Observation) -> None:
        self.index += 1
        if self.index >= len(self.steps):
            self.finished = True
            self.index = len(self.steps) - 1
            return
        self.steps[self.index].start(self, obs)
