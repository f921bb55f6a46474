"""Compiled (numba) inner loops of the optimising hand mappers.

A mapper evaluation is one Pinocchio FK + joint Jacobians (C++, ~3 us for the CASIA hand)
followed by the cost, its gradient and the capsule clearances. Written as numpy calls that
second part is ~40 small calls, each ~1 us of dispatch for a few hundred flops; here it is
one compiled call per step. ``tests/unit/test_hand_kernels.py`` checks each kernel against
a numpy formulation of the same maths (``collision.segment_distances``,
``HandKinematics.point_jacobians``) and the gradient against central differences.

Conventions: positions [m], joint quantities [rad]; ``J`` is Pinocchio's world-frame joint
Jacobian ``data.J`` (6, nv), rows 0-2 linear, 3-5 angular; ``support`` (K, nv) is 1 where
velocity column j moves point k. Everything is float64, loops in C order, no allocation in
the per-evaluation kernels (outputs are preallocated by the caller).

The first call of each kernel compiles it (a few seconds); ``cache=True`` keeps the machine
code under ``__pycache__`` (or ``NUMBA_CACHE_DIR``) for the next process.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_TINY = 1e-12


@njit(cache=True)
def expand(B: np.ndarray, u: np.ndarray, c: np.ndarray, out: np.ndarray) -> None:
    """``out = B u + c``: full joints from free joints (couplings) [rad]."""
    for i in range(B.shape[0]):
        acc = c[i]
        for j in range(B.shape[1]):
            acc += B[i, j] * u[j]
        out[i] = acc


@njit(cache=True)
def point_force_to_q(P: np.ndarray, F: np.ndarray, support: np.ndarray, J: np.ndarray,
                     out: np.ndarray) -> None:
    """Gradient over q of a loss whose gradient over the point positions is F (K, 3).

    Point k moved by joint j has velocity v_j + w_j x p_k, so
    dL/dq_j = sum_k support_kj (F_k . v_j + (p_k x F_k) . w_j) (principle of virtual work).
    """
    nv = J.shape[1]
    for j in range(nv):
        out[j] = 0.0
    for k in range(P.shape[0]):
        fx, fy, fz = F[k, 0], F[k, 1], F[k, 2]
        px, py, pz = P[k, 0], P[k, 1], P[k, 2]
        mx = py * fz - pz * fy
        my = pz * fx - px * fz
        mz = px * fy - py * fx
        for j in range(nv):
            if support[k, j] != 0.0:
                out[j] += (fx * J[0, j] + fy * J[1, j] + fz * J[2, j]
                           + mx * J[3, j] + my * J[4, j] + mz * J[5, j])


@njit(cache=True)
def quadratic_point_cost(Q: np.ndarray, b: np.ndarray, c0: float, P: np.ndarray,
                         F: np.ndarray) -> float:
    """``0.5 P^T Q P - P^T b + c0`` (summed over x, y, z) and its gradient F = Q P - b."""
    K = P.shape[0]
    cost = c0
    for k in range(K):
        for a in range(3):
            acc = 0.0
            for m in range(K):
                acc += Q[k, m] * P[m, a]
            f = acc - b[k, a]
            F[k, a] = f
            cost += 0.5 * P[k, a] * (f - b[k, a])
    return cost


@njit(cache=True)
def hybrid_cost_grad(u: np.ndarray, u_prev: np.ndarray, q: np.ndarray, P: np.ndarray,
                     J: np.ndarray, support: np.ndarray, B: np.ndarray, BtB: np.ndarray,
                     Q: np.ndarray, b: np.ndarray, c0: float, w3: float,
                     term_q: np.ndarray, term_target: np.ndarray, term_group: np.ndarray,
                     w2: np.ndarray, delta: float, F: np.ndarray, gq: np.ndarray,
                     norms: np.ndarray, term_w: np.ndarray, g: np.ndarray) -> float:
    """The eq 1 cost at u (FK already run: point positions P, Jacobian J) and its gradient
    over the free joints into ``g``.

    Terms: the vector terms as the quadratic form of the point positions (Q, b, c0 of
    ``OptimizingMapper._set_quadratic``); smoothness w3 |B (u - u_prev)|^2; the joint term
    sum_g w2_g (sqrt(|e_g|^2 + delta^2) - delta) over the groups of entries
    e = q[term_q] - term_target (skipped when ``term_q`` is empty). ``term_w`` receives the
    per-entry IRLS weights w2_g / norm_g (the preconditioner uses them).
    """
    cost = quadratic_point_cost(Q, b, c0, P, F)
    point_force_to_q(P, F, support, J, gq)
    nu = u.shape[0]
    # Smoothness: w3 du^T BtB du, gradient 2 w3 BtB du (added to g below).
    for i in range(nu):
        acc = 0.0
        for j in range(nu):
            acc += BtB[i, j] * (u[j] - u_prev[j])
        g[i] = 2.0 * w3 * acc
        cost += w3 * (u[i] - u_prev[i]) * acc
    n_term = term_q.shape[0]
    if n_term:
        for k in range(norms.shape[0]):
            norms[k] = delta * delta
        for e in range(n_term):
            d = q[term_q[e]] - term_target[e]
            norms[term_group[e]] += d * d
        for k in range(norms.shape[0]):
            nrm = math.sqrt(norms[k])
            cost += w2[k] * (nrm - delta)
            norms[k] = w2[k] / nrm
        for e in range(n_term):
            w = norms[term_group[e]]
            term_w[e] = w
            gq[term_q[e]] += w * (q[term_q[e]] - term_target[e])
    # g += B^T gq
    for j in range(nu):
        acc = 0.0
        for i in range(B.shape[0]):
            acc += gq[i] * B[i, j]
        g[j] += acc
    return cost


@njit(cache=True)
def linearized_values(jac_u: np.ndarray, u: np.ndarray, u_lin: np.ndarray,
                      value_lin: np.ndarray, out: np.ndarray) -> float:
    """Constraint values linearised at u_lin: ``out = value_lin + jac_u (u - u_lin)``;
    returns their maximum (-inf with none)."""
    worst = -np.inf
    for i in range(jac_u.shape[0]):
        acc = value_lin[i]
        for j in range(u.shape[0]):
            acc += jac_u[i, j] * (u[j] - u_lin[j])
        out[i] = acc
        if acc > worst:
            worst = acc
    return worst


@njit(cache=True, inline="always")
def _clamp01(x: float) -> float:
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@njit(cache=True)
def capsule_clearances(P: np.ndarray, ends: np.ndarray, safe_m: np.ndarray,
                       jac_sign: np.ndarray, J: np.ndarray, with_jacobian: bool,
                       value: np.ndarray, jac_q: np.ndarray) -> None:
    """Every capsule pair's ``safe_m - dist`` [m] into ``value`` and its gradient over q
    into ``jac_q`` (with ``with_jacobian``).

    ``ends`` (4, n): point rows of p1, q1, p2, q2 (segment 1 = p1 q1, segment 2 = p2 q2).
    Closest points as ``collision.segment_distances`` (Ericson; same clamping order); the
    gradient holds them fixed (envelope theorem): d dist / dq_j = u . v_j + (c1 x u) . w_j
    with u = (c1 - c2) / dist, signed per joint by ``jac_sign`` (+1 moves capsule b only,
    -1 capsule a only, 0 both or neither).
    """
    nv = J.shape[1]
    for p in range(ends.shape[1]):
        i1, j1, i2, j2 = ends[0, p], ends[1, p], ends[2, p], ends[3, p]
        d1x = P[j1, 0] - P[i1, 0]
        d1y = P[j1, 1] - P[i1, 1]
        d1z = P[j1, 2] - P[i1, 2]
        d2x = P[j2, 0] - P[i2, 0]
        d2y = P[j2, 1] - P[i2, 1]
        d2z = P[j2, 2] - P[i2, 2]
        rx = P[i1, 0] - P[i2, 0]
        ry = P[i1, 1] - P[i2, 1]
        rz = P[i1, 2] - P[i2, 2]
        a = d1x * d1x + d1y * d1y + d1z * d1z
        bb = d1x * d2x + d1y * d2y + d1z * d2z
        c = d1x * rx + d1y * ry + d1z * rz
        e = d2x * d2x + d2y * d2y + d2z * d2z
        f = d2x * rx + d2y * ry + d2z * rz
        s = _clamp01((bb * f - c * e) / max(a * e - bb * bb, _TINY))
        t = _clamp01((bb * s + f) / max(e, _TINY))
        s = _clamp01((bb * t - c) / max(a, _TINY))
        c1x = P[i1, 0] + s * d1x
        c1y = P[i1, 1] + s * d1y
        c1z = P[i1, 2] + s * d1z
        dx = c1x - P[i2, 0] - t * d2x
        dy = c1y - P[i2, 1] - t * d2y
        dz = c1z - P[i2, 2] - t * d2z
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        value[p] = safe_m[p] - dist
        if not with_jacobian:
            continue
        inv = 1.0 / max(dist, _TINY)
        ux, uy, uz = dx * inv, dy * inv, dz * inv
        mx = c1y * uz - c1z * uy
        my = c1z * ux - c1x * uz
        mz = c1x * uy - c1y * ux
        for j in range(nv):
            sg = jac_sign[p, j]
            if sg == 0.0:
                jac_q[p, j] = 0.0
            else:
                jac_q[p, j] = sg * (ux * J[0, j] + uy * J[1, j] + uz * J[2, j]
                                    + mx * J[3, j] + my * J[4, j] + mz * J[5, j])


@njit(cache=True)
def vector_targets(keypoints: np.ndarray, human_task: np.ndarray, human_origin: np.ndarray,
                   R: np.ndarray, rotate: bool, enter_m: np.ndarray, exit_m: np.ndarray,
                   eta_m: np.ndarray, alpha: float, mu_projected: np.ndarray,
                   mu_far: np.ndarray, s1_index: np.ndarray, eps_edges_m: np.ndarray,
                   lambda_by_band: np.ndarray, projected: np.ndarray, target: np.ndarray,
                   w1: np.ndarray, dist_m: np.ndarray, w2_s1: np.ndarray) -> None:
    """Eq 2-4 for every vector of a frame (``VectorTargets.update``).

    h = R (keypoint[task] - keypoint[origin]); the projection flag enters below enter_m and
    leaves only above exit_m (hysteresis); projected: target eta h/|h|, weight mu_projected;
    else alpha h, mu_far. Eq 4 on the S1 vectors (``s1_index``): the weight of band
    "number of ``eps_edges_m`` below d" (0, 1 or 2) from ``lambda_by_band``.
    """
    for i in range(human_task.shape[0]):
        a, o = human_task[i], human_origin[i]
        hx = keypoints[a, 0] - keypoints[o, 0]
        hy = keypoints[a, 1] - keypoints[o, 1]
        hz = keypoints[a, 2] - keypoints[o, 2]
        if rotate:
            x = R[0, 0] * hx + R[0, 1] * hy + R[0, 2] * hz
            y = R[1, 0] * hx + R[1, 1] * hy + R[1, 2] * hz
            z = R[2, 0] * hx + R[2, 1] * hy + R[2, 2] * hz
            hx, hy, hz = x, y, z
        d = math.sqrt(hx * hx + hy * hy + hz * hz)
        dist_m[i] = d
        proj = (projected[i] or d < enter_m[i]) and d <= exit_m[i]
        projected[i] = proj
        if proj:
            scale = eta_m[i] / max(d, 1e-9)
            w1[i] = mu_projected[i]
        else:
            scale = alpha
            w1[i] = mu_far[i]
        target[i, 0] = scale * hx
        target[i, 1] = scale * hy
        target[i, 2] = scale * hz
    for k in range(s1_index.shape[0]):
        d = dist_m[s1_index[k]]
        band = 0
        for edge in eps_edges_m:
            if edge < d:
                band += 1
        w2_s1[k] = lambda_by_band[band]


@njit(cache=True)
def vector_quadratic(incidence: np.ndarray, w: np.ndarray, T: np.ndarray, Q: np.ndarray,
                     b: np.ndarray) -> float:
    """The vector terms sum_i w_i |A_i P - t_i|^2 as 0.5 P^T Q P - P^T b + c0: fills
    Q = 2 A^T W A and b = 2 A^T W T, returns c0 = sum_i w_i |t_i|^2 (A = incidence)."""
    n, K = incidence.shape
    for k in range(K):
        for m in range(K):
            Q[k, m] = 0.0
        b[k, 0] = b[k, 1] = b[k, 2] = 0.0
    c0 = 0.0
    for i in range(n):
        wi = w[i]
        c0 += wi * (T[i, 0] * T[i, 0] + T[i, 1] * T[i, 1] + T[i, 2] * T[i, 2])
        for k in range(K):
            ak = incidence[i, k]
            if ak == 0.0:
                continue
            s = 2.0 * wi * ak
            b[k, 0] += s * T[i, 0]
            b[k, 1] += s * T[i, 1]
            b[k, 2] += s * T[i, 2]
            for m in range(K):
                am = incidence[i, m]
                if am != 0.0:
                    Q[k, m] += s * am
    return c0


@njit(cache=True)
def bound_projected_gradient(g_u: np.ndarray, D: np.ndarray, u: np.ndarray,
                             lower: np.ndarray, upper: np.ndarray, out: np.ndarray) -> float:
    """The gradient over z = u / D with the components that push into a limit u sits on
    set to zero, into ``out``; returns 0.5 |out|^2 (the decrease a Newton step in z would
    bring with an identity Hessian)."""
    half_sq = 0.0
    for i in range(u.shape[0]):
        gi = g_u[i] * D[i]
        if (u[i] <= lower[i] and gi > 0.0) or (u[i] >= upper[i] and gi < 0.0):
            gi = 0.0
        out[i] = gi
        half_sq += 0.5 * gi * gi
    return half_sq


@njit(cache=True)
def select_near_pairs(value: np.ndarray, broad_m: float, pinch_pair: np.ndarray,
                      pinching: np.ndarray, allowed: np.ndarray, near: np.ndarray) -> int:
    """A frame's clearance constraints: every pair is ``allowed`` but the pinch pairs of
    the S1 vectors that are ``pinching``; ``near`` = allowed and value > -broad_m (closer
    than broad_m to its clearance). Returns the number of near pairs."""
    for p in range(value.shape[0]):
        allowed[p] = True
    for k in range(pinch_pair.shape[0]):
        if pinching[k] and pinch_pair[k] >= 0:
            allowed[pinch_pair[k]] = False
    n = 0
    for p in range(value.shape[0]):
        near[p] = allowed[p] and value[p] > -broad_m
        if near[p]:
            n += 1
    return n
