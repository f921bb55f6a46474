"""Exoskeleton force limiter: clamp to [0, limit] and rate limit."""

import math

import numpy as np
import pytest

from common.safety.force_limits import ForceLimiter


def test_never_exceeds_limit():
    lim = ForceLimiter(6.5, 1e9)
    out = lim.step(np.array([100.0, 6.5, 7.0, -3.0, 1.0]), 1.0)
    np.testing.assert_array_equal(out, [6.5, 6.5, 6.5, 0.0, 1.0])


def test_rate_limits_rise_and_fall():
    lim = ForceLimiter(6.5, 100.0)
    np.testing.assert_allclose(lim.step(np.full(5, 5.0), 0.01), np.full(5, 1.0))
    np.testing.assert_allclose(lim.step(np.full(5, 5.0), 0.01), np.full(5, 2.0))
    np.testing.assert_allclose(lim.step(np.zeros(5), 0.005), np.full(5, 1.5))


def test_non_finite_goal_becomes_zero():
    lim = ForceLimiter(6.5, 1e9)
    lim.step(np.full(5, 2.0), 1.0)
    out = lim.step(np.array([math.nan, math.inf, 1.0, 1.0, 1.0]), 1.0)
    np.testing.assert_array_equal(out, [0.0, 0.0, 1.0, 1.0, 1.0])


def test_reset_jumps_to_zero():
    lim = ForceLimiter(6.5, 10.0)
    lim.step(np.full(5, 1.0), 1.0)
    lim.reset()
    np.testing.assert_array_equal(lim.value_n, np.zeros(5))


def test_bad_parameters_rejected():
    with pytest.raises(ValueError, match="limit_n"):
        ForceLimiter(0.0, 1.0)
    with pytest.raises(ValueError, match="max_rate"):
        ForceLimiter(1.0, 0.0)
