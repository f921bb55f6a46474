"""What the simulated operator does: calibration, then a task made of small steps.

A task is a list of :class:`Step` objects (one short class per kind of motion, as mink has
one per task): hold a posture, wait for the robot, engage the clutch, reach a point next
to an object, shape or close the hand (until a felt force, with force feedback), move by
an offset, hold, release. :func:`build_task` assembles the standard sequences —
``grasp_<object>`` (reach, grasp, lift, hold), ``pinch_phone`` and ``stack_blocks`` —
from what a person knows about each object (:data:`OBJECTS`: its size and how to hold it).

A step's :meth:`Step.update` returns None while running, True when done and False when it
failed (timed out far from its goal); the operator then stops and reports the step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from common.human.hand import HandModel
from common.human.preshape import open_thumb_opposed
from common.models.casia_hand import PALM_CENTER_POS_M
from common.sim.grasp_specs import GRASP_SPECS
from common.sim.operator import Event, Observation, OperatorParams, SimOperator
from common.sim.operator_arm import READY_POSE_RAD
from common.sim.tasks import TABLE_NAME

__all__ = [
    "OBJECTS",
    "TASK_NAMES",
    "THUMB_ALONGSIDE_RAD",
    "CloseHand",
    "Engage",
    "FeelGrip",
    "Hold",
    "MatchRobot",
    "MoveBy",
    "ObjectInfo",
    "Posture",
    "Reach",
    "ShapeHand",
    "Step",
    "WaitFor",
    "build_task",
    "grasp_spec_name",
    "power_grasp_pose",
    "side_grasp_frame",
    "top_pinch_frame",
]

TargetFn = Callable[[SimOperator, Observation], np.ndarray | None]
FrameFn = Callable[[SimOperator, Observation], np.ndarray | None]  # wanted palm frame (3×3)


def _min_jerk(s: float) -> float:
    """Minimum-jerk profile on [0, 1]: how people move between two postures."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


class Step:
    """One motion of the operator. Subclasses override :meth:`update` (and :meth:`start`)."""

    def __init__(self, name: str, timeout_s: float | None = None) -> None:
        self.name = name
        self.timeout_s = timeout_s
        self.t0_s = 0.0

    def start(self, op: SimOperator, obs: Observation) -> None:
        """Called once when the step begins."""
        self.t0_s = obs.t_s

    def elapsed_s(self, obs: Observation) -> float:
        """Time since the step began [s]."""
        return obs.t_s - self.t0_s

    def timed_out(self, obs: Observation) -> bool:
        """True once ``timeout_s`` has passed."""
        return self.timeout_s is not None and self.elapsed_s(obs) > self.timeout_s

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        """Advance; None while running, True when done, False when failed."""
        raise NotImplementedError


class Posture(Step):
    """Move the joints to a posture (minimum jerk), hold it; optionally emit an event in it.

    With an event (a calibration), the operator keeps holding the pose until the event is
    acknowledged (:meth:`SimOperator.acknowledge`), asks again every ``retry_s`` if it was
    refused or unanswered, and fails the step after ``ack_timeout_s``.
    """

    def __init__(self, name: str, q7_rad: np.ndarray, q20_rad: np.ndarray, move_s: float,
                 hold_s: float, event: Event | None = None, event_at_s: float = 0.0,
                 retry_s: float = 2.0, ack_timeout_s: float = 30.0) -> None:
        super().__init__(name)
        self.retry_s, self.ack_timeout_s = retry_s, ack_timeout_s
        self.q7_goal = np.asarray(q7_rad, float)
        self.q20_goal = np.asarray(q20_rad, float)
        self.move_s, self.hold_s = move_s, hold_s
        self.event, self.event_at_s = event, event_at_s
        self._sent = False

    def start(self, op: SimOperator, obs: Observation) -> None:
        super().start(op, obs)
        op.arm_in_cartesian = False
        self.q7_from, self.q20_from = op.q7.copy(), op.q20.copy()
        self._sent_at: float | None = None

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        t = self.elapsed_s(obs)
        s = _min_jerk(t / self.move_s) if self.move_s > 0 else 1.0
        op.q7 = self.q7_from + s * (self.q7_goal - self.q7_from)
        op.q20 = self.q20_from + s * (self.q20_goal - self.q20_from)
        acked = True
        if self.event is not None:
            ack = op.acks.get(self.event.key)
            acked = ack is True
            due = self._sent_at is None or (ack is False and t - self._sent_at >= self.retry_s)
            if due and t >= self.move_s + self.event_at_s:
                op.acks.pop(self.event.key, None)
                op.events.append(self.event)
                self._sent_at = t
            if not acked and t > self.move_s + self.ack_timeout_s:
                return False
        if acked and t >= self.move_s + self.hold_s:
            op.hand_cmd_m = op.hand_pos_body_m()
            return True
        return None


class WaitFor(Step):
    """Wait until ``ready(obs)``; fail after ``timeout_s``."""

    def __init__(self, name: str, ready: Callable[[Observation], bool],
                 timeout_s: float) -> None:
        super().__init__(name, timeout_s)
        self.ready = ready

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        if self.ready(obs):
            return True
        return False if self.timed_out(obs) else None


class MatchRobot(Step):
    """Before engaging, get the own hand ready for the motion ahead, as a person does.

    Turn it to look like the robot hand (as mapped): with a relative orientation mapping,
    hand turns then feel natural. Place it so that the planned robot motion (``plan``: the
    first goal of the task) maps to a hand path centred on the comfortable ready position,
    rather than one that runs out of arm's reach.
    """

    def __init__(self, name: str = "match_robot", plan: TargetFn | None = None,
                 tol_m: float = 0.01, tol_rad: float = 0.15, timeout_s: float = 6.0) -> None:
        super().__init__(name, timeout_s)
        self.plan = plan
        self.tol_m, self.tol_rad = tol_m, tol_rad

    def start(self, op: SimOperator, obs: Observation) -> None:
        super().start(op, obs)
        op.arm_in_cartesian = False
        centre = op.hand_pos_body_m()
        self.pos_m = centre
        goal = None if self.plan is None or obs.hand_pos_m is None else self.plan(op, obs)
        if goal is not None:
            self.pos_m = op.clamp_reach(centre - 0.5 * (op.M_inv @ (goal - obs.hand_pos_m)),
                                        margin=0.85)
        self.quat = None if obs.hand_rot is None else op.palm_quat_for_robot_frame(obs.hand_rot)

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        res = op.ik.solve(op.q7, self.pos_m, self.quat, iterations=2,
                          max_step_rad=0.5 * op.params.joint_speed_rad_s * max(dt, 1e-3))
        op.q7 = res.q7_rad
        if res.pos_err_m < self.tol_m and res.rot_err_rad < self.tol_rad and \
                self.elapsed_s(obs) > 0.5:
            return True
        return True if self.timed_out(obs) else None  # close enough: the servo corrects


class Engage(Step):
    """Engage the arm clutch at the current posture and hold still while the mapper latches."""

    def __init__(self, name: str = "engage", settle_s: float = 0.6) -> None:
        super().__init__(name)
        self.settle_s = settle_s

    def start(self, op: SimOperator, obs: Observation) -> None:
        super().start(op, obs)
        op.emit("clutch", engage=True)
        op.hand_cmd_m = op.hand_pos_body_m()
        op.palm_quat_cmd = op.ik.palm_quat(op.q7)
        op.robot_target_m = None
        op.arm_in_cartesian = True

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        return True if self.elapsed_s(obs) >= self.settle_s else None


class Reach(Step):
    """Bring the robot hand to ``target(op, obs)`` (robot base frame [m]) by visual servoing.

    Done once within ``tol_m`` for ``settle_s``. ``track`` re-reads the target every tick
    (follow the object); otherwise it is fixed at the start. On timeout the step fails only
    if the hand is still more than ``3 · tol_m`` away (a person would accept close enough).
    """

    def __init__(self, name: str, target: TargetFn, tol_m: float = 0.01, settle_s: float = 0.3,
                 timeout_s: float = 15.0, track: bool = False,
                 orient: FrameFn | None = None, speed_scale: float = 1.0) -> None:
        super().__init__(name, timeout_s)
        self.target, self.tol_m, self.settle_s, self.track = target, tol_m, settle_s, track
        self.orient = orient
        self.speed_scale = speed_scale
        self._inside_since: float | None = None

    def start(self, op: SimOperator, obs: Observation) -> None:
        super().start(op, obs)
        self._inside_since = None
        self._active_s = 0.0
        op.speed_scale = self.speed_scale
        if self.orient is not None:
            frame = self.orient(op, obs)
            if frame is not None:
                op.robot_rot_target = frame
        goal = self.target(op, obs)
        if goal is not None:
            op.robot_target_m = np.asarray(goal, float)

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        if self.track or op.robot_target_m is None:
            goal = self.target(op, obs)
            if goal is not None:
                op.robot_target_m = np.asarray(goal, float)
        if obs.robot_mode == "running":
            self._active_s += dt  # the timeout counts only while the robot follows
        err = op.robot_error_m(obs)
        if err <= self.tol_m:
            if self._inside_since is None:
                self._inside_since = obs.t_s
            if obs.t_s - self._inside_since >= self.settle_s:
                return True
        else:
            self._inside_since = None
        if self.timeout_s is not None and self._active_s > self.timeout_s:
            return err <= 3.0 * self.tol_m
        return None


class MoveBy(Reach):
    """Move the robot hand by ``delta_m`` (robot base frame) from where the last target was."""

    def __init__(self, name: str, delta_m: tuple[float, float, float], tol_m: float = 0.01,
                 settle_s: float = 0.2, timeout_s: float = 10.0, speed_scale: float = 1.0) -> None:
        self.delta_m = np.asarray(delta_m, float)
        super().__init__(name, self._goal, tol_m, settle_s, timeout_s, track=False,
                         speed_scale=speed_scale)
        self._base: np.ndarray | None = None

    def start(self, op: SimOperator, obs: Observation) -> None:
        if op.robot_target_m is not None:
            self._base = op.robot_target_m.copy()
        else:
            self._base = None if obs.hand_pos_m is None else obs.hand_pos_m.copy()
        super().start(op, obs)

    def _goal(self, op: SimOperator, obs: Observation) -> np.ndarray | None:
        if self._base is None and obs.hand_pos_m is not None:
            self._base = obs.hand_pos_m.copy()
        return None if self._base is None else self._base + self.delta_m


class ShapeHand(Step):
    """Move the fingers to a posture over ``duration_s`` (minimum jerk); the arm keeps servoing."""

    def __init__(self, name: str, q20_rad: np.ndarray, duration_s: float) -> None:
        super().__init__(name)
        self.q20_goal = np.asarray(q20_rad, float)
        self.duration_s = duration_s

    def start(self, op: SimOperator, obs: Observation) -> None:
        super().start(op, obs)
        self.q20_from = op.q20.copy()

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        s = _min_jerk(self.elapsed_s(obs) / self.duration_s)
        op.q20 = self.q20_from + s * (self.q20_goal - self.q20_from)
        return True if s >= 1.0 else None


class CloseHand(Step):
    """Close toward ``q20_grasp`` over ``duration_s``, each digit on its own.

    With force feedback on (``OperatorParams.force_feedback``) a digit stops closing when its
    fingertip's felt force reaches ``force_threshold_n``, then squeezes a little further
    (``grasp_squeeze`` of its remaining closure) and keeps that grip, as a person closes
    each finger until it touches. Without feedback the hand closes all the way.
    ``closure`` is the mean closure of the five digits (0 open … 1 the grasp pose).
    """

    def __init__(self, name: str, q20_grasp: np.ndarray, duration_s: float = 1.5) -> None:
        super().__init__(name)
        self.q20_goal = np.asarray(q20_grasp, float)
        self.duration_s = duration_s

    def start(self, op: SimOperator, obs: Observation) -> None:
        super().start(op, obs)
        self.q20_from = op.q20.copy()
        self.digit_closure = np.zeros(5)
        self.digit_limit = np.ones(5)
        self.touched = np.zeros(5, dtype=bool)

    @property
    def closure(self) -> float:
        return float(self.digit_closure.mean())

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        p = op.params
        if p.force_feedback:
            new = (~self.touched) & (np.asarray(obs.felt_force_n) >= p.force_threshold_n)
            if new.any():
                c = self.digit_closure[new]
                self.digit_limit[new] = np.minimum(1.0, c + p.grasp_squeeze * (1.0 - c) + 0.05)
                self.touched |= new
                op.result.setdefault("contact_closure", round(float(c.min()), 3))
        self.digit_closure = np.minimum(self.digit_limit,
                                        self.digit_closure + dt / self.duration_s)
        per_dof = np.repeat(self.digit_closure, 4)  # 4 DoF per digit, thumb first
        op.q20 = self.q20_from + per_dof * (self.q20_goal - self.q20_from)
        return True if np.all(self.digit_closure >= self.digit_limit) else None


class FeelGrip(Step):
    """Before lifting, wait until the grip feels right: ``fingers`` fingers (not counting the
    thumb, which the side power grasp lays alongside the object) pressing for ``settle_s``
    (felt force ≥ the threshold) — the robot's fingers lag the glove. Goes on after
    ``timeout_s`` anyway (without force feedback there is nothing to feel)."""

    def __init__(self, name: str, fingers: int = 3, timeout_s: float = 3.0,
                 settle_s: float = 0.3) -> None:
        super().__init__(name, timeout_s)
        self.fingers, self.settle_s = fingers, settle_s
        self._since: float | None = None

    def start(self, op: SimOperator, obs: Observation) -> None:
        super().start(op, obs)
        self._since = None

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        felt = np.asarray(obs.felt_force_n) >= op.params.force_threshold_n
        if int(felt[1:].sum()) >= self.fingers:
            self._since = obs.t_s if self._since is None else self._since
            if obs.t_s - self._since >= self.settle_s:
                return True
        else:
            self._since = None
        return True if self.timed_out(obs) else None


class Hold(Step):
    """Keep still (the arm keeps servoing on its target) for ``duration_s``."""

    def __init__(self, name: str, duration_s: float) -> None:
        super().__init__(name)
        self.duration_s = duration_s

    def update(self, op: SimOperator, obs: Observation, dt: float) -> bool | None:
        return True if self.elapsed_s(obs) >= self.duration_s else None


# --------------------------------------------------------------------------- objects


@dataclass(frozen=True)
class ObjectInfo:
    """What the operator knows of an object (robot scale).

    The sizes are read by the side grasps only; a pinch from above takes where and how wide
    from its ``GRASP_SPECS`` entry.

    Attributes:
        half_width_m: half its width across the grasp (radius of a bottle) [m].
        grasp_height_m: height of the grasp point above the object's reported position [m].
        grip: "power" (wrap the hand around it) or "pinch" (thumb against index).
        diameter_m: size to shape a power grasp for [m].
        spec: the ``GRASP_SPECS`` entry the operator grasps it as (None: the object's
            name); a pinch whose spec approaches from the top is picked from above.
    """

    half_width_m: float = 0.03
    grasp_height_m: float = 0.0
    grip: str = "power"
    diameter_m: float = 0.07
    spec: str | None = None


#: What the operator knows of each object, sizes as a person would estimate them by eye (for
#: the side grasps). Names are robot/scene object names.
OBJECTS: dict[str, ObjectInfo] = {
    # the palm centre a little above the middle: the little finger (lowest, thumb up) clears
    # the table even when the hand is tilted
    "bottle": ObjectInfo(half_width_m=0.035, grasp_height_m=0.015, diameter_m=0.07),
    "phone": ObjectInfo(half_width_m=0.006, grasp_height_m=0.0, grip="pinch",
                        diameter_m=0.012),
    "red_block": ObjectInfo(grip="pinch"),
    "green_block": ObjectInfo(grip="pinch"),
    "yellow_block": ObjectInfo(grip="pinch"),
    # pinched from above by the top of its narrow faces (GRASP_SPECS["cleanser_bottle_top"])
    "cleanser_bottle": ObjectInfo(grip="pinch", spec="cleanser_bottle_top"),
    # lying on the table: pinched from above across its body at the balance point, the
    # pinch levelled (GRASP_SPECS["flashlight_level"])
    "flashlight": ObjectInfo(grip="pinch", spec="flashlight_level"),
    "wine_glass": ObjectInfo(half_width_m=0.042, grasp_height_m=0.13, diameter_m=0.084),
    # the rest of Fig. 10's rigid objects, all pinched from above (their GRASP_SPECS say where)
    "hammer": ObjectInfo(grip="pinch"),
    "glasses": ObjectInfo(grip="pinch"),
    "headphones": ObjectInfo(grip="pinch"),
    "binoculars": ObjectInfo(grip="pinch"),
    "teapot": ObjectInfo(grip="pinch"),
    "cup": ObjectInfo(half_width_m=0.035, diameter_m=0.07),
}

ROBOT_TO_HUMAN_SCALE = 1.0 / 1.5  # the robot hand is about 1.5× a human hand (eq 2's α)


def side_grasp_frame(name: str, heading_rad: float = 0.5 * np.pi) -> FrameFn:
    """Palm frame for grasping upright object ``name`` from its side, thumb up.

    ``heading_rad`` turns the palm normal about the vertical away from the line from the
    robot base to the object: 0 has the palm facing away from the robot (fingers across
    that line); π/2 (default) has the forearm along the reach with the fingers pointing
    away from the robot and the palm facing left, as a person grasps a bottle in front of
    them with the right hand. From the robot's start pose (fingers down, palm toward the
    base) that is a 100° turn the arm follows smoothly; the palm facing away needs 150°,
    which winds the iiwa's last joint onto its limit, and the arm IK then swings through
    another configuration and sweeps the hand into the table.
    """

    def frame(op: SimOperator, obs: Observation) -> np.ndarray | None:
        pose = obs.objects.get(name)
        if pose is None:
            return None
        phi = float(np.arctan2(pose[1], pose[0])) + heading_rad
        facing = np.array([np.cos(phi), np.sin(phi), 0.0])  # the palm normal
        y = np.array([0.0, 0.0, 1.0])  # thumb up
        z = -facing  # dorsal away from the object: the palm faces it
        return np.stack([np.cross(y, z), y, z], axis=1)

    return frame


def _grasp_point(name: str, standoff_m: float, lead_m: float = 0.06,
                 frame_fn: FrameFn | None = None, above_m: float = 0.0) -> TargetFn:
    """Palm-centre target beside object ``name``: the palm facing it, ``standoff_m`` away.

    The palm faces its frame's −z, so the palm centre goes on the object's +z_palm side; it
    is shifted back along the fingers by ``lead_m`` so the object sits in front of the
    knuckles, under the proximal links, where a power grasp wraps (the palm centre is
    about 6 cm behind the knuckles of the 1.5× robot hand). The frame is ``frame_fn``'s (the wanted
    grasp orientation) or, without one, the robot palm's as seen when the step starts.
    """
    info = OBJECTS.get(name, ObjectInfo())
    memo: dict[str, np.ndarray] = {}

    def target(op: SimOperator, obs: Observation) -> np.ndarray | None:
        pose = obs.objects.get(name)
        if pose is None or obs.hand_rot is None:
            return None
        if "rot" not in memo:  # the approach direction a person picks once, at the start
            wanted = None if frame_fn is None else frame_fn(op, obs)
            memo["rot"] = obs.hand_rot.copy() if wanted is None else wanted
        R = memo["rot"]
        dorsal, fingers = R[:, 2], R[:, 0]
        centre = np.asarray(pose[:3], float) + np.array([0.0, 0.0, info.grasp_height_m + above_m])
        return centre + dorsal * (info.half_width_m + standoff_m) - fingers * lead_m

    return target


#: The ``palm_center`` site (what the operator sees of the robot hand) in the robot wrist
#: frame the hand mapping uses [m] (the palm body's frame: the same axes).
PALM_CENTER_IN_WRIST_M = np.array(PALM_CENTER_POS_M)


def _heading_rad(quat_wxyz: np.ndarray) -> float:
    """Heading (rotation about the vertical) [rad] of an orientation [w, x, y, z]."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def top_pinch_frame(name: str, close_dir_wrist: np.ndarray, pitch_rad: float = 0.6,
                    symmetry_rad: float = 0.5 * np.pi, yaw_rad: float = 0.0) -> FrameFn:
    """Palm frame for pinching object ``name`` from above: palm down, fingers tipped down
    ``pitch_rad`` [rad], the operator's closing direction (``close_dir_wrist``, wrist frame)
    along the object's heading + ``yaw_rad`` [rad]
    (``common.sim.grasp_trials.top_grasp_rotation``)."""

    from common.sim.grasp_trials import top_grasp_rotation  # mujoco: only for these tasks

    def frame(op: SimOperator, obs: Observation) -> np.ndarray | None:
        pose = obs.objects.get(name)
        if pose is None:
            return None
        return top_grasp_rotation(close_dir_wrist, np.asarray(pose[:2], float),
                                  _heading_rad(pose[3:7]) + yaw_rad, pitch_rad, symmetry_rad)

    return frame


def _top_pinch_point(name: str, grip_wrist_m: np.ndarray, frame_fn: FrameFn, *,
                     offset_m: tuple[float, float], height_m: float, back_m: float = 0.0,
                     as_seen: bool = False) -> TargetFn:
    """Palm-centre target that puts the operator's pinch point on object ``name``.

    ``grip_wrist_m`` is where the object sits in the operator's pinch, scaled to the robot
    hand (robot wrist frame [m]). The object's point is ``offset_m`` from its origin in its
    horizontal frame [m] (a balance point) at ``height_m`` above the table top [m] (the
    origin's height if no table is seen); ``back_m`` backs the hand off along its dorsal axis
    (the pre-grasp above the object). The frame is chosen once, when the step starts.
    ``as_seen`` aims with the robot palm frame as the operator sees it now rather than the
    chosen one: the pinch point is about 13 cm from the palm centre, so a palm turned 10-14°
    from the wanted frame (what the loop leaves) puts it 2-3 cm off; a person watching the
    fingers corrects that.
    """
    memo: dict[str, np.ndarray] = {}

    def target(op: SimOperator, obs: Observation) -> np.ndarray | None:
        pose = obs.objects.get(name)
        if pose is None:
            return None
        if "rot" not in memo:
            rot = frame_fn(op, obs)
            if rot is None:
                return None
            memo["rot"] = rot
        R = obs.hand_rot if as_seen and obs.hand_rot is not None else memo["rot"]
        yaw = _heading_rad(pose[3:7])
        c, s = np.cos(yaw), np.sin(yaw)
        point = np.asarray(pose[:3], float) + np.array(
            [c * offset_m[0] - s * offset_m[1], s * offset_m[0] + c * offset_m[1], 0.0])
        table = obs.objects.get(TABLE_NAME)
        if table is not None:
            point[2] = float(table[2]) + height_m
        return point + R @ (PALM_CENTER_IN_WRIST_M - grip_wrist_m) + back_m * R[:, 2]

    return target


def _top_pinch_steps(name: str, hand: HandModel, spec_name: str, prefix: str = ""
                     ) -> list[Step]:
    """Pick ``name`` up to a pinch from above, as the Fig. 6 trials grasp ``spec_name``
    (``common.sim.grasp_specs.GRASP_SPECS``): the hand arrives open with the thumb opposed,
    the robot hand goes where the object sits in the operator's own pinch (scaled to the
    robot hand), above it first, then in; the fingers close to the named pinch pose."""
    from common.sim.grasp_trials import human_grasp_frame  # mujoco: only for these tasks

    spec = GRASP_SPECS[spec_name]
    pinch = hand.pose(spec.human_pose)
    open_opposed = open_thumb_opposed(hand, pinch)
    grip_h_m, close_dir = human_grasp_frame(hand, spec, 1.0 / ROBOT_TO_HUMAN_SCALE)
    grip_m = grip_h_m / ROBOT_TO_HUMAN_SCALE
    frame = top_pinch_frame(name, close_dir, spec.hand_pitch_rad, spec.symmetry_rad,
                            spec.hand_yaw_rad)
    where = dict(offset_m=spec.grasp_offset_m, height_m=spec.grasp_height_m)
    return [
        ShapeHand(f"{prefix}open", open_opposed, 0.6),
        Reach(f"{prefix}approach", _top_pinch_point(name, grip_m, frame, back_m=0.08, **where),
              tol_m=0.02, orient=frame),
        Reach(f"{prefix}reach", _top_pinch_point(name, grip_m, frame, as_seen=True, **where),
              tol_m=0.01, settle_s=0.4, speed_scale=0.5, track=True),
        CloseHand(f"{prefix}pinch", pinch, duration_s=1.2),
        Hold(f"{prefix}settle_grip", 0.4),
    ]


def _place_on(held: str, support: str, block_m: float, clearance_m: float) -> TargetFn:
    """Palm target that puts the held object ``clearance_m`` above the top of ``support``.

    The hand-to-object offset is measured when the carry starts (a person sees how the
    block sits in the hand) and the support is tracked, so the block lands on it.
    """
    memo: dict[str, np.ndarray] = {}

    def target(op: SimOperator, obs: Observation) -> np.ndarray | None:
        if held not in obs.objects or support not in obs.objects or obs.hand_pos_m is None:
            return None
        if "offset" not in memo:
            memo["offset"] = obs.hand_pos_m - np.asarray(obs.objects[held][:3], float)
        top = np.asarray(obs.objects[support][:3], float) + np.array([0.0, 0.0, block_m])
        return top + memo["offset"] + np.array([0.0, 0.0, clearance_m])

    return target


def _robot_running(obs: Observation) -> bool:
    return obs.robot_mode in ("armed", "running") and obs.hand_pos_m is not None


def calibration_steps(params: OperatorParams, hand: HandModel,
                      plan: TargetFn | None = None) -> list[Step]:
    """The operator's calibration routine, then the working posture and clutch engage.

    IMU calibration pose (arm hanging, palm toward the body), then the glove's fist and
    flat-hand poses, each held for ``calibration_hold_s`` with the calibrate call half-way
    through, so the mapper averages readings taken in the pose. The flat hand comes last:
    the hand mapper maps from the second calibration on, and a fist as its first frame
    (thumb folded under the fingers) sometimes left the robot thumb folded into the palm at
    its joint limits for the rest of the run when the mapper's solves were cut short by its
    time budget on a loaded machine — the thumb then knocked the bottle over on the reach.
    ``plan`` is the task's first robot-hand goal, which the operator prepares its posture
    for (:class:`MatchRobot`).
    """
    hold = params.calibration_hold_s
    q7_zero = np.zeros(7)
    open_hand = hand.pose("open")
    return [
        Posture("imu_calibration", q7_zero, open_hand, 0.3, hold,
                Event("calibrate", {"what": "imu"}), 0.5 * hold),
        Posture("glove_fist", q7_zero, hand.pose("fist"), 0.7, hold,
                Event("calibrate", {"what": "glove", "pose": "fist"}), 0.5 * hold),
        Posture("glove_flat", q7_zero, hand.pose("flat"), 0.7, hold,
                Event("calibrate", {"what": "glove", "pose": "flat"}), 0.5 * hold),
        Posture("ready", READY_POSE_RAD, open_hand, 2.0, 0.3),
        WaitFor("wait_robot", _robot_running, timeout_s=params.robot_wait_s),
        MatchRobot(plan=plan),
        Engage(),
    ]


#: Thumb of the side power grasp (thumb_cmc_abd, thumb_cmc_flex, thumb_mcp_flex, thumb_ip
#: [rad]): laid along the object, not opposed. With the thumb up, the 1.5× robot thumb
#: (MCP 12 cm above the palm centre) opposes onto the bottle's shoulder and presses it into
#: the table (~50 N measured) instead of wrapping it, and tips it out of the fingers on the
#: lift; laid alongside, the fingers alone press the bottle into the palm.
THUMB_ALONGSIDE_RAD = (0.0, 0.3, 0.2, 0.1)


def power_grasp_pose(hand: HandModel, diameter_m: float) -> np.ndarray:
    """The operator's side power grasp (human ``q20`` [rad]) of an object ``diameter_m`` wide
    (robot scale): the fingers of ``HandModel.power_grasp`` at half the object's human-scale
    diameter, so that a finger still has closure left when it touches (it stops there by
    feel and squeezes on), and the thumb :data:`THUMB_ALONGSIDE_RAD`."""
    q = hand.power_grasp(max(0.01, 0.5 * diameter_m * ROBOT_TO_HUMAN_SCALE))
    q[:4] = THUMB_ALONGSIDE_RAD
    return q


def _power_grasp_steps(name: str, hand: HandModel, lift_m: float, hold_s: float) -> list[Step]:
    info = OBJECTS.get(name, ObjectInfo())
    # Flat, open hand on the way in: curled fingers would hook the object, and a thumb
    # out of the palm plane would knock it over before the palm is there.
    preshape = hand.pose("open")
    grasp = power_grasp_pose(hand, info.diameter_m)
    frame = side_grasp_frame(name)
    return [
        ShapeHand("preshape", preshape, 0.8),
        # away from the object first (the robot may start right above it), then beside and
        # above it, turning the hand on the way; then down; then in
        MoveBy("clear", (-0.08, 0.0, 0.08), tol_m=0.03, settle_s=0.0, timeout_s=8.0),
        Reach("approach", _grasp_point(name, 0.15, frame_fn=frame, above_m=0.25), tol_m=0.03,
              settle_s=0.3, timeout_s=25.0, orient=frame),
        Reach("descend", _grasp_point(name, 0.10, frame_fn=frame), tol_m=0.015, settle_s=0.3,
              timeout_s=15.0, speed_scale=0.5),
        # the palm on the object: with a gap of 1.5 cm the fingers wrap it without pressing
        # it into the palm and it slips on the lift
        Reach("reach", _grasp_point(name, 0.0, lead_m=0.045, frame_fn=frame), tol_m=0.01,
              settle_s=0.4, timeout_s=15.0, speed_scale=0.4),
        CloseHand("grasp", grasp, duration_s=1.8),
        FeelGrip("feel_grip", fingers=3),
        MoveBy("lift", (0.0, 0.0, lift_m), tol_m=0.015, timeout_s=12.0, speed_scale=0.4),
        Hold("hold", hold_s),
    ]


def _pinch_steps(name: str, hand: HandModel, lift_m: float, hold_s: float,
                 finger: str = "index") -> list[Step]:
    pinch = hand.pose(f"pinch_{finger}")
    preshape = 0.35 * pinch
    preshape[0] = pinch[0]  # thumb opposed, ready to meet the finger
    return [
        ShapeHand("preshape", preshape, 0.8),
        Reach("approach", _grasp_point(name, 0.08, lead_m=-0.04), tol_m=0.02, timeout_s=20.0),
        Reach("reach", _grasp_point(name, 0.0, lead_m=-0.04), tol_m=0.01, settle_s=0.4),
        CloseHand("pinch", pinch, duration_s=1.5),
        Hold("settle_grip", 0.4),
        MoveBy("lift", (0.0, 0.0, lift_m), tol_m=0.015),
        Hold("hold", hold_s),
    ]


def _stack_steps(hand: HandModel, pairs: tuple[tuple[str, str], ...], block_m: float
                 ) -> list[Step]:
    """Pick each block and put it on its support: (held, support) pairs, in order.

    Each block is pinched from above, thumb against index across two faces
    (:func:`_top_pinch_steps`, as the Fig. 6 trials pinch the red block). From the side, the
    palm centre had to go 1.6 cm above the table beside the block: out of reach, the first
    reach timed out.
    """
    steps: list[Step] = []
    release = open_thumb_opposed(hand, hand.pose(GRASP_SPECS["red_block"].human_pose))
    for name, support in pairs:
        pick = _top_pinch_steps(name, hand, "red_block", prefix=f"{name}:")
        steps += pick + [
            MoveBy(f"{name}:lift", (0.0, 0.0, block_m + 0.06)),
            Reach(f"{name}:carry", _place_on(name, support, block_m, 0.03), tol_m=0.012),
            Reach(f"{name}:lower", _place_on(name, support, block_m, 0.004), tol_m=0.008),
            ShapeHand(f"{name}:release", release, 0.6),
            MoveBy(f"{name}:retreat", (0.0, 0.0, 0.08)),
            Hold(f"{name}:watch", 2.5),
        ]
    return steps


def grasp_spec_name(name: str) -> str:
    """The ``GRASP_SPECS`` entry the operator grasps object ``name`` as."""
    info = OBJECTS.get(name)
    return name if info is None or info.spec is None else info.spec


def _pinched_from_above(name: str) -> bool:
    """Objects the operator picks up with a pinch from above (as the Fig. 6 precision grasps)."""
    info = OBJECTS.get(name)
    spec = GRASP_SPECS.get(grasp_spec_name(name))
    return info is not None and info.grip == "pinch" and spec is not None \
        and spec.approach == "top"


def _top_pinch_grasp_steps(name: str, hand: HandModel, lift_m: float, hold_s: float
                           ) -> list[Step]:
    return _top_pinch_steps(name, hand, grasp_spec_name(name)) + [
        MoveBy("lift", (0.0, 0.0, lift_m), tol_m=0.015, timeout_s=12.0, speed_scale=0.4),
        Hold("hold", hold_s),
    ]


TASK_NAMES: tuple[str, ...] = ("grasp_bottle", "pinch_phone", "stack_blocks") + tuple(
    f"grasp_{n}" for n in OBJECTS
    if (OBJECTS[n].grip == "power" and n != "bottle") or _pinched_from_above(n))


def build_task(task: str, params: OperatorParams, hand: HandModel, *, lift_m: float = 0.12,
               hold_s: float = 6.5, block_m: float = 0.06, calibrate: bool = True) -> list[Step]:
    """The steps of ``task`` (``grasp_<object>``, ``pinch_phone``, ``stack_blocks``).

    ``grasp_<object>`` is a side power grasp (bottle, wine glass, cup), or a pinch from above
    for every object whose ``GRASP_SPECS`` entry approaches from the top (the blocks and the
    other rigid objects of Fig. 10).

    Args:
        lift_m: how high to lift [m] (the success criterion wants ≥ 0.05 m).
        hold_s: how long to hold it up [s] (the criterion wants ≥ 5 s).
        block_m: block edge [m] (stack_blocks puts the red block on the green one, the
            order of ``common.sim.tasks``).
        calibrate: start with the calibration routine and clutch engage.

    Raises:
        KeyError: unknown task, listing the valid ones.
    """
    if task == "pinch_phone":
        body = _pinch_steps("phone", hand, lift_m, hold_s)
    elif task == "stack_blocks":
        body = _stack_steps(hand, (("red_block", "green_block"),), block_m)
    elif task.startswith("grasp_") and _pinched_from_above(task.removeprefix("grasp_")):
        body = _top_pinch_grasp_steps(task.removeprefix("grasp_"), hand, lift_m, hold_s)
    elif task.startswith("grasp_"):
        body = _power_grasp_steps(task.removeprefix("grasp_"), hand, lift_m, hold_s)
    else:
        raise KeyError(f"unknown operator task {task!r}; tasks: {', '.join(TASK_NAMES)} "
                       "(or grasp_<object name on robot/scene>)")
    if not calibrate:
        return body
    # The operator prepares its posture for the grasp itself (the lowest, farthest goal).
    reaches = [step for step in body if isinstance(step, Reach)]
    goal = next((r for r in reaches if r.name.endswith("reach")), reaches[0] if reaches else None)
    return calibration_steps(params, hand, None if goal is None else goal.target) + body
