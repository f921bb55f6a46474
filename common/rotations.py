"""Quaternion helpers: [w, x, y, z], Hamilton convention, unit quaternions rotate vectors (eq 6).

Every function accepts arrays with leading batch dimensions (``(..., 4)`` quaternions,
``(..., 3)`` vectors, ``(..., 3, 3)`` matrices) and broadcasts them. Rotations are active:
``quat_rotate(q, v)`` expresses in the parent frame a vector given in the child frame, and
``quat_multiply(q_ab, q_bc) == q_ac``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "QUAT_IDENTITY",
    "QuaternionError",
    "check_unit_quat",
    "quat_angle_rad",
    "quat_conjugate",
    "quat_dot_abs",
    "quat_from_axis_angle",
    "quat_from_matrix",
    "quat_inverse",
    "quat_left_matrix",
    "quat_multiply",
    "quat_normalize",
    "quat_right_matrix",
    "quat_rotate",
    "quat_slerp",
    "quat_to_axis_angle",
    "quat_to_matrix",
    "rot_axis_angle_matrix",
]

QUAT_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


class QuaternionError(ValueError):
    """A quaternion was NaN/Inf, had the wrong shape or was not of unit norm."""


def check_unit_quat(q: np.ndarray, tol: float = 1e-3, name: str = "quaternion") -> np.ndarray:
    """Return ``q`` as a float array after checking shape ``(..., 4)``, finiteness and unit norm.

    Raises:
        QuaternionError: with the offending norm, so the caller can fix the producer
            (normalise before sending, or drop the sample).
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise QuaternionError(f"{name} must have shape (..., 4) [w, x, y, z], got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise QuaternionError(f"{name} contains NaN/Inf: {q.tolist()}")
    norm = np.linalg.norm(q, axis=-1)
    if np.any(np.abs(norm - 1.0) > tol):
        raise QuaternionError(
            f"{name} is not unit (norm {np.round(norm, 6).tolist()}, tolerance {tol}); "
            "normalise it at the source"
        )
    return q


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) in the direction of ``q``; raises QuaternionError on a zero norm."""
    q = np.asarray(q, dtype=float)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise QuaternionError("cannot normalise a zero quaternion")
    return q / norm


def quat_multiply(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Hamilton product ``q1 ⊗ q2`` (apply q2 first, then q1)."""
    q1 = np.asarray(q1, dtype=float)
    q2 = np.asarray(q2, dtype=float)
    # Plain indexing, not moveaxis/stack: these are called on tiny arrays every frame.
    w1, x1, y1, z1 = q1[..., 0], q1[..., 1], q1[..., 2], q1[..., 3]
    w2, x2, y2, z2 = q2[..., 0], q2[..., 1], q2[..., 2], q2[..., 3]
    out = np.empty(np.broadcast_shapes(q1.shape, q2.shape))
    out[..., 0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    out[..., 1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    out[..., 2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    out[..., 3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    return out


def quat_left_matrix(q: np.ndarray) -> np.ndarray:
    """``L (..., 4, 4)`` with ``q ⊗ p == L @ p``: precompute it when ``q`` is constant."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def quat_right_matrix(q: np.ndarray) -> np.ndarray:
    """``R (..., 4, 4)`` with ``p ⊗ q == R @ p``: precompute it when ``q`` is constant."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate ``[w, -x, -y, -z]``; the inverse of a unit quaternion."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_inverse(q: np.ndarray) -> np.ndarray:
    """Inverse ``q* / |q|²`` (equal to the conjugate for unit quaternions)."""
    q = np.asarray(q, dtype=float)
    return quat_conjugate(q) / np.sum(q * q, axis=-1, keepdims=True)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = ay * bz - az * by
    out[..., 1] = az * bx - ax * bz
    out[..., 2] = ax * by - ay * bx
    return out


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Eq 6: ``Q * v = Im(Q ⊗ [0, v] ⊗ Q⁻¹)`` for unit ``q``, in closed form.

    Uses ``v + 2w (u × v) + 2 u × (u × v)`` with ``u`` the vector part, which is the
    expansion of the sandwich product and needs no quaternion temporaries.
    """
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(..., 3, 3)`` of unit quaternion(s) ``q``."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    # fmt: off
    m = np.stack(
        [
            1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
            2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
            2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy),
        ],
        axis=-1,
    )
    # fmt: on
    return m.reshape(q.shape[:-1] + (3, 3))


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) with ``w >= 0`` of rotation matrix/matrices ``R`` (Shepperd's method).

    The branch with the largest diagonal term is used per element, so the result is
    accurate for every rotation, including 180° turns.
    """
    R = np.asarray(R, dtype=float)
    batch = R.shape[:-2]
    Rf = R.reshape(-1, 3, 3)
    m00, m11, m22 = Rf[:, 0, 0], Rf[:, 1, 1], Rf[:, 2, 2]
    trace = m00 + m11 + m22
    # 4 candidate magnitudes: 4w², 4x², 4y², 4z².
    cand = np.stack(
        [1 + trace, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], axis=-1
    )
    k = np.argmax(cand, axis=-1)
    s = 2.0 * np.sqrt(np.maximum(cand[np.arange(len(k)), k], 1e-300))
    r21_12 = Rf[:, 2, 1] - Rf[:, 1, 2]
    r02_20 = Rf[:, 0, 2] - Rf[:, 2, 0]
    r10_01 = Rf[:, 1, 0] - Rf[:, 0, 1]
    r01p = Rf[:, 0, 1] + Rf[:, 1, 0]
    r02p = Rf[:, 0, 2] + Rf[:, 2, 0]
    r12p = Rf[:, 1, 2] + Rf[:, 2, 1]
    table = np.stack(
        [
            np.stack([s / 4, r21_12 / s, r02_20 / s, r10_01 / s], -1),
            np.stack([r21_12 / s, s / 4, r01p / s, r02p / s], -1),
            np.stack([r02_20 / s, r01p / s, s / 4, r12p / s], -1),
            np.stack([r10_01 / s, r02p / s, r12p / s, s / 4], -1),
        ],
        axis=0,
    )
    q = table[k, np.arange(len(k))]
    q = q * np.where(q[:, :1] < 0, -1.0, 1.0)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return q.reshape(batch + (4,))


def quat_from_axis_angle(axis: np.ndarray, angle_rad: np.ndarray | float) -> np.ndarray:
    """Quaternion of a rotation by ``angle_rad`` about ``axis`` (normalised here)."""
    axis = np.asarray(axis, dtype=float)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        raise QuaternionError("rotation axis must be non-zero")
    half = 0.5 * np.asarray(angle_rad, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis / n], axis=-1)


def quat_to_axis_angle(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(axis (..., 3), angle_rad (...))`` of unit ``q``, angle in [0, π] (shortest turn).

    For the identity the axis is arbitrary and returned as ``[1, 0, 0]``.
    """
    q = np.asarray(q, dtype=float)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    safe = s > 1e-12
    axis = np.where(
        safe[..., None], q[..., 1:] / np.where(safe, s, 1.0)[..., None], np.array([1.0, 0, 0])
    )
    return axis, angle


def quat_dot_abs(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """``|⟨q1, q2⟩|``: 1 for the same rotation whatever the sign (double cover)."""
    return np.abs(np.sum(np.asarray(q1, float) * np.asarray(q2, float), axis=-1))


def quat_angle_rad(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Angle [rad] of the relative rotation between unit ``q1`` and ``q2``, in [0, π]."""
    return 2.0 * np.arccos(np.clip(quat_dot_abs(q1, q2), 0.0, 1.0))


def quat_slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Spherical interpolation from ``q0`` (t=0) to ``q1`` (t=1) along the shorter arc."""
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0, -q1, q1)  # shorter arc
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    sin_t = np.sin(theta)
    near = sin_t < 1e-6
    safe_sin = np.where(near, 1.0, sin_t)
    w0 = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe_sin)
    w1 = np.where(near, t, np.sin(t * theta) / safe_sin)
    return quat_normalize(w0 * q0 + w1 * q1)


def rot_axis_angle_matrix(axis: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """Rodrigues rotation matrices ``(..., 3, 3)`` for unit ``axis (..., 3)`` and angles ``(...)``.

    The axis must already be unit length (not checked: this is used on hot paths with
    constant axes).
    """
    axis = np.asarray(axis, dtype=float)
    angle = np.asarray(angle_rad, dtype=float)
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    zero = np.zeros_like(x)
    K = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(axis.shape[:-1] + (3, 3))
    s = np.sin(angle)[..., None, None]
    c = np.cos(angle)[..., None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)
