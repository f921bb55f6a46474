"""Success rates with 95 % Wilson score intervals."""

from __future__ import annotations

import math
from typing import NamedTuple

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


class Rate(NamedTuple):
    """``successes`` of ``trials``, the rate and its 95 % Wilson interval (None for 0 trials)."""

    successes: int
    trials: int
    rate: float | None
    low: float | None
    high: float | None


def wilson(successes: int, trials: int, z: float = Z95) -> Rate:
    """Wilson score interval of a binomial proportion (good for small n and rates near 0/1).

    Raises:
        ValueError: successes outside [0, trials].
    """
    if not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials, got {successes} of {trials}")
    if trials == 0:
        return Rate(0, 0, None, None, None)
    p = successes / trials
    z2n = z * z / trials
    centre = (p + 0.5 * z2n) / (1.0 + z2n)
    half = z * math.sqrt(p * (1.0 - p) / trials + 0.25 * z * z / (trials * trials)) / (1.0 + z2n)
    # Clamp to [0, 1] and around p: rounding alone must not put p outside its interval.
    return Rate(successes, trials, p, min(p, max(0.0, centre - half)),
                max(p, min(1.0, centre + half)))
