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
from common.rotations import (
    QUAT_IDENTITY,
    quat_from_axis_angle,
    quat_multiply,
    quat_normalize,
)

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

    def imu_quats(self, q7_rad: np.ndarray, t_s: float) -> np.ndarray:
        """``(3, 4)`` IMU readings (upper arm, forearm, hand) at session time ``t_s`` [s]."""
        q_bl = self.arm.link_quats(q7_rad)
        q_ws = HumanArm.imu_readings(q_bl, self.mount_quats, self.q_world_from_body)
        drift = quat_from_axis_angle(self._z, self.drift_rate_rad_s * t_s)
        q = quat_multiply(drift, q_ws)
        if self._noise_rad > 0.0:
            rv = self._rng.normal(0.0, self._noise_rad, (3, 3))
            angle = np.linalg.norm(rv, axis=1)
            noise = np.tile(QUAT_IDENTITY, (3, 1))
            moved = angle > 1e-12
            if moved.any():
                noise[moved] = quat_from_axis_angle(rv[moved], angle[moved])
            q = quat_multiply(q, noise)
        q = quat_normalize(q)
        return q * np.where(q[:, :1] < 0.0, -1.0, 1.0)  # w ≥ 0: one sign on the wire

    def glove_fibres(self, q20_rad: np.ndarray) -> np.ndarray:
        """``(19,)`` raw glove readings [sensor units] for the hand posture ``q20`` [rad]."""
        return self.glove.read(q20_rad)
