"""Tasks of the simulated trials and their success criteria, computed from ``robot/scene``.

The paper's criterion (grasp tasks): the object is lifted at least ``LIFT_HEIGHT_M`` above the
table and held there for at least ``HOLD_S`` without a break. Heights come from the
``SceneState`` poses alone: the robot driver publishes the table top as the scene entry named
``TABLE_NAME`` (its pose is the centre of the top surface), and an object's lift is its height
now minus its height at rest (the first scene sample of the trial, taken while it stands on
the table), so the criterion needs no object geometry.

    crit = criterion_for("grasp_bottle")
    for scene in scenes:               # SceneState messages, in order
        crit.update(scene)
    result = crit.result()             # TaskResult(success, lift_height_m, hold_s, ...)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from common.messages import SceneState

LIFT_HEIGHT_M = 0.05  # paper: object ≥ 5 cm above the table
HOLD_S = 5.0  # paper: held for ≥ 5 s
TABLE_NAME = "table"  # SceneState entry: pose of the table top surface centre


@dataclass(frozen=True)
class TaskSpec:
    """A scripted task: the scene objects it needs and what success means.

    ``target`` is the object that must be lifted; for a stacking task ``support`` is the
    object it must end up resting on.
    """

    name: str
    objects: tuple[str, ...]
    target: str
    support: str | None = None
    lift_height_m: float = LIFT_HEIGHT_M
    hold_s: float = HOLD_S


TASKS: dict[str, TaskSpec] = {
    "grasp_bottle": TaskSpec("grasp_bottle", ("bottle",), "bottle"),
    "pinch_phone": TaskSpec("pinch_phone", ("phone",), "phone"),
    # The upper block must rest on the lower one (lifted by ≥ lift_height_m with respect to
    # its own rest height and within the support's footprint) for hold_s.
    "stack_blocks": TaskSpec("stack_blocks", ("red_block", "green_block"), "red_block",
                             support="green_block", hold_s=2.0),
}


def task_spec(name: str) -> TaskSpec:
    """The :class:`TaskSpec` called ``name``: one of :data:`TASKS`, or ``grasp_<object>``
    (lift and hold that one object, as ``grasp_bottle`` does). Raises KeyError listing the
    known tasks."""
    if name in TASKS:
        return TASKS[name]
    obj = name.removeprefix("grasp_")
    if obj and obj != name:
        return TaskSpec(name, (obj,), obj)
    raise KeyError(f"unknown task {name!r}; tasks: {sorted(TASKS)} or grasp_<object>")


class TaskResult(NamedTuple):
    """Outcome of a trial so far.

    success: the criterion was met at some point; lift_height_m: the largest lift of the
    target seen [m]; hold_s: the longest unbroken time the target was lifted enough [s];
    table_clearance_m: the target's height above the table top at its highest [m] (its
    origin's height, not its lowest point).
    """

    task: str
    success: bool
    lift_height_m: float
    hold_s: float
    table_clearance_m: float


class LiftHoldCriterion:
    """Object lifted ≥ ``lift_height_m`` above its rest height for ≥ ``hold_s`` unbroken.

    With ``support`` set, the target must also lie over the support (horizontal distance
    below ``footprint_m``): a stacked block, not one held in the air beside the stack.
    Time is the scene messages' ``t_ns`` (the publisher's wall clock).
    """

    def __init__(self, spec: TaskSpec, footprint_m: float = 0.03) -> None:
        self.spec = spec
        self.footprint_m = footprint_m
        self._rest_z_m: float | None = None
        self._table_z_m: float | None = None
        self._since_ns: int | None = None
        self._best_lift_m = 0.0
        self._best_hold_s = 0.0
        self._best_clearance_m = -np.inf
        self._success = False

    def reset(self) -> None:
        """Start a new trial (the next scene sample gives the new rest height)."""
        self.__init__(self.spec, self.footprint_m)

    def update(self, scene: SceneState) -> bool:
        """Feed one scene sample; returns True once the criterion has been met.

        Raises:
            KeyError: the scene lacks the target (or support) object — wrong objects in the
                robot driver's config (``objects = [...]``).
        """
        poses = np.asarray(scene.poses, dtype=float).reshape(-1, 7)
        index = {n: i for i, n in enumerate(scene.names)}
        for needed in (self.spec.target, self.spec.support):
            if needed is not None and needed not in index:
                raise KeyError(f"task {self.spec.name!r} needs object {needed!r}; the scene has "
                               f"{list(scene.names)}: set the robot driver's objects = "
                               f"{list(self.spec.objects)}")
        pos_m = poses[index[self.spec.target], :3]
        if self._rest_z_m is None:
            self._rest_z_m = float(pos_m[2])
        if TABLE_NAME in index:
            self._table_z_m = float(poses[index[TABLE_NAME], 2])
        lift_m = float(pos_m[2]) - self._rest_z_m
        self._best_lift_m = max(self._best_lift_m, lift_m)
        if self._table_z_m is not None:
            self._best_clearance_m = max(self._best_clearance_m, float(pos_m[2]) - self._table_z_m)
        ok = lift_m >= self.spec.lift_height_m
        if ok and self.spec.support is not None:
            support_xy = poses[index[self.spec.support], :2]
            ok = float(np.hypot(*(pos_m[:2] - support_xy))) <= self.footprint_m
        if ok:
            if self._since_ns is None:
                self._since_ns = scene.t_ns
            held_s = (scene.t_ns - self._since_ns) * 1e-9
            self._best_hold_s = max(self._best_hold_s, held_s)
            if held_s >= self.spec.hold_s:
                self._success = True
        else:
            self._since_ns = None
        return self._success

    def result(self) -> TaskResult:
        """The outcome so far."""
        clearance = self._best_clearance_m if np.isfinite(self._best_clearance_m) else 0.0
        return TaskResult(self.spec.name, self._success, self._best_lift_m, self._best_hold_s,
                          clearance)


def criterion_for(task: str) -> LiftHoldCriterion:
    """A fresh success criterion for ``task`` (a name :func:`task_spec` knows)."""
    return LiftHoldCriterion(task_spec(task))
