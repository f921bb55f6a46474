"""Human arm inverse kinematics for the simulated operator: palm position + orientation → q7.

The simulated operator decides where its hand should be (body frame B of
``common.human.arm``) and turns that into the 7 joint angles a person would use, the way the
motor system does: small damped least-squares steps from the current posture, inside the
joint limits, pulled toward a relaxed posture in the redundant direction (elbow down).

The Jacobian is analytic (revolute joints: ``ω_i × (p_h − p_i)``), so a step costs a few
small matrix products, not seven extra forward kinematics.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from common.human.arm import ARM_LOWER_RAD, ARM_UPPER_RAD, ArmShape, HumanArm
from common.rotations import quat_from_matrix, quat_to_matrix, rot_axis_angle_matrix

__all__ = ["ArmIkResult", "HumanArmIK", "READY_POSE_RAD", "rotvec"]

# The joint axes of common.human.arm (each in its parent link frame at calibration).
_AXES = np.array(
    [[0, -1, 0], [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1], [1, 0, 0], [0, -1, 0]], float
)
#: Working posture: upper arm a little forward and out, elbow at 90°, forearm forward,
#: palm facing the body's midline with the thumb up (a handshake) [rad].
READY_POSE_RAD = np.array([0.35, 0.15, 0.0, 1.45, 0.0, 0.0, 0.0])


class ArmIkResult(NamedTuple):
    """One IK solve: joint angles [rad], remaining position error [m], orientation error [rad]."""

    q7_rad: np.ndarray
    pos_err_m: float
    rot_err_rad: float


class HumanArmIK:
    """Damped least squares on the 7-DoF human arm (position + palm orientation).

    Args:
        shape: the operator's link lengths.
        rot_weight_m: metres of position error worth one radian of palm orientation error.
        damping: DLS damping λ (a step shrinks near singularities, e.g. the straight arm).
        rest_weight: pull toward ``rest_q7_rad`` in the redundant directions.
        max_step_rad: largest joint change per iteration (keeps steps human-smooth).
    """

    def __init__(self, shape: ArmShape | None = None, rot_weight_m: float = 0.01,
                 damping: float = 0.02, rest_weight: float = 2e-4,
                 max_step_rad: float = 0.15, rest_q7_rad: np.ndarray = READY_POSE_RAD) -> None:
        self.arm = HumanArm(shape or ArmShape())
        self._v0 = self.arm.shape.link_vectors_m()  # (3, 3) link vectors at calibration
        self._p_s = np.asarray(self.arm.shape.shoulder_pos_m, float)
        self._w = np.array([1.0, 1.0, 1.0, rot_weight_m, rot_weight_m, rot_weight_m])
        self._damping2 = damping * damping
        self._rest_weight = rest_weight
        self._max_step = max_step_rad
        self._rest = np.asarray(rest_q7_rad, float)
        self._cum = np.tile(np.eye(3), (8, 1, 1))
        self.lower_rad = ARM_LOWER_RAD
        self.upper_rad = ARM_UPPER_RAD

    def forward(self, q7: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(hand_pos_m (3,), palm_rot (3, 3), jacobian (6, 7))`` in the body frame.

        ``palm_rot`` is R_BP (the palm link frame's axes in B). Jacobian rows: hand
        position [m/rad], then palm angular velocity [rad/rad].
        """
        Rj = rot_axis_angle_matrix(_AXES, np.asarray(q7, float))  # (7, 3, 3)
        cum = self._cum
        for i in range(7):  # seven 3×3 products: a loop over joints, not over frames
            np.matmul(cum[i], Rj[i], out=cum[i + 1])
        axes_w = np.einsum("kij,kj->ki", cum[:7], _AXES)  # parent rotation · joint axis
        p_e = self._p_s + cum[3] @ self._v0[0]
        p_w = p_e + cum[4] @ self._v0[1]
        p_h = p_w + cum[7] @ self._v0[2]
        pivots = np.array([self._p_s, self._p_s, self._p_s, p_e, p_e, p_w, p_w])
        J = np.empty((6, 7))
        J[:3] = np.cross(axes_w, p_h - pivots).T
        J[3:] = axes_w.T
        return p_h, cum[7].copy(), J

    def palm_quat(self, q7: np.ndarray) -> np.ndarray:
        """Palm orientation q_BP [w, x, y, z] for joint angles [rad]."""
        return quat_from_matrix(self.forward(q7)[1])

    def solve(self, q7_start: np.ndarray, hand_pos_m: np.ndarray,
              palm_quat: np.ndarray | None = None, iterations: int = 1,
              max_step_rad: float | None = None) -> ArmIkResult:
        """Joint angles [rad] that put the palm centre at ``hand_pos_m`` (body frame [m]).

        ``palm_quat`` (``q_BP``, [w, x, y, z]) is the wanted palm orientation, or None to leave
        it free. Starts from ``q7_start`` (the current posture) and runs ``iterations`` DLS
        steps (one per control tick is enough when the target moves smoothly); an
        unreachable target gives the closest posture and a non-zero error.
        ``max_step_rad`` caps each joint's change per iteration (a person's joint speed
        times the tick), default the constructor's.
        """
        cap = self._max_step if max_step_rad is None else max_step_rad
        q = np.clip(np.asarray(q7_start, float), self.lower_rad, self.upper_rad)
        target = np.asarray(hand_pos_m, float)
        R_target = None if palm_quat is None else quat_to_matrix(palm_quat)
        rows = slice(0, 3) if R_target is None else slice(0, 6)
        W = self._w[rows]
        eye7 = np.eye(7) * (self._damping2 + self._rest_weight)
        e = np.zeros(6)
        for _ in range(iterations):
            p_h, R_p, J = self.forward(q)
            e[:3] = target - p_h
            if R_target is not None:
                e[3:] = rotvec(R_target @ R_p.T)
            Jr, er = J[rows], e[rows]
            free = np.ones(7)
            for _ in range(2):  # active set: a joint pushed past its limit is held there
                Jf = Jr * free
                JtW = Jf.T * W
                dq = np.linalg.solve(JtW @ Jf + eye7,
                                     JtW @ er + self._rest_weight * free * (self._rest - q))
                blocked = ((q + dq < self.lower_rad) & (dq < 0)) | \
                          ((q + dq > self.upper_rad) & (dq > 0))
                if not blocked.any() or not (free[blocked] > 0).any():
                    break
                free[blocked] = 0.0
            peak = np.abs(dq).max()
            if peak > cap:
                dq *= cap / peak
            q = np.clip(q + dq, self.lower_rad, self.upper_rad)
        p_h, R_p, _ = self.forward(q)
        pos_err = float(np.linalg.norm(target - p_h))
        rot_err = 0.0 if R_target is None else float(np.linalg.norm(rotvec(R_target @ R_p.T)))
        return ArmIkResult(q, pos_err, rot_err)


def rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis · angle [rad]) of rotation matrix ``R``, angle < π."""
    cos = np.clip((R[0, 0] + R[1, 1] + R[2, 2] - 1.0) * 0.5, -1.0, 1.0)
    angle = np.arccos(cos)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.sin(angle)
    if s < 1e-9:
        return 0.5 * w  # small angle: R − Rᵀ ≈ 2 [θ]×
    return w * (angle / (2.0 * s))
