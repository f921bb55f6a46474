"""Workspace bound: robot hand targets clamped into a reachable region, with a flag.

The region (robot base frame, metres): a shell around the iiwa shoulder (joint 2 axis),
``r_min ≤ ‖p − c‖ ≤ r_max``, above the table (``z ≥ z_min``), outside a vertical column
of radius ``column_radius`` around the base axis (the arm's own links). The defaults keep
the palm centre where the 9-DoF arm can still turn the hand freely; farther out, position
is reachable but orientations increasingly are not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Workspace"]


@dataclass(frozen=True)
class Workspace:
    """Reachable region of the IK frame (palm centre) in the robot base frame [m]."""

    center_m: tuple[float, float, float] = (0.0, 0.0, 0.36)  # iiwa joint 2 axis
    r_max_m: float = 0.85
    r_min_m: float = 0.30
    column_radius_m: float = 0.18
    z_min_m: float = 0.05

    def __post_init__(self) -> None:
        if not (0.0 <= self.r_min_m < self.r_max_m):
            raise ValueError("Workspace needs 0 <= r_min_m < r_max_m")
        if self.column_radius_m < 0.0 or self.column_radius_m >= self.r_max_m:
            raise ValueError("Workspace column_radius_m must be in [0, r_max_m)")

    def contains(self, p_m: np.ndarray, tol_m: float = 1e-9) -> bool:
        """True if ``p_m`` lies inside the region (within ``tol_m``)."""
        p = np.asarray(p_m, float)
        r = np.linalg.norm(p - self.center_m)
        return bool(
            self.r_min_m - tol_m <= r <= self.r_max_m + tol_m
            and p[2] >= self.z_min_m - tol_m
            and np.hypot(p[0], p[1]) >= self.column_radius_m - tol_m
        )

    def clamp(self, p_m: np.ndarray) -> tuple[np.ndarray, bool]:
        """``(p inside the region, clamped?)``: the nearest point found by projecting on each
        bound in turn (a few passes, since the bounds interact near their intersections).
        """
        p = np.array(p_m, dtype=float)
        if self.contains(p):
            return p, False
        c = np.asarray(self.center_m, float)
        for _ in range(4):
            p[2] = max(p[2], self.z_min_m)
            d = p - c
            r = np.linalg.norm(d)
            if r > self.r_max_m:
                p = c + d * (self.r_max_m / r)
            elif r < self.r_min_m:
                p = c + (d / r if r > 1e-9 else np.array([1.0, 0.0, 0.0])) * self.r_min_m
            rho_xy = np.hypot(p[0], p[1])
            if rho_xy < self.column_radius_m:
                u = p[:2] / rho_xy if rho_xy > 1e-9 else np.array([1.0, 0.0])
                p[:2] = u * self.column_radius_m
            if self.contains(p, tol_m=1e-7):
                break
        return p, True
