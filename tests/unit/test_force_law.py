"""Eq 9 force mapping law: values, clamp, validation, low-pass and staleness."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from common.force import (
    ForceInputError,
    ForceLawParams,
    ForceMapper,
    fingertip_magnitude_n,
    force_law_n,
    inverse_force_law_n,
)

PAPER = ForceLawParams()


def test_paper_defaults_are_eq9_values():
    assert (PAPER.sigma_n, PAPER.tau_per_n, PAPER.xi, PAPER.force_max_n) == (2.0, -0.5, 1.0, 6.5)


def test_law_matches_eq9_closed_form():
    f_r = np.array([0.0, 0.5, 1.0, 3.0, 10.0])
    expected = [2.0 * (1.0 - math.exp(-0.5 * f)) for f in f_r]
    np.testing.assert_allclose(force_law_n(f_r, PAPER), expected, rtol=1e-12)


def test_law_is_more_sensitive_to_small_forces():
    d_small = force_law_n(np.array([0.5]), PAPER)[0] - force_law_n(np.array([0.0]), PAPER)[0]
    d_large = force_law_n(np.array([8.5]), PAPER)[0] - force_law_n(np.array([8.0]), PAPER)[0]
    assert d_small > 10 * d_large


@given(st.lists(st.floats(0.0, 1e6), min_size=5, max_size=5))
def test_output_never_leaves_zero_to_limit_even_with_aggressive_gain(f_r):
    params = ForceLawParams(sigma_n=50.0)  # asymptote 50 N: only the clamp keeps 6.5 N
    out = force_law_n(np.array(f_r), params)
    assert np.all(out >= 0.0) and np.all(out <= 6.5)


def test_clamp_caps_at_force_max():
    out = force_law_n(np.full(5, 100.0), ForceLawParams(sigma_n=50.0))
    np.testing.assert_array_equal(out, np.full(5, 6.5))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -0.1])
def test_nan_inf_and_negative_magnitudes_rejected(bad):
    f = np.array([1.0, bad, 0.0, 0.0, 0.0])
    with pytest.raises(ForceInputError):
        force_law_n(f, PAPER)
    with pytest.raises(ForceInputError):
        ForceMapper().update(f, 0.0)


def test_nan_in_force_vector_rejected():
    f = np.zeros((5, 3))
    f[2, 1] = math.nan
    with pytest.raises(ForceInputError, match="NaN"):
        fingertip_magnitude_n(f)


def test_magnitude_of_3d_forces():
    f = np.zeros((5, 3))
    f[0] = [3.0, 4.0, 0.0]
    f[4] = [0.0, 0.0, -2.0]
    np.testing.assert_allclose(fingertip_magnitude_n(f), [5.0, 0, 0, 0, 2.0])


def test_normal_component_ignores_shear():
    f = np.zeros((5, 3))
    f[:] = [1.0, 0.0, -3.0]  # 1 N shear, 3 N into the pad
    n = np.tile([0.0, 0.0, 2.0], (5, 1))  # not unit on purpose
    np.testing.assert_allclose(fingertip_magnitude_n(f, n), np.full(5, 3.0))
    mapper = ForceMapper(ForceLawParams(use_normal_component=True))
    out = mapper.update(f, 0.0, normal=n)
    np.testing.assert_allclose(out, force_law_n(np.full(5, 3.0), PAPER))


def test_normal_mode_without_normals_is_an_error():
    with pytest.raises(ForceInputError, match="normal"):
        ForceMapper(ForceLawParams(use_normal_component=True)).update(np.zeros((5, 3)), 0.0)


def test_wrong_shape_rejected():
    with pytest.raises(ForceInputError, match="shape"):
        fingertip_magnitude_n(np.zeros(4))


def test_inverse_law_round_trips():
    f_h = np.array([0.0, 0.2, 1.0, 1.5, 1.99])
    np.testing.assert_allclose(force_law_n(inverse_force_law_n(f_h, PAPER), PAPER), f_h, atol=1e-12)
    with pytest.raises(ForceInputError):
        inverse_force_law_n(np.array([2.0]), PAPER)


def test_mapper_zero_when_input_stale():
    mapper = ForceMapper(ForceLawParams(stale_timeout_s=0.05))
    assert np.all(mapper.output(0.0) == 0.0)  # nothing received yet
    mapper.update(np.full(5, 2.0), t_s=1.0)
    assert np.all(mapper.output(1.04) > 1.0)
    assert mapper.is_stale(1.06)
    assert np.all(mapper.output(1.06) == 0.0)


def test_lowpass_first_order_step_response():
    cutoff_hz = 10.0
    mapper = ForceMapper(ForceLawParams(lowpass_cutoff_hz=cutoff_hz))
    mapper.update(np.zeros(5), 0.0)
    dt_s = 0.001
    target = force_law_n(np.full(5, 4.0), PAPER)[0]
    tau_s = 1.0 / (2 * math.pi * cutoff_hz)
    n = round(tau_s / dt_s)
    for k in range(1, n + 1):
        out = mapper.update(np.full(5, 4.0), k * dt_s)
    # after one time constant a first-order filter reaches 1 - 1/e of the step
    np.testing.assert_allclose(out, target * (1 - math.exp(-n * dt_s / tau_s)), rtol=1e-6)


def test_lowpass_restarts_at_input_after_stale_gap():
    mapper = ForceMapper(ForceLawParams(lowpass_cutoff_hz=1.0, stale_timeout_s=0.1))
    mapper.update(np.zeros(5), 0.0)
    out = mapper.update(np.full(5, 4.0), 5.0)  # long gap: no slow ramp from old state
    np.testing.assert_allclose(out, force_law_n(np.full(5, 4.0), PAPER))


def test_invalid_sample_leaves_state_unchanged():
    mapper = ForceMapper()
    mapper.update(np.full(5, 1.0), 0.0)
    before = mapper.output(0.0).copy()
    with pytest.raises(ForceInputError):
        mapper.update(np.array([1.0, -1.0, 0, 0, 0]), 0.01)
    np.testing.assert_array_equal(mapper.output(0.01), before)
