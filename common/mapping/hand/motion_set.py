"""The fixed human motion set the hand mappers are measured on (deterministic, >= 1000 frames).

A tour through the canonical poses of ``common.human.hand`` — open, a pinch of the thumb with
each finger (also pinch to pinch), tripod, lateral, power grasps of cylinders of several
diameters, fist — with smooth (cosine) transitions in joint space and a hold on every pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.human.hand import HandModel, default_hand

POWER_DIAMETERS_M = (0.03, 0.045, 0.06, 0.08)
_TOUR = (
    "open", "pinch_index", "open", "pinch_middle", "open", "pinch_ring", "open",
    "pinch_little", "open", "pinch_index", "pinch_middle", "open", "tripod", "lateral", "open",
    *(f"power_{d:.3f}" for d in POWER_DIAMETERS_M), "fist", "open",
)  # fmt: skip


@dataclass(frozen=True)
class MotionSet:
    """Frames of human motion with labels."""

    q20_rad: np.ndarray  # (N, 20) human joint angles
    keypoints_m: np.ndarray  # (N, 21, 3) wrist frame
    pose: list[str]  # the pose held, or "a->b" during a transition
    holding: np.ndarray  # (N,) bool: the frame is in a pose's hold phase
    pinch_finger: list[str | None]  # finger pinched by the thumb on pinch hold frames
    power: np.ndarray  # (N,) bool: power-grasp hold frames

    def __len__(self) -> int:
        return len(self.pose)

    @property
    def pinch(self) -> np.ndarray:
        return np.array([f is not None for f in self.pinch_finger])


def _pose_q(hand: HandModel, name: str) -> np.ndarray:
    if name.startswith("power_"):
        return hand.power_grasp(float(name.removeprefix("power_")))
    return hand.pose(name)


def build_motion_set(hand: HandModel | None = None, transition_frames: int = 50,
                     hold_frames: int = 25) -> MotionSet:
    """The motion set for ``hand`` (default adult hand): 1 hold + transitions per tour step."""
    hand = hand or default_hand()
    qs, poses, holding, pinch, power = [], [], [], [], []

    def hold(name: str) -> None:
        q = _pose_q(hand, name)
        for _ in range(hold_frames):
            qs.append(q)
            poses.append(name)
            holding.append(True)
            pinch.append(name.removeprefix("pinch_") if name.startswith("pinch_") else None)
            power.append(name.startswith("power_"))

    hold(_TOUR[0])
    for a, b in zip(_TOUR[:-1], _TOUR[1:], strict=True):
        qa, qb = _pose_q(hand, a), _pose_q(hand, b)
        s = 0.5 - 0.5 * np.cos(np.pi * np.arange(1, transition_frames + 1) / transition_frames)
        for si in s:
            qs.append((1.0 - si) * qa + si * qb)
            poses.append(f"{a}->{b}")
            holding.append(False)
            pinch.append(None)
            power.append(False)
        hold(b)
    q = np.asarray(qs)
    return MotionSet(
        q20_rad=q,
        keypoints_m=hand.keypoints_m(q),
        pose=poses,
        holding=np.asarray(holding),
        pinch_finger=pinch,
        power=np.asarray(power),
    )
