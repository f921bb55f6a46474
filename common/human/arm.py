"""Human right arm: 7 DoF, three IMUs (upper arm, forearm, hand), IMU calibration, eq 5–6.

Frames:

- **Body frame B** (the operator's): origin at the right shoulder joint, +x forward
  (anterior), +y to the operator's left, +z up. Every position and calibrated link
  quaternion of this module is in B.
- **Link frames** U (upper arm), F (forearm), P (palm): each equals B in the calibration
  pose, so a calibrated link quaternion ``Q_t`` is the link's rotation since that pose.
- **Calibration pose**: arm hanging straight down, palm toward the body (+y), thumb
  forward. Then ``v_u0 = (0, 0, −L_u)``, ``v_f0 = (0, 0, −L_f)``, ``v_p0 = (0, 0, −L_p)``.
  The palm link frame relates to ``common.human.hand``'s wrist frame H (x to the middle
  finger, y to the thumb, z dorsal) by ``R_PH = HAND_FRAME_IN_PALM`` (H's axes in P).
- **IMU world frame W**: what the sensors report orientation in (gravity/north aligned).
  ``q_BW`` rotates W into B; by default identity (the operator faces the IMU world x).
- **Sensor frames S**: each IMU sits on its link with an unknown mounting rotation
  ``q_LS``; a reading is ``q_WS = q_WB ⊗ q_BL ⊗ q_LS``.

Calibration in the calibration pose (``q_BL = 1``) gives ``q_LS = q_BW ⊗ q_WS0``; afterwards
``Q_t = q_BL = q_BW ⊗ q_WS_t ⊗ q_LS⁻¹``. ``body_yaw_from_forward_raise`` finds the operator's
heading in W from a second pose (arm raised straight forward) when W's yaw is unknown.

Joint angles ``q7`` [rad]: shoulder flexion (raise forward, about −y), shoulder abduction
(raise sideways, about −x), shoulder internal rotation (about the upper-arm axis +z),
elbow flexion (about −y), forearm pronation (about +z), wrist flexion (palm-ward, about
+x), wrist radial deviation (thumb-ward, about −y); each axis in its parent link frame as
it is in the calibration pose.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from common.rotations import (
    QUAT_IDENTITY,
    check_unit_quat,
    quat_conjugate,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_left_matrix,
    quat_multiply,
    quat_right_matrix,
    quat_rotate,
)

__all__ = [
    "ARM_DOF_NAMES",
    "ArmShape",
    "HAND_FRAME_IN_PALM",
    "HAND_FRAME_IN_PALM_QUAT",
    "HumanArm",
    "ImuCalibration",
    "LINKS",
    "body_yaw_from_forward_raise",
    "hand_position_m",
]

LINKS = ("upper_arm", "forearm", "hand")
ARM_DOF_NAMES = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_deviation",
)
_AXES = np.array(
    [[0, -1, 0], [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1], [1, 0, 0], [0, -1, 0]], float
)
_DEG = np.pi / 180.0
#: Joint limits [rad], adult active ranges (rounded).
ARM_LOWER_RAD = np.array([-50, -30, -90, 0, -90, -70, -25]) * _DEG
ARM_UPPER_RAD = np.array([180, 180, 90, 150, 90, 80, 30]) * _DEG

#: Columns: the hand model's wrist-frame axes (x to middle finger, y to thumb, z dorsal)
#: expressed in the palm link frame P (= B in the calibration pose).
HAND_FRAME_IN_PALM = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
#: The same rotation as a quaternion q_PH.
HAND_FRAME_IN_PALM_QUAT = quat_from_matrix(HAND_FRAME_IN_PALM)


@dataclass(frozen=True)
class ArmShape:
    """One operator's arm link lengths [m] (adult defaults).

    Attributes:
        upper_arm_m: L_u, shoulder joint to elbow joint.
        forearm_m: L_f, elbow joint to wrist joint.
        hand_m: L_p, wrist joint to the palm centre (the point eq 5 tracks).
        shoulder_pos_m: P_s in the body frame (the origin by definition).
    """

    upper_arm_m: float = 0.30
    forearm_m: float = 0.26
    hand_m: float = 0.08
    shoulder_pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if min(self.upper_arm_m, self.forearm_m, self.hand_m) <= 0.0:
            raise ValueError("ArmShape link lengths must be positive [m]")

    def link_vectors_m(self) -> np.ndarray:
        """``(3, 3)``: v_u0, v_f0, v_p0 in the calibration pose (pointing down) [m]."""
        return np.array(
            [[0.0, 0.0, -self.upper_arm_m], [0.0, 0.0, -self.forearm_m], [0.0, 0.0, -self.hand_m]]
        )

    def to_dict(self) -> dict:
        """Plain floats, TOML/JSON friendly."""
        d = asdict(self)
        d["shoulder_pos_m"] = list(self.shoulder_pos_m)
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> ArmShape:
        """Inverse of ``to_dict``; missing keys take the defaults."""
        kw = dict(d)
        if "shoulder_pos_m" in kw:
            kw["shoulder_pos_m"] = tuple(float(v) for v in kw["shoulder_pos_m"])
        return cls(**kw)


def hand_position_m(
    link_quats: np.ndarray, shape: ArmShape, shoulder_pos_m: np.ndarray | None = None
) -> np.ndarray:
    """Eq 5: ``P_h = P_s + Q_u * v_u0 + Q_f * v_f0 + Q_p * v_p0`` in the body frame [m].

    Args:
        link_quats: ``(..., 3, 4)`` calibrated link quaternions (upper arm, forearm, hand).
        shape: the operator's link lengths.
        shoulder_pos_m: P_s [m]; default ``shape.shoulder_pos_m``.
    """
    q = np.asarray(link_quats, dtype=float)
    p_s = np.asarray(shape.shoulder_pos_m if shoulder_pos_m is None else shoulder_pos_m, float)
    # Every v_0 is (0, 0, −L): Q * v_0 = −L · (third column of Q's rotation matrix), which
    # is eq 6 written out (no quaternion temporaries on this per-frame path).
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    lengths = np.array([shape.upper_arm_m, shape.forearm_m, shape.hand_m])
    out = np.empty(q.shape[:-2] + (3,))
    out[..., 0] = -(lengths * 2.0 * (x * z + w * y)).sum(axis=-1)
    out[..., 1] = -(lengths * 2.0 * (y * z - w * x)).sum(axis=-1)
    out[..., 2] = -(lengths * (1.0 - 2.0 * (x * x + y * y))).sum(axis=-1)
    return p_s + out


@dataclass
class HumanArm:
    """7-DoF forward kinematics of one operator's right arm."""

    shape: ArmShape = ArmShape()

    def link_quats(self, q7: np.ndarray) -> np.ndarray:
        """``(3, 4)`` link quaternions q_BL (upper arm, forearm, hand) for joint angles [rad]."""
        q7 = np.asarray(q7, dtype=float)
        if q7.shape != (7,):
            raise ValueError(f"q7 must have 7 angles in ARM_DOF_NAMES order, got {q7.shape}")
        j = quat_from_axis_angle(_AXES, q7)  # (7, 4) joint rotations
        q_u = quat_multiply(quat_multiply(j[0], j[1]), j[2])
        q_f = quat_multiply(q_u, j[3])
        q_p = quat_multiply(quat_multiply(quat_multiply(q_f, j[4]), j[5]), j[6])
        return np.stack([q_u, q_f, q_p])

    def joint_positions_m(self, q7: np.ndarray) -> np.ndarray:
        """``(4, 3)``: shoulder, elbow, wrist and palm-centre positions in B [m]."""
        q = self.link_quats(q7)
        steps = quat_rotate(q, self.shape.link_vectors_m())
        p_s = np.asarray(self.shape.shoulder_pos_m, float)
        return np.vstack([p_s, p_s + np.cumsum(steps, axis=0)])

    def hand_position_m(self, q7: np.ndarray) -> np.ndarray:
        """Palm-centre position in B [m] (eq 5 on the FK link quaternions)."""
        return hand_position_m(self.link_quats(q7), self.shape)

    @staticmethod
    def imu_readings(
        link_quats: np.ndarray,
        mount_quats: np.ndarray,
        q_world_from_body: np.ndarray = QUAT_IDENTITY,
    ) -> np.ndarray:
        """What the IMUs report: ``q_WS = q_WB ⊗ q_BL ⊗ q_LS`` for each link, ``(..., 3, 4)``."""
        return quat_multiply(quat_multiply(q_world_from_body, link_quats), mount_quats)


@dataclass(frozen=True, eq=False)
class ImuCalibration:
    """Mounting rotations of the three IMUs, found in the calibration pose.

    Attributes:
        mount_quats: ``(3, 4)`` q_LS per link (sensor frame in link frame).
        q_body_from_world: q_BW, the IMU world frame's rotation into the body frame.
    """

    mount_quats: np.ndarray
    q_body_from_world: np.ndarray

    def __post_init__(self) -> None:
        # q_BL = q_BW ⊗ q_WS ⊗ q_LS⁻¹ is linear in q_WS: one (3, 4, 4) matrix per link.
        M = quat_left_matrix(self.q_body_from_world) @ quat_right_matrix(
            quat_conjugate(self.mount_quats)
        )
        object.__setattr__(self, "_link_from_imu", M)

    @classmethod
    def from_calibration_pose(
        cls, imu_quats: np.ndarray, q_body_from_world: np.ndarray = QUAT_IDENTITY
    ) -> ImuCalibration:
        """Calibrate from readings ``(3, 4)`` (or ``(N, 3, 4)``, averaged) in the calibration pose.

        Raises:
            common.rotations.QuaternionError: on NaN or non-unit readings.
        """
        q = check_unit_quat(imu_quats, name="IMU calibration readings")
        if q.ndim == 3:
            q = _mean_quats(q)
        if q.shape != (3, 4):
            raise ValueError(f"need (3, 4) readings (upper arm, forearm, hand), got {q.shape}")
        q_bw = check_unit_quat(q_body_from_world, name="q_body_from_world")
        mount = quat_multiply(q_bw, q)  # q_LS = q_BW ⊗ q_WS0 since q_BL = 1 at calibration
        return cls(mount_quats=mount, q_body_from_world=q_bw.copy())

    def link_quats(self, imu_quats: np.ndarray) -> np.ndarray:
        """Calibrated link quaternions q_BL ``(..., 3, 4)`` from IMU readings q_WS."""
        q = np.asarray(imu_quats, dtype=float)
        return (self._link_from_imu @ q[..., None])[..., 0]

    def to_dict(self) -> dict:
        """Lists of floats, TOML/JSON friendly."""
        return {
            "mount_quats": self.mount_quats.tolist(),
            "q_body_from_world": self.q_body_from_world.tolist(),
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> ImuCalibration:
        """Inverse of ``to_dict``."""
        mount = check_unit_quat(np.asarray(d["mount_quats"], float), name="mount_quats")
        q_bw = check_unit_quat(np.asarray(d["q_body_from_world"], float), name="q_body_from_world")
        if mount.shape != (3, 4):
            raise ValueError(f"mount_quats must be (3, 4), got {mount.shape}")
        return cls(mount_quats=mount, q_body_from_world=q_bw)


def body_yaw_from_forward_raise(
    upper_arm_calib_quat: np.ndarray, upper_arm_forward_quat: np.ndarray
) -> float:
    """Operator heading [rad]: yaw of the body's +x about the world +z.

    From the upper-arm IMU in the calibration pose and with the straight arm raised
    forward to horizontal: that motion turns about the body's −y axis, whose direction in
    W fixes the heading. Use ``quat_from_axis_angle([0, 0, 1], -yaw)`` as q_BW.
    """
    q0 = check_unit_quat(upper_arm_calib_quat, name="calibration reading")
    q1 = check_unit_quat(upper_arm_forward_quat, name="forward-raise reading")
    d = quat_multiply(q1, quat_conjugate(q0))  # rotation in W
    d = d * (1.0 if d[0] >= 0 else -1.0)
    axis = d[1:] / max(np.linalg.norm(d[1:]), 1e-12)
    # axis is the body's −y in W; body +x = y × z = z × (−y).
    fwd = np.cross(np.array([0.0, 0.0, 1.0]), axis)
    return float(np.arctan2(fwd[1], fwd[0]))


def _mean_quats(q: np.ndarray) -> np.ndarray:
    """Average of ``(N, K, 4)`` nearby unit quaternions (sign-aligned to the first sample)."""
    ref = q[0]
    sign = np.where(np.sum(q * ref, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    m = (q * sign).mean(axis=0)
    return m / np.linalg.norm(m, axis=-1, keepdims=True)
