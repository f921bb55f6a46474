"""The compiled hand-mapping kernels against plain numpy formulations of the same maths."""

from __future__ import annotations

import numpy as np
import pytest

from common.mapping.hand import kernels
from common.mapping.hand.collision import segment_distances
from common.mapping.hand.config import load_mapping
from common.mapping.hand.mapper import create_mapper
from common.mapping.hand.motion_set import build_motion_set


@pytest.fixture(scope="module")
def hybrid():
    return create_mapper(load_mapping("casia"), "hybrid")


@pytest.fixture(scope="module")
def motion():
    return build_motion_set()


def _random_u(mapper, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(mapper.kin.u_lower_rad, mapper.kin.u_upper_rad)


@pytest.mark.parametrize("frame", [0, 40, 300, 900])
def test_vector_targets_match_numpy(hybrid, motion, frame):
    t = hybrid.targets
    t.reset()
    kp = motion.keypoints_m[frame]
    t.update(kp)
    g = t.group
    h = (kp[g.human_task] - kp[g.human_origin]) @ t.R_robot_human.T
    d = np.linalg.norm(h, axis=1)
    proj = (d < t.enter_m) & (d <= t.exit_m)
    scale = np.where(proj, t.eta_m / np.maximum(d, 1e-9), t.alpha)
    np.testing.assert_allclose(t.human_dist_m, d, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(t.projected, proj)
    np.testing.assert_allclose(t.target_m, h * scale[:, None], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(t.w1, np.where(proj, t.mu_projected, t.mu_far))
    band = np.searchsorted(t._eps_edges, d[t.is_s1])
    np.testing.assert_array_equal(t.w2_s1, t._lambda_by_band[band])


def test_projection_hysteresis_holds_between_enter_and_exit(hybrid, motion):
    t = hybrid.targets
    t.reset()
    kp = motion.keypoints_m[0].copy()
    s1 = int(np.flatnonzero(t.is_s1)[0])
    a, o = t.group.human_task[s1], t.group.human_origin[s1]
    direction = (kp[a] - kp[o]) / np.linalg.norm(kp[a] - kp[o])
    for dist_m, expected in ((0.5 * (t.enter_m[s1]), True),
                             (0.5 * (t.enter_m[s1] + t.exit_m[s1]), True),
                             (1.1 * t.exit_m[s1], False),
                             (0.5 * (t.enter_m[s1] + t.exit_m[s1]), False)):
        kp[a] = kp[o] + direction * dist_m
        t.update(kp)
        assert bool(t.projected[s1]) is expected, dist_m


@pytest.mark.parametrize("seed", range(4))
def test_cost_and_gradient_match_numpy(hybrid, motion, seed):
    m, kin = hybrid, hybrid.kin
    m.targets.reset()
    m.targets.update(motion.keypoints_m[200 + 150 * seed])
    m._set_quadratic()
    w, T = m.targets.w1, m.targets.target_m
    A = m._incidence
    np.testing.assert_allclose(m._Q, 2.0 * A.T @ (A * w[:, None]), rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(m._b, 2.0 * A.T @ (T * w[:, None]), rtol=1e-13, atol=1e-12)
    m._term_target[:] = np.random.default_rng(seed).normal(0.0, 0.3, m._term_target.shape)
    m._u_prev = _random_u(m, 100 + seed)
    u = _random_u(m, seed)
    cost = m._evaluate(u, exact=True)
    grad = m._cache_g.copy()

    P = kin.positions(kin.expand(u).copy())
    V = A @ P
    q = kin.expand(u).copy()
    du = u - m._u_prev
    e = q[m._term_q] - m._term_target
    nrm = np.sqrt(np.bincount(m._term_group, e * e, minlength=m._n_groups) + m._delta**2)
    expected = (float(np.sum(w[:, None] * (V - T) ** 2)) + m._w3 * float(du @ m._BtB @ du)
                + float(m.targets.w2_s1 @ (nrm - m._delta)))
    assert cost == pytest.approx(expected, rel=1e-12, abs=1e-12)

    # The gradient against central differences of the same cost.
    def f(uu):
        Pu = kin.positions(kin.expand(uu).copy())
        qq = kin.expand(uu).copy()
        ee = qq[m._term_q] - m._term_target
        nn = np.sqrt(np.bincount(m._term_group, ee * ee, minlength=m._n_groups) + m._delta**2)
        dd = uu - m._u_prev
        return (float(np.sum(w[:, None] * (A @ Pu - T) ** 2)) + m._w3 * float(dd @ m._BtB @ dd)
                + float(m.targets.w2_s1 @ (nn - m._delta)))

    h = 1e-6
    fd = np.array([(f(u + h * np.eye(kin.nu)[i]) - f(u - h * np.eye(kin.nu)[i])) / (2 * h)
                   for i in range(kin.nu)])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_capsule_clearances_match_segment_distances(hybrid, seed):
    m, kin, col = hybrid, hybrid.kin, hybrid.collision
    u = _random_u(m, seed)
    P = kin.update(u).copy()
    J = kin.data.J
    col.evaluate(P, J)
    X = P[col._ends_flat].reshape(4, col.n_pairs, 3)
    dist, diff, _, _, c1 = segment_distances(X)
    np.testing.assert_allclose(col.value, col._safe_m - dist, rtol=0, atol=1e-14)
    line = np.hstack([diff, np.cross(c1, diff)]) / dist[:, None]
    np.testing.assert_allclose(col.jac_q, (line @ J) * col._jac_sign, rtol=1e-12, atol=1e-13)
    value_only = col.value.copy()
    col.jac_q[:] = 7.0
    col.evaluate(P)
    np.testing.assert_array_equal(col.value, value_only)
    assert np.all(col.jac_q == 7.0)  # a value-only evaluation leaves the Jacobians alone


def test_point_force_to_q_matches_the_point_jacobians(hybrid):
    kin = hybrid.kin
    kin.update(_random_u(hybrid, 9))
    F = np.random.default_rng(9).normal(size=(kin.n_points, 3))
    out = np.zeros(kin.model.nv)
    kernels.point_force_to_q(kin.pos_m, F, kin.support_mask, kin.data.J, out)
    # sum_k J_k^T F_k with each point's own position Jacobian (K, 3, nv)
    np.testing.assert_allclose(out, np.einsum("ka,kaj->j", F, kin.point_jacobians()),
                               rtol=1e-12, atol=1e-13)


def test_linearized_values():
    rng = np.random.default_rng(3)
    jac, u, u0, v0 = rng.normal(size=(5, 4)), rng.normal(size=4), rng.normal(size=4), \
        rng.normal(size=5)
    out = np.zeros(5)
    worst = kernels.linearized_values(jac, u, u0, v0, out)
    np.testing.assert_allclose(out, v0 + jac @ (u - u0), rtol=1e-14)
    assert worst == out.max()
    assert kernels.linearized_values(np.zeros((0, 4)), u, u0, np.zeros(0), np.zeros(0)) == -np.inf
