"""Eq 7 motion modification and the target orientation, relative to the pose at engagement.

Position (eq 7), with ``R_BR`` the fixed rotation from the operator's body frame to the
robot base frame and ``ρ`` per robot-base axis:

    pos_TA = pos_RA0 + diag(ρ) · R_BR · (P_h − P_h0)

Orientation: eq 8 tracks ``quat_TA``, which the paper equates to the calibrated palm
quaternion ``Q_p``. Composed with the fixed rotations so that the robot hand keeps its own
orientation at engagement and then turns as the operator's hand turns (about the same axes
once mapped into the base frame):

    quat_TA = q_BR ⊗ Q_p ⊗ Q_p0⁻¹ ⊗ q_BR⁻¹ ⊗ quat_RA0          ("relative", the default)

This equals ``q_BR ⊗ Q_p ⊗ C`` with the constant ``C = Q_p0⁻¹ ⊗ q_BR⁻¹ ⊗ quat_RA0`` fixed
at engagement: eq 8's ``Q_p`` composed with fixed frame rotations. ``"absolute"`` instead
uses ``C = q_PH`` (the human hand frame of ``common.human.hand`` in the palm link), so the
robot hand frame (same axis convention) copies the operator's hand orientation in the base
frame whatever the engagement pose; it re-indexes position only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from common.human.arm import HAND_FRAME_IN_PALM_QUAT
from common.rotations import (
    check_unit_quat,
    quat_conjugate,
    quat_left_matrix,
    quat_multiply,
    quat_normalize,
    quat_right_matrix,
    quat_to_matrix,
)

__all__ = ["MotionMap", "MotionParams"]


@dataclass(frozen=True)
class MotionParams:
    """Eq 7 parameters.

    Attributes:
        rho: eq 7 per-axis scale (ρ1, ρ2, ρ3) along the robot base axes [-]. The paper gives
            no values; 1 keeps the operator's motion at scale.
        q_base_from_body: fixed rotation operator body frame → robot base frame [w, x, y, z].
            Identity: the operator faces the robot's +x (the workspace side).
        orientation: "relative" or "absolute" (module docstring).
    """

    rho: tuple[float, float, float] = (1.0, 1.0, 1.0)
    q_base_from_body: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    orientation: Literal["relative", "absolute"] = "relative"

    def __post_init__(self) -> None:
        rho = np.asarray(self.rho, float)
        if rho.shape != (3,) or not np.all(np.isfinite(rho)) or np.any(rho <= 0):
            raise ValueError(f"rho must be 3 positive scales, got {self.rho}")
        check_unit_quat(np.asarray(self.q_base_from_body, float), name="q_base_from_body")
        if self.orientation not in ("relative", "absolute"):
            raise ValueError(
                f"orientation must be 'relative' or 'absolute', got {self.orientation!r}"
            )


class MotionMap:
    """Human hand pose (body frame) → robot hand target (base frame), re-indexed on engage."""

    def __init__(self, params: MotionParams | None = None) -> None:
        self.params = params or MotionParams()
        self._rho = np.asarray(self.params.rho, float)
        self._q_br = quat_normalize(np.asarray(self.params.q_base_from_body, float))
        self._human_pos0 = np.zeros(3)
        self._robot_pos0 = np.zeros(3)
        self._R_br = quat_to_matrix(self._q_br)
        self._q_const = np.array([1.0, 0.0, 0.0, 0.0])  # C of the module docstring
        self._quat_map = np.eye(4)  # q ↦ q_BR ⊗ q ⊗ C as one 4×4 matrix
        self.indexed = False

    def reindex(
        self,
        human_pos_m: np.ndarray,
        human_quat: np.ndarray,
        robot_pos_m: np.ndarray,
        robot_quat: np.ndarray,
    ) -> None:
        """Set the references: the current human hand pose maps to the current robot pose.

        Called at engagement (and re-engagement after a clutch release): the target
        right after equals ``robot_pos_m`` / ``robot_quat``, so the robot does not jump.
        """
        self._human_pos0[:] = human_pos_m
        self._robot_pos0[:] = robot_pos_m
        if self.params.orientation == "relative":
            # C = Q_p0⁻¹ ⊗ q_BR⁻¹ ⊗ quat_RA0
            self._q_const[:] = quat_multiply(
                quat_multiply(quat_conjugate(human_quat), quat_conjugate(self._q_br)),
                robot_quat,
            )
        else:
            self._q_const[:] = HAND_FRAME_IN_PALM_QUAT
        self._quat_map[:] = quat_left_matrix(self._q_br) @ quat_right_matrix(self._q_const)
        self.indexed = True

    def target(
        self, human_pos_m: np.ndarray, human_quat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(pos_TA [m] (3,), quat_TA (4,))`` in the robot base frame (eq 7 and above).

        Raises:
            RuntimeError: before the first ``reindex`` (nothing to be relative to).
        """
        if not self.indexed:
            raise RuntimeError("MotionMap.target before reindex(): engage the clutch first")
        delta_base = self._R_br @ (np.asarray(human_pos_m, float) - self._human_pos0)
        pos = self._robot_pos0 + self._rho * delta_base
        quat = self._quat_map @ np.asarray(human_quat, float)
        return pos, quat / np.linalg.norm(quat)
