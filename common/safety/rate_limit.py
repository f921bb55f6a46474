"""Joint rate limit: move a command toward a goal by at most max speed × dt per step."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.safety.errors import SafetyConfigError


class RateLimiter:
    """Per-joint speed limit on a position command [rad/s].

    Args:
        max_speed_rad_s: largest speed of each joint [rad/s] (the model's velocity limits).
        scale: fraction of those speeds actually allowed (0 < scale ≤ 1).

    Raises:
        SafetyConfigError: a speed is not finite and positive, or scale is outside (0, 1].
    """

    def __init__(self, max_speed_rad_s: Sequence[float] | np.ndarray, scale: float = 1.0) -> None:
        v = np.array(max_speed_rad_s, dtype=np.float64).ravel()
        if not (np.isfinite(v).all() and (v > 0.0).all()):
            raise SafetyConfigError("max joint speeds must be finite and > 0 rad/s; got "
                                    f"{v.tolist()}")
        if not 0.0 < scale <= 1.0:
            raise SafetyConfigError(f"speed scale must be in (0, 1], got {scale}")
        self.max_speed_rad_s = v * scale
        self._step = np.empty_like(v)
        self._max_step = np.empty_like(v)
        self._abs = np.empty_like(v)
        self._over = np.empty(v.size, dtype=bool)

    @property
    def size(self) -> int:
        """Number of joints."""
        return self.max_speed_rad_s.size

    def step(self, command_rad: np.ndarray, goal_rad: np.ndarray, dt_s: float,
             fraction: float = 1.0) -> bool:
        """Move ``command_rad`` [rad] toward ``goal_rad`` [rad] in place, by at most
        ``fraction`` × max speed × ``dt_s`` [s] per joint. Returns True if any joint was limited.

        A negative ``dt_s`` (a clock that went backwards) moves nothing.
        """
        max_step = self._max_step
        np.multiply(self.max_speed_rad_s, max(dt_s, 0.0) * fraction, out=max_step)
        step, over = self._step, self._over
        np.subtract(goal_rad, command_rad, out=step)
        np.abs(step, out=self._abs)
        np.greater(self._abs, max_step, out=over)
        if not over.any():  # within reach: land exactly on the goal
            command_rad[:] = goal_rad
            return False
        np.negative(max_step, out=self._abs)
        np.clip(step, self._abs, max_step, out=step)
        command_rad += step
        return True
