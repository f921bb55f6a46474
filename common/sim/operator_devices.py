"""The simulated operator's wearables: three IMUs (mounting, noise, slow drift) and the glove.

An IMU on link L reports ``q_WS = q_drift(t) ⊗ q_WB ⊗ q_BL ⊗ q_LS ⊗ q_noise``: the link's
true orientation ``q_BL`` (from the human arm model), an unknown mounting rotation ``q_LS``
that the arm mapper's calibration must find, a heading drift about the world vertical that
grows slowly (as magnetometer-aided IMUs do) and white orientation noise. The glove is
``common.human.glove.GloveSimulator``: per-fibre gain, offset and a nonlinearity that the
two-pose calibration cannot remove entirely (the calibration error).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from common.human.arm import HumanArm
from common.human.glove import GloveSimulator
from common.rotations import quat_from_axis_angle, quat_multiply

__all__ = ["SimWearables", "WearableParams"]

_DEG = np.pi / 180.0


class WearableParams(BaseModel):
    """Imperfections of the simulated glove and IMUs (all seeded, so runs repeat)."""

    model_config = ConfigDict(extra="forbid")

    seed: int = 0
    imu_noise_deg: float = Field(0.2, ge=0.0, description="orientation noise σ per axis [deg]")
    imu_drift_deg_per_min: float = Field(
        0.5, ge=0.0, description="σ of each IMU's heading drift rate [deg/min]")
    imu_mount_deg: float = Field(
        15.0, ge=0.0, le=90.0, description="largest IMU mounting rotation on its link [deg]")
    body_yaw_deg: float = Field(
        0.0, description="operator heading in the IMU world frame (about +z) [deg]")
    glove_noise_units: float = Field(2.0, ge=0.0, description="fibre noise σ [sensor units]")
    glove_gain_spread: float = Field(0.3, ge=0.0, lt=1.0)
    glove_nonlinearity_per_rad: float = Field(0.04, ge=0.0)


class SimWearables:
    """Readings of the three IMUs and the glove for a human arm and hand posture."""

    def __init__(self, params: WearableParams | None = None, arm: HumanArm | None = None) -> None:
        self.params = p = params or WearableParams()
        self.arm = arm or HumanArm()
        rng = np.random.default_rng(p.seed)
        axes = rng.normal(size=(3, 3))
        self.mount_quats = quat_from_axis_angle(
            axes, rng.uniform(-1.0, 1.0, 3) * p.imu_mount_deg * _DEG)
        self.q_world_from_body = quat_from_axis_angle(
            np.array([0.0, 0.0, 1.0]), np.array(p.body_yaw_deg * _DEG))
        self.drift_rate_rad_s = rng.normal(0.0, 1.0, 3) * p.imu_drift_deg_per_min * _DEG / 60.0
        self._noise_rad = p.imu_noise_deg * _DEG
        self._rng = np.random.default_rng(rng.integers(2**63))
        self.glove = GloveSimulator(
            seed=int(rng.integers(2**31)), gain_spread=p.glove_gain_spread,
            nonlinearity_per_rad=p.glove_nonlinearity_per_rad, noise_units=p.glove_noise_units)
        self._z = np.array([[0.0, 0.0, 1.0]] * 3)
        self._cached_q7: np.ndarray | None = None
        self._cached_ws = np.zeros((3, 4))
        self._rv = np.zeros((6, 3))

    def imu_quats(self, q7_rad: np.ndarray, t_s: float) -> np.ndarray:
        """``(3, 4)`` IMU readings (upper arm, forearm, hand) at session time ``t_s`` [s]."""
        q7 = np.asarray(q7_rad, float)
        if self._cached_q7 is None or not np.array_equal(q7, self._cached_q7):
            q_bl = self.arm.link_quats(q7)  # the posture changed: forward kinematics again
            self._cached_ws = HumanArm.imu_readings(q_bl, self.mount_quats,
                                                    self.q_world_from_body)
            self._cached_q7 = q7.copy()
        q_ws = self._cached_ws
        # Heading drift (about the world vertical) and white noise, as rotation vectors,
        # turned into quaternions in one vectorised step: this runs at the capture rate.
        rv = self._rv
        rv[:3] = self._z * (self.drift_rate_rad_s * t_s)[:, None]
        rv[3:] = self._rng.normal(0.0, self._noise_rad, (3, 3)) if self._noise_rad else 0.0
        angle = np.sqrt(np.einsum("ij,ij->i", rv, rv))
        half = 0.5 * angle
        dq = np.empty((6, 4))
        dq[:, 0] = np.cos(half)
        dq[:, 1:] = rv * (np.sin(half) / np.maximum(angle, 1e-12))[:, None]
        q = quat_multiply(quat_multiply(dq[:3], q_ws), dq[3:])
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        return q * np.where(q[:, :1] < 0.0, -1.0, 1.0)  # w ≥ 0: one sign on the wire

    def glove_fibres(self, q20_rad: np.ndarray) -> np.ndarray:
        """``(19,)`` raw glove readings [sensor units] for the hand posture ``q20`` [rad]."""
        return self.glove.read(q20_rad)
