"""Joint position limits: clamp a joint vector into [lower, upper] without allocating."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.safety.errors import SafetyConfigError


class JointLimits:
    """Position limits of a joint vector [rad].

    Args:
        lower_rad: lowest allowed position of each joint [rad].
        upper_rad: highest allowed position of each joint [rad].
        names: joint names, for error messages and reports (optional).
        margin_rad: keep commands this far inside the model's limits [rad], so a servo that
            overshoots a little never reaches the hard stop.

    Raises:
        SafetyConfigError: shapes differ, a limit is not finite, or lower > upper.
    """

    def __init__(self, lower_rad: Sequence[float] | np.ndarray,
                 upper_rad: Sequence[float] | np.ndarray,
                 names: Sequence[str] | None = None, margin_rad: float = 0.0) -> None:
        lo = np.array(lower_rad, dtype=np.float64).ravel() + margin_rad
        hi = np.array(upper_rad, dtype=np.float64).ravel() - margin_rad
        if lo.shape != hi.shape:
            raise SafetyConfigError(f"lower has {lo.size} limits, upper {hi.size}: give one "
                                    "pair per joint")
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise SafetyConfigError("joint limits must be finite numbers [rad]")
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            label = [names[i] for i in bad] if names is not None else bad.tolist()
            raise SafetyConfigError(f"lower > upper for joints {label} (after a margin of "
                                    f"{margin_rad} rad): check the model or lower the margin")
        self.lower_rad = lo
        self.upper_rad = hi
        self.names = tuple(names) if names is not None else None
        self._inside = np.empty(lo.size, dtype=bool)
        self._below_top = np.empty(lo.size, dtype=bool)

    @property
    def size(self) -> int:
        """Number of joints."""
        return self.lower_rad.size

    def clamp(self, q_rad: np.ndarray) -> int:
        """Clamp ``q_rad`` [rad] into the limits in place; returns how many joints moved.

        ``q_rad`` must be finite: non-finite input is refused upstream (a NaN has no safe
        "nearest" value, so it is never clamped into something that looks valid).
        """
        inside, below_top = self._inside, self._below_top
        np.greater_equal(q_rad, self.lower_rad, out=inside)
        np.less_equal(q_rad, self.upper_rad, out=below_top)
        inside &= below_top
        np.clip(q_rad, self.lower_rad, self.upper_rad, out=q_rad)
        return int(inside.size - np.count_nonzero(inside))

    def contains(self, q_rad: np.ndarray, tol_rad: float = 0.0) -> bool:
        """True when every joint of ``q_rad`` lies within the limits (± ``tol_rad``)."""
        return bool(np.all(q_rad >= self.lower_rad - tol_rad)
                    and np.all(q_rad <= self.upper_rad + tol_rad))
