"""The 20 human joint angles from 21 keypoints: the inverse of ``common.human.hand`` FK.

A vision tracker gives keypoints only; the joint term of eq 1 and the direct_joint mode need
the human angles, so they are read back from the bone directions with the joint axes of the
human hand model (its docstring fixes them; a unit test checks the round trip). Keypoints
off the model's joint planes (tracker noise) are projected onto them.
"""

from __future__ import annotations

import numpy as np

from common.human.hand import HandShape
from common.rotations import rot_axis_angle_matrix

_EX = np.array([1.0, 0.0, 0.0])
# Keypoint indices of each finger's four points (thumb CMC.. tip, finger MCP .. tip).
_CHAIN = np.array([[1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12], [13, 14, 15, 16],
                   [17, 18, 19, 20]])


class HumanAngleEstimator:
    """Keypoints (21, 3) in the wrist frame [m] -> 20 joint angles [rad] (DOF_NAMES order)."""

    def __init__(self, shape: HandShape | None = None) -> None:
        s = shape or HandShape()
        self._R0 = np.tile(np.eye(3), (5, 1, 1))
        self._R0[0] = rot_axis_angle_matrix(np.array([0.0, 0.0, 1.0]),
                                            np.array(s.thumb_rest_yaw_rad))
        t = s.thumb_flex_tilt_rad
        # Axes as in HandModel: fingers abd about z then flex about y; thumb abd about y,
        # CMC flex about -z, MCP/IP about y tilted toward -z.
        self._a0 = np.array([[0.0, 1.0, 0.0]] + [[0.0, 0.0, 1.0]] * 4)
        self._a1 = np.array([[0.0, 0.0, -1.0]] + [[0.0, 1.0, 0.0]] * 4)
        self._n = np.array([[0.0, np.cos(t), -np.sin(t)]] + [[0.0, 1.0, 0.0]] * 4)
        self._n_x_ex = np.cross(self._n, _EX)  # (5, 3)

    def __call__(self, keypoints_m: np.ndarray) -> np.ndarray:
        kp = np.asarray(keypoints_m, dtype=float)
        pts = kp[_CHAIN]  # (5, 4, 3)
        bones = pts[:, 1:] - pts[:, :-1]  # (5, 3, 3)
        # Bone 1 in the finger's rest frame.
        l1 = np.einsum("fji,fj->fi", self._R0, bones[:, 0])
        q = np.zeros((5, 4))
        # Fingers: dir = Rz(abd) Ry(f) ex = (ca cf, sa cf, -sf).
        q[1:, 0] = np.arctan2(l1[1:, 1], l1[1:, 0])
        q[1:, 1] = np.arctan2(-l1[1:, 2], np.hypot(l1[1:, 0], l1[1:, 1]))
        # Thumb: dir = Ry(a) Rz(-f) ex = (ca cf, -sf, -sa cf).
        q[0, 0] = np.arctan2(-l1[0, 2], l1[0, 0])
        q[0, 1] = np.arctan2(-l1[0, 1], np.hypot(l1[0, 0], l1[0, 2]))
        R = self._R0 @ rot_axis_angle_matrix(self._a0, q[:, 0]) @ rot_axis_angle_matrix(
            self._a1, q[:, 1])
        for k in (1, 2):  # two hinge flexions, all fingers at once
            loc = np.einsum("fji,fj->fi", R, bones[:, k])
            q[:, k + 1] = np.arctan2(np.einsum("fi,fi->f", loc, self._n_x_ex), loc[:, 0])
            R = R @ rot_axis_angle_matrix(self._n, q[:, k + 1])
        return q.reshape(20)


_DEFAULT: HumanAngleEstimator | None = None


def angles_from_keypoints(keypoints_m: np.ndarray, shape: HandShape | None = None) -> np.ndarray:
    """20 human joint angles [rad] (``common.human.hand.DOF_NAMES`` order) from 21 keypoints [m]."""
    global _DEFAULT
    if shape is not None:
        return HumanAngleEstimator(shape)(keypoints_m)
    if _DEFAULT is None:
        _DEFAULT = HumanAngleEstimator()
    return _DEFAULT(keypoints_m)
