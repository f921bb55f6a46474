"""Eq 9 force mapping law: robot fingertip force -> force fed back to the operator's fingertip.

F_H = sigma * (xi - exp(tau * F_R))   (eq 9; sigma = 2 N, tau = -0.5 1/N, xi = 1)

applied to each fingertip's force magnitude (or its normal component), clamped to
[0, F_max] (the exoskeleton's 6.5 N), optionally low-passed, and zeroed when the input
goes stale. Vectorised over the 5 fingertips (thumb, index, middle, ring, little).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

N_TIPS = 5
FINGERTIPS = ("thumb", "index", "middle", "ring", "little")


class ForceInputError(ValueError):
    """A fingertip force that the law must not see (NaN, Inf, negative or mis-shaped)."""


class ForceLawParams(BaseModel):
    """Force feedback law parameters; defaults are the paper's (eq 9) and the exoskeleton's."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    sigma_n: float = Field(2.0, gt=0.0, description="sigma in eq 9: output scale [N]")
    tau_per_n: float = Field(-0.5, lt=0.0, description="tau in eq 9: exponential rate [1/N]")
    xi: float = Field(1.0, description="xi in eq 9: offset [-]; 1 maps F_R = 0 to F_H = 0")
    force_max_n: float = Field(6.5, gt=0.0, description="output clamp: exoskeleton maximum [N]")
    use_normal_component: bool = Field(
        False, description="map |F . n| (needs contact normals) instead of |F|"
    )
    lowpass_cutoff_hz: float | None = Field(
        None, gt=0.0, description="first-order low-pass on the output [Hz]; None = off"
    )
    stale_timeout_s: float = Field(
        0.1, gt=0.0, description="no input for this long -> zero output [s]"
    )


def fingertip_magnitude_n(
    force_n: np.ndarray,
    normal: np.ndarray | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Per-tip scalar force [N] from 3-D fingertip forces.

    Args:
        force_n: (5, 3) contact force on each fingertip [N], or (5,) magnitudes [N].
        normal: optional (5, 3) contact normals (need not be unit); when given, the
            magnitude of the normal component |F . n_hat| is returned. The sign is dropped
            because sensors disagree on whether n points into or out of the pad.
        out: optional (5,) buffer to write into (avoids an allocation per frame).

    Raises:
        ForceInputError: wrong shape, a non-finite value, a negative magnitude or a zero normal.
    """
    f = np.asarray(force_n, dtype=float)
    if out is None:
        out = np.empty(N_TIPS)
    # One reduction instead of isfinite + all: NaN/Inf propagate into the sum (this runs at
    # the sensor rate, where each numpy call on 15 numbers costs microseconds). Values so
    # large that the sum overflows are rejected too.
    if not math.isfinite(float(f.sum())):
        raise ForceInputError(
            f"fingertip force contains NaN/Inf: {f.tolist()}; drop the sample upstream"
        )
    if f.shape == (N_TIPS,):
        if normal is not None:
            raise ForceInputError("a normal component needs (5, 3) force vectors, not magnitudes")
        if f.min() < 0.0:
            raise ForceInputError(f"fingertip force magnitudes must be >= 0 N, got {f.tolist()}")
        out[:] = f
        return out
    if f.shape != (N_TIPS, 3):
        raise ForceInputError(f"fingertip force must have shape (5,) or (5, 3), got {f.shape}")
    if normal is None:
        np.einsum("ij,ij->i", f, f, out=out)
        np.sqrt(out, out=out)
        return out
    n = np.asarray(normal, dtype=float)
    if n.shape != (N_TIPS, 3) or not np.all(np.isfinite(n)):
        raise ForceInputError(f"contact normals must be finite with shape (5, 3), got {n.shape}")
    n_norm = np.sqrt(np.einsum("ij,ij->i", n, n))
    if np.any(n_norm < 1e-9):
        raise ForceInputError("a contact normal has zero length; send a unit normal per tip")
    np.abs(np.einsum("ij,ij->i", f, n), out=out)
    out /= n_norm
    return out


def force_law_n(
    force_robot_n: np.ndarray, params: ForceLawParams, out: np.ndarray | None = None
) -> np.ndarray:
    """Eq 9 on robot fingertip force magnitudes [N] -> operator forces [N], clamped to [0, F_max].

    Raises:
        ForceInputError: a NaN/Inf or negative magnitude (it must never reach the device).
    """
    f = np.asarray(force_robot_n, dtype=float)
    if not math.isfinite(float(f.sum())):
        raise ForceInputError(f"robot force contains NaN/Inf: {f.tolist()}")
    if f.size and f.min() < 0.0:
        raise ForceInputError(
            f"robot force magnitudes must be >= 0 N, got {f.tolist()}; pass |F| per tip"
        )
    if out is None:
        out = np.empty_like(f)
    return _law_into(f, params, out)


def _law_into(f: np.ndarray, params: ForceLawParams, out: np.ndarray) -> np.ndarray:
    # sigma * (xi - exp(tau f)) = -sigma * exp(tau f) + sigma * xi, then the clamp
    # (minimum/maximum: np.clip costs twice as much on 5 numbers).
    np.multiply(f, params.tau_per_n, out=out)
    np.exp(out, out=out)
    out *= -params.sigma_n
    out += params.sigma_n * params.xi
    np.minimum(out, params.force_max_n, out=out)
    np.maximum(out, 0.0, out=out)
    return out


def inverse_force_law_n(force_human_n: np.ndarray, params: ForceLawParams) -> np.ndarray:
    """Robot force [N] that eq 9 maps to the given operator force [N] (inside the law's range).

    Raises:
        ForceInputError: a target at or beyond the law's asymptote sigma * xi.
    """
    h = np.asarray(force_human_n, dtype=float)
    ratio = params.xi - h / params.sigma_n
    if np.any(ratio <= 0.0):
        raise ForceInputError(
            f"operator force must stay below sigma * xi = {params.sigma_n * params.xi} N"
        )
    return np.log(ratio) / params.tau_per_n


class ForceMapper:
    """Stateful eq 9 mapper: law + clamp + optional low-pass + staleness, 5 tips at once."""

    def __init__(self, params: ForceLawParams | None = None) -> None:
        self.params = params or ForceLawParams()
        self._mag_n = np.zeros(N_TIPS)
        self._law_n = np.zeros(N_TIPS)
        self._out_n = np.zeros(N_TIPS)
        self._zero_n = np.zeros(N_TIPS)
        self._last_t_s: float | None = None
        self._omega_rad_s = (
            2.0 * math.pi * self.params.lowpass_cutoff_hz
            if self.params.lowpass_cutoff_hz is not None
            else None
        )

    def reset(self) -> None:
        """Forget filter state and the last input time (output becomes zero)."""
        self._out_n[:] = 0.0
        self._last_t_s = None

    def update(
        self, force_n: np.ndarray, t_s: float, normal: np.ndarray | None = None
    ) -> np.ndarray:
        """Map one sensor sample taken at t_s [s] (monotonic); returns the (5,) operator force [N].

        The returned array is an internal buffer: copy it to keep it past the next call.

        Raises:
            ForceInputError: invalid input (nothing is changed in that case).
        """
        normal_used = normal if self.params.use_normal_component else None
        if self.params.use_normal_component and normal is None:
            raise ForceInputError(
                "use_normal_component is set but the sample carries no contact normals"
            )
        fingertip_magnitude_n(force_n, normal_used, out=self._mag_n)  # validates
        _law_into(self._mag_n, self.params, self._law_n)
        fresh = self._last_t_s is not None and (t_s - self._last_t_s) <= self.params.stale_timeout_s
        if self._omega_rad_s is None or not fresh:
            # A stale or first sample restarts the filter at the input: no ramp from old state.
            self._out_n[:] = self._law_n
        else:
            dt_s = max(t_s - self._last_t_s, 0.0)
            alpha = 1.0 - math.exp(-self._omega_rad_s * dt_s)
            self._out_n += alpha * (self._law_n - self._out_n)
        self._last_t_s = t_s
        return self._out_n

    def is_stale(self, now_s: float) -> bool:
        """True when no valid input arrived within stale_timeout_s before now_s [s]."""
        return self._last_t_s is None or (now_s - self._last_t_s) > self.params.stale_timeout_s

    def output(self, now_s: float) -> np.ndarray:
        """The current operator force [N]: the last mapped value, or zeros when stale."""
        return self._zero_n if self.is_stale(now_s) else self._out_n
