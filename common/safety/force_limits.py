"""Fingertip force limits for the exoskeleton: clamp to [0, limit] and slew-rate limit [N/s]."""

from __future__ import annotations

import math

import numpy as np


class ForceLimiter:
    """Per-tip clamp + rate limit; the output never leaves [0, limit_n].

    Args:
        limit_n: largest force any tip may be commanded [N] (the exoskeleton's 6.5 N).
        max_rate_n_per_s: largest change of a tip's command per second [N/s]; inf = off.
        n_tips: number of fingertips.
    """

    def __init__(self, limit_n: float, max_rate_n_per_s: float, n_tips: int = 5) -> None:
        if not limit_n > 0.0:
            raise ValueError(f"limit_n must be > 0 N, got {limit_n}")
        if not max_rate_n_per_s > 0.0:
            raise ValueError(f"max_rate_n_per_s must be > 0 N/s, got {max_rate_n_per_s}")
        self.limit_n = float(limit_n)
        self.max_rate_n_per_s = float(max_rate_n_per_s)
        self._out_n = np.zeros(n_tips)
        self._goal_n = np.zeros(n_tips)
        self._step_n = np.zeros(n_tips)

    @property
    def value_n(self) -> np.ndarray:
        """The last output [N] (internal buffer; copy to keep)."""
        return self._out_n

    def reset(self) -> None:
        """Jump to zero force (the safe state needs no ramp)."""
        self._out_n[:] = 0.0

    def step(self, goal_n: np.ndarray, dt_s: float) -> np.ndarray:
        """Move toward goal_n [N] by at most max_rate * dt_s [s] per tip; returns the command [N].

        Non-finite goals count as zero: a NaN must never reach the device.
        """
        g = self._goal_n
        g[:] = goal_n
        if not math.isfinite(float(g.sum())):  # rare: find and zero the bad tips
            g[~np.isfinite(g)] = 0.0
        np.minimum(g, self.limit_n, out=g)
        np.maximum(g, 0.0, out=g)
        max_step_n = self.max_rate_n_per_s * max(float(dt_s), 0.0)
        np.subtract(g, self._out_n, out=self._step_n)
        np.minimum(self._step_n, max_step_n, out=self._step_n)
        np.maximum(self._step_n, -max_step_n, out=self._step_n)
        self._out_n += self._step_n
        # a step toward a goal inside [0, limit] stays inside, up to rounding: clamp the ulp
        np.minimum(self._out_n, self.limit_n, out=self._out_n)
        np.maximum(self._out_n, 0.0, out=self._out_n)
        return self._out_n
