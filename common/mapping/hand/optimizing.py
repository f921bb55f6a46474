"""The optimising modes: hybrid (eq 1-4) and direct_cartesian, solved with NLopt LD_SLSQP.

Both minimise weighted squared errors of robot vectors against targets built from the human
keypoints, over the free robot joints u (q = B u + c, joint limits as bounds), plus the
eq 1 smoothness term; hybrid adds the joint-similarity term. One objective evaluation is
one FK + joint Jacobians (``HandKinematics.update``) and a handful of numpy operations on
preallocated arrays; the gradient is analytic.
"""

from __future__ import annotations

import time

import nlopt
import numpy as np

from common.mapping.hand import kernels
from common.mapping.hand.collision import CapsuleCollision, capsule_points
from common.mapping.hand.config import HandMappingConfig
from common.mapping.hand.errors import MappingConfigError
from common.mapping.hand.kinematics import HandKinematics
from common.mapping.hand.mapper import HandMapper, MapperCounters, MapResult, register_mode
from common.mapping.hand.robot import JointMap, build_joint_map, build_kinematics
from common.mapping.hand.vectors import (
    S1,
    S2,
    S3,
    VectorGroup,
    VectorTargets,
    W,
    build_vector_group,
)

# NLopt return codes that still leave a usable point (ours: the best one evaluated).
_BUDGET_CODES = (nlopt.MAXTIME_REACHED, nlopt.MAXEVAL_REACHED)


class OptimizingMapper(HandMapper):
    """Shared solver of the vector-based modes."""

    sets: tuple[int, ...] = (S1, S2, S3, W)
    use_joint_term: bool = True
    use_collision: bool = True

    @classmethod
    def from_config(cls, cfg: HandMappingConfig) -> OptimizingMapper:
        group = build_vector_group(cfg, cls.sets)
        points = list(group.points)
        cap_index: list[int] = []
        if cls.use_collision and cfg.collision is not None and cfg.collision.capsules:
            where = {(p.frame, p.offset_m): i for i, p in enumerate(points)}
            for p in capsule_points(cfg.collision):
                key = (p.frame, p.offset_m)
                if key not in where:
                    where[key] = len(points)
                    points.append(p)
                cap_index.append(where[key])
        kin = build_kinematics(cfg, points)
        return cls(cfg, kin, build_joint_map(cfg, kin), group, cap_index or None)

    def __init__(self, cfg: HandMappingConfig, kin: HandKinematics, joint_map: JointMap,
                 group: VectorGroup, capsule_point_index: list[int] | None = None) -> None:
        super().__init__(cfg, kin, joint_map)
        self.group = group
        self.targets = VectorTargets(group, cfg)
        K = kin.n_points
        # Vectors join the group's points; the capsule end points follow them in kin.
        self._incidence = np.zeros((group.n, K))
        self._incidence[:, :group.incidence.shape[1]] = group.incidence
        s1_fingers_all = [f for f, k in zip(group.finger, group.kind, strict=True) if k == S1]
        self.collision = (
            CapsuleCollision(cfg.collision, capsule_point_index, kin.support_mask,
                             s1_fingers_all)
            if capsule_point_index else None)
        self._s1_mask = group.kind == S1
        self._Q = np.zeros((K, K))
        self._b = np.zeros((K, 3))
        self._c0 = 0.0
        self._F = np.zeros((K, 3))  # the cost's gradient over the point positions
        self._gq = np.zeros(kin.model.nv)  # ... and over q
        w = cfg.weights
        self._w3 = w.w3
        self._BtB = kin.B.T @ kin.B
        self._delta = w.joint_norm_smoothing_rad
        # Joint term (eq 1, 4): each S1 vector (thumb -> finger f) brings f's joints.
        s1_fingers = [f for f, k in zip(group.finger, group.kind, strict=True) if k == S1]
        term_entries, term_group = [], []
        if self.use_joint_term:
            for e in np.flatnonzero(joint_map.in_term):
                if joint_map.finger[e] in s1_fingers:
                    term_entries.append(e)
                    term_group.append(s1_fingers.index(joint_map.finger[e]))
        self._term_entries = np.asarray(term_entries, dtype=int)
        self._term_q = joint_map.q_index[self._term_entries]
        self._term_group = np.asarray(term_group, dtype=int)
        self._n_groups = len(s1_fingers)
        self._term_target = np.zeros(len(term_entries))
        self._has_term = len(term_entries) > 0
        self._term_w = np.zeros(len(term_entries))  # IRLS weights at the last evaluation
        self._norms = np.zeros(self._n_groups)
        # Preallocated per-frame state.
        self._u_prev = kin.free_from_q(self._q_last).copy()
        self._best_u = self._u_prev.copy()
        self._best_cost = np.inf
        self._cache_g = np.zeros(kin.nu)
        self._cache_f = 0.0
        self._cache_valid = False
        s = cfg.solver
        self._precondition = s.precondition
        self._refresh_D = s.precondition_refresh_frames
        self._since_D = s.precondition_refresh_frames  # first solve computes it
        self._proj_at_D = b""  # the projection flags (bytes) D was taken with
        self._xtol_rad = s.xtol_abs_rad
        self._ftol_abs = s.ftol_abs
        self._D = np.ones(kin.nu)  # u = D z: SLSQP works on z
        self._bounds_D: np.ndarray | None = None  # the D NLopt's bounds were set for
        self._cache_zb = b""  # the bytes of the cached z: a cheaper test than array_equal
        self._gz = np.zeros(kin.nu)
        self._gz_free = np.zeros(kin.nu)  # _skip_converged's bound-projected gradient
        self._sw = np.zeros(3 * group.n)
        self._term_scatter = np.zeros(kin.nq)
        self._B2 = kin.B**2
        self._diag_BtB = np.diag(self._BtB).copy()
        opt = nlopt.opt(nlopt.LD_SLSQP, kin.nu)
        opt.set_min_objective(self._objective)
        opt.set_ftol_abs(s.ftol_abs)
        opt.set_maxeval(s.max_evals)
        opt.set_maxtime(s.max_time_s)
        self._opt = opt
        self._n_con = 0
        self._con_tol = 1e-4  # [m]: SLSQP's tolerance on the clearance constraints
        self._last_feasible = False  # the last answer met every clearance
        self._max_resolves = 3  # SLSQP re-runs a frame with newly met pairs as constraints
        self._max_evals = s.max_evals
        # Linearised clearances between exact points (see _evaluate); an answer whose exact
        # clearance misses the linearised one by more than this is re-solved from there.
        self._relin_m = cfg.collision.relinearize_m if cfg.collision is not None else 0.0
        self._linearize = self._relin_m > 0.0
        self._lin_u = np.zeros(kin.nu)
        # The u (bytes) and the evaluation count of the collision's current all-pair values.
        self._col_u, self._col_n = b"", -1
        self._min_resolve_evals = 3
        self._hold_viol_m = (0.5 * cfg.collision.margin_m if cfg.collision is not None
                             else np.inf)
        self._best_viol = np.inf
        # At the best point: every pair's clearance value, if evaluated there.
        self._best_value = np.zeros(self.collision.n_pairs if self.collision else 0)
        self._best_has_value = False
        if self.collision is not None:
            _check_rigid_capsules(kin, self.collision, cfg)
        self.last_cost = np.nan
        # A short closing motion now, then back to the initial state: every kernel is
        # compiled (or loaded from numba's cache) here, so no frame in use pays for it.
        self._warm_up()

    def reset(self) -> None:
        super().reset()
        self.targets.reset()
        self._since_D = self._refresh_D
        self._u_prev = self.kin.free_from_q(self._q_last).copy()
        self._col_u = b""
        self._last_feasible = False
        self._cache_valid = False

    def _warm_up(self) -> None:
        """Map open hand -> fist (clearance constraints active on the way), then reset the
        warm start, the pinch state and the counters: the first call of each numba kernel
        compiles it (seconds) or loads it from the cache, and that must not land in a frame."""
        from common.human.hand import default_hand

        hand = default_hand()
        q_open, q_fist = hand.pose("open"), hand.pose("fist")
        for s in np.linspace(0.0, 1.0, 5):
            q = (1.0 - s) * q_open + s * q_fist
            self.map(hand.keypoints_m(q), q)
        self.reset()
        self.counters = MapperCounters()

    # ------------------------------------------------------------------ objective
    def _constraint(self, result: np.ndarray, z: np.ndarray, grad: np.ndarray) -> None:
        """NLopt's view of the collision constraints over z = u / D (same cache)."""
        self._evaluate_z(z)
        result[:] = self._con_val
        if grad.size > 0:
            np.multiply(self._con_jac_u, self._D, out=grad)

    def _objective(self, z: np.ndarray, grad: np.ndarray) -> float:
        """NLopt's view: the cost over z = u / D, with its gradient."""
        self._evaluate_z(z)
        if grad.size > 0:
            grad[:] = self._gz
        return self._cache_f

    def _evaluate_z(self, z: np.ndarray) -> None:
        """Evaluate at u = z D unless z is the cached point; leaves the gradient over z in
        ``_gz``. SLSQP asks for f alone, then for f and grad, then for the constraints at
        the same point: compute all of them once and answer the repeats from the cache."""
        zb = z.tobytes()
        if not (self._cache_valid and zb == self._cache_zb):
            t0 = time.perf_counter()
            self._cache_zb = zb
            self._evaluate(z * self._D)
            np.multiply(self._cache_g, self._D, out=self._gz)
            self.counters.callbacks_s += time.perf_counter() - t0

    def _evaluate(self, u: np.ndarray, select_pairs: bool = False, exact: bool = False) -> float:
        """Eq 1 cost at u [rad]; leaves its gradient over u in ``_cache_g`` and the active
        clearance constraints' values and Jacobians in ``_con_val``, ``_con_jac_u``.

        ``select_pairs`` (a frame's first evaluation, at the warm start): every pair's
        clearance is computed from this FK and the frame's constraints are picked from it.
        The clearances are exact there and with ``exact``; otherwise (``relinearize_m`` > 0)
        SLSQP gets them linearised at the last exact point, which its QP does anyway, and
        the answer is checked exactly after the run.

        The vector terms sum_i w_i |A_i P - t_i|^2 are the quadratic form
        0.5 P^T Q P - P^T b + c0 of the point positions P (Q, b, c0 set once a frame by
        ``_set_quadratic``), whose gradient over P is F = Q P - b.
        """
        kin = self.kin
        P = kin.update(u)
        J = kin.J
        # One compiled call: vector terms, smoothness, joint term (IRLS weights kept in
        # _term_w for the preconditioner) and the gradient over u into _cache_g.
        cost = kernels.hybrid_cost_grad(
            u, self._u_prev, kin.q_rad, P, J, kin.support_mask, kin.B, self._BtB, self._Q,
            self._b, self._c0, self._w3, self._term_q, self._term_target, self._term_group,
            self.targets.w2_s1, self._delta, self._F, self._gq, self._norms, self._term_w,
            self._cache_g)
        viol = 0.0
        col = self.collision
        exact = exact or select_pairs or not self._linearize
        evaluated = col is not None and (select_pairs or (exact and self._n_con > 0))
        if not evaluated and self._n_con:
            viol = kernels.linearized_values(self._con_jac_u, u, self._lin_u, self._lin_val,
                                             self._con_val)
        if evaluated:
            ub = u.tobytes()
            if not (ub == self._col_u and col.evaluations == self._col_n):
                col.evaluate(P, J)
                self._col_u, self._col_n = ub, col.evaluations
            # else: the answer check (this frame's, before a re-run, or the last frame's,
            # before this first evaluation) left every pair's exact values at this u
            if select_pairs:
                # Thumb-finger contact is allowed where the human's tips are within S1's enter
                # distance (not in the hysteresis band above it): that contact is the pinch.
                t = self.targets
                n = col.begin_frame((t.human_dist_m < t.enter_m)[self._s1_mask])
                if n != self._n_con:
                    self._install_constraints(n)
            if self._n_con:
                viol = col.take_active(self._con_val, self._con_jac_q)
                np.dot(self._con_jac_q, kin.B, out=self._con_jac_u)
                self._lin_u[:] = u
                np.copyto(self._lin_val, self._con_val)
        # The best point: feasible (within the constraint tolerance) first, then cheapest.
        if (self._best_viol > self._con_tol or cost < self._best_cost) if viol <= self._con_tol \
                else viol < self._best_viol:
            self._best_cost, self._best_viol = cost, viol
            self._best_u[:] = u
            if evaluated:
                np.copyto(self._best_value, col.value)
            self._best_has_value = evaluated
        self._cache_f = cost
        self._cache_valid = True
        return cost

    def _set_quadratic(self) -> None:
        """Q, b, c0 of the vector terms for this frame's targets and weights."""
        self._c0 = kernels.vector_quadratic(self._incidence, self.targets.w1,
                                            self.targets.target_m, self._Q, self._b)

    def _diag_hessian(self) -> np.ndarray:
        """Gauss-Newton diagonal of the cost's Hessian over u at the last evaluation."""
        kin = self.kin
        Jp = kin.point_jacobians()  # (K, 3, nv)
        n = self.group.n
        Jv = (self._incidence @ Jp.reshape(kin.n_points, -1)).reshape(3 * n, -1) @ kin.B
        self._sw.reshape(n, 3)[:] = self.targets.w1[:, None]
        H = 2.0 * np.einsum("i,ij,ij->j", self._sw, Jv, Jv)
        H += (2.0 * self._w3) * self._diag_BtB
        if self._has_term:
            self._term_scatter[self._term_q] = self._term_w
            H += self._term_scatter @ self._B2
        return H

    # ------------------------------------------------------------------ solve
    def _count(self, key: str) -> None:
        """One more of the named event in the metrics' ``counters.extra``."""
        self.counters.extra[key] = self.counters.extra.get(key, 0) + 1

    def _install_constraints(self, n: int) -> None:
        self._opt.remove_inequality_constraints()
        self._n_con = n
        self._con_val = np.zeros(n)
        self._con_jac_q = np.zeros((n, self.kin.model.nv))
        self._con_jac_u = np.zeros((n, self.kin.nu))
        self._lin_val = np.zeros(n)
        if n:
            self._opt.add_inequality_mconstraint(self._constraint, [self._con_tol] * n)

    def _run_slsqp(self, u0: np.ndarray) -> tuple[int, int]:
        """One SLSQP run from u0 (already evaluated); returns (nlopt code, evaluations)."""
        opt = self._opt
        D = self._D
        z0 = u0 / D
        self._cache_zb = z0.tobytes()
        np.multiply(self._cache_g, D, out=self._gz)
        t0 = time.perf_counter()
        try:
            opt.optimize(z0)
            code = opt.last_optimize_result()
            if code in _BUDGET_CODES:
                self.counters.budget_hits += 1
        except nlopt.RoundoffLimited:
            code = nlopt.ROUNDOFF_LIMITED  # the best evaluated point is still good
        except nlopt.runtime_error:
            # SLSQP's generic failure (e.g. an inconsistent linearised constraint set): the
            # best point it evaluated is still a valid answer; counted apart.
            code = nlopt.ROUNDOFF_LIMITED
            self._count("slsqp_generic_failures")
        except (RuntimeError, ValueError):
            code = nlopt.FAILURE
        self.counters.solver_s += time.perf_counter() - t0
        return code, opt.get_numevals()

    def _skip_converged(self, u0: np.ndarray) -> bool:
        """True if u0 (just evaluated) already meets the stopping test: the decrease a
        Newton step would bring, 0.5 |projected gradient|^2 in the preconditioned variables,
        is below ftol_abs. A held pose then costs one evaluation instead of an SLSQP run.

        With collision constraints: u0 must be feasible, and the gradient is first projected
        off the binding constraints' normals (KKT: multipliers >= 0 cancel that part).
        """
        if self._n_con and float(self._con_val.max()) > self._con_tol:
            return False  # infeasible: no gradient test can pass it
        g = self._gz_free
        kin = self.kin
        # The gradient in z, zero where it pushes into a limit u0 sits on.
        if kernels.bound_projected_gradient(self._cache_g, self._D, u0, kin.u_lower_rad,
                                            kin.u_upper_rad, g) < self._ftol_abs:
            return True  # converged without any constraint's help (multipliers 0)
        if not self._n_con:
            return False
        binding = self._con_val > -self._con_tol
        if not binding.any():
            return False
        A = self._con_jac_u[binding] * self._D  # (m, nu) in z
        try:  # least-squares multipliers from the normal equations (cheaper than lstsq)
            lam = np.linalg.solve(A @ A.T, -(A @ g))
        except np.linalg.LinAlgError:  # dependent normals
            lam = np.linalg.lstsq(A.T, -g, rcond=None)[0]
        if float(lam.min()) < -1e-9:
            return False  # the cost pulls away from a constraint: not a minimum
        g += A.T @ lam
        return 0.5 * float(g @ g) < self._ftol_abs

    def _map(self, keypoints_m: np.ndarray, human_q_rad: np.ndarray) -> MapResult:
        t0 = time.perf_counter()
        self.targets.update(keypoints_m)
        if self._has_term:
            self._term_target[:] = self.joint_map.robot_from_human(human_q_rad)[self._term_entries]
        self._set_quadratic()
        kin = self.kin
        u0 = kin.clamp_free(self._u_prev)
        self._best_cost, self._best_viol = np.inf, np.inf
        # SLSQP's first point; also where the preconditioner and the frame's pairs are taken.
        self._evaluate(u0, select_pairs=True)
        # The stopping test with the last frame's D: a held pose needs nothing more.
        skip = self._skip_converged(u0)
        if self._precondition and not skip:
            # SLSQP starts from an identity Hessian; in z = u / D with D = diag(H)^-1/2 its
            # first steps are Newton-like, which saves iterations (same minimum, same bounds).
            # H changes slowly: refresh it every few solves, or when a projection switched.
            self._since_D += 1
            proj = self.targets.projected
            proj_b = proj.tobytes()
            if self._since_D >= self._refresh_D or proj_b != self._proj_at_D:
                self._D = 1.0 / np.sqrt(np.maximum(self._diag_hessian(), 1e-6))
                self._proj_at_D = proj_b
                self._since_D = 0
                self._bounds_D = None
        if skip:
            self.last_cost = self._best_cost
            self._u_prev = u0.copy()
            return MapResult(kin.expand(u0).copy(), True, time.perf_counter() - t0, 1)
        opt = self._opt
        D = self._D
        if self._bounds_D is not D:  # NLopt keeps them: set again only for a new D
            opt.set_lower_bounds(kin.u_lower_rad / D)
            opt.set_upper_bounds(kin.u_upper_rad / D)
            opt.set_xtol_abs(self._xtol_rad / D)
            self._bounds_D = D
        code, n_evals = self._run_slsqp(u0)
        feasible = True
        if self.collision is not None and code != nlopt.FAILURE and np.isfinite(self._best_cost):
            # Pairs the selection left out but the solution runs into: constrain them too and
            # continue from there (rare: the selection keeps pairs within broad_phase_m).
            col = self.collision
            for attempt in range(self._max_resolves + 1):
                u1 = kin.clamp_free(self._best_u)  # a copy, as answered
                if not self._best_has_value:  # linearised (or no constraint) at the answer
                    # Exact values and Jacobians of every pair at the answer, which is also
                    # the next frame's start: its first evaluation reuses them.
                    col.evaluate(kin.update(u1), kin.J)
                    self._col_u, self._col_n = u1.tobytes(), col.evaluations
                    np.copyto(self._best_value, col.value)
                added = col.extend(self._best_value)
                # The exact clearances of the constrained pairs at the answer: the linearised
                # ones SLSQP met can be off by the curvature over the step.
                exact_viol = (float(self._best_value[col.active].max()) if col.n_active
                              else -np.inf)
                drift = exact_viol > max(self._best_viol, 0.0) + self._relin_m
                if not added and not drift:
                    self._best_viol = exact_viol
                    break
                if attempt == self._max_resolves:
                    feasible = False
                    self._best_viol = exact_viol
                    break
                key = "collision_resolves" if added else "collision_relinearizations"
                self._count(key)
                if added:
                    self._install_constraints(self.collision.n_active)
                self._best_cost, self._best_viol = np.inf, np.inf
                self._evaluate(u1, exact=True)
                # The frame's evaluation budget is shared with the re-runs (at least a few
                # SLSQP steps each): the tail stays bounded by max_evals, not 4x it.
                self._opt.set_maxeval(max(self._min_resolve_evals, self._max_evals - n_evals))
                code, more = self._run_slsqp(u1)
                self._opt.set_maxeval(self._max_evals)
                n_evals += more + 1
        u = self._best_u
        if code == nlopt.FAILURE or not np.isfinite(self._best_cost) or not np.all(
            np.isfinite(u)
        ):
            self.counters.solver_failures += 1
            return MapResult(self._q_last.copy(), False, time.perf_counter() - t0, n_evals)
        feasible = feasible and self._best_viol <= self._hold_viol_m
        if not feasible and self._last_feasible:
            # Stopped (budget) before any point kept the links apart (a violation within half
            # the margin still leaves them that far from touching): the clearances depend on
            # q alone, so the last answer, which met them, still does; hold it.
            self._count("infeasible_holds")
            self._last_feasible = False  # next frame: take the best point rather than stall
            return MapResult(self._q_last.copy(), True, time.perf_counter() - t0, n_evals)
        self._last_feasible = feasible
        self.last_cost = self._best_cost
        self._u_prev = self.kin.clamp_free(u)  # a copy; z * D can round past a limit by 1 ulp
        q = self.kin.expand(self._u_prev).copy()
        return MapResult(q, True, time.perf_counter() - t0, n_evals)


@register_mode
class HybridMapper(OptimizingMapper):
    """Eq 1-4: vectors S1, S2, S3 and wrist -> tip, joint similarity, smoothness."""

    mode = "hybrid"
    sets = (S1, S2, S3, W)
    use_joint_term = True


@register_mode
class DirectCartesianMapper(OptimizingMapper):
    """Baseline: robot fingertips at the human fingertips scaled by alpha (wrist frame)."""

    mode = "direct_cartesian"
    sets = (W,)
    use_joint_term = False
    use_collision = False


def _check_rigid_capsules(kin: HandKinematics, col: CapsuleCollision,
                          cfg: HandMappingConfig) -> None:
    """Each capsule must sit on one link: no joint outside the ones moving both its ends
    may move either end (e.g. a capsule from a joint's axis to its child link would).
    ``CapsuleCollision.evaluate``'s gradient relies on it; checked at a random q."""
    rng = np.random.default_rng(0)
    kin.update(rng.uniform(kin.u_lower_rad, kin.u_upper_rad))
    Jp = kin.point_jacobians()  # (K, 3, nv)
    rows = col.capsule_point_rows
    moved = np.abs(Jp[rows] * (1.0 - col.capsule_support)[:, None, None, :]).max(axis=(1, 2, 3))
    bad = [c.name for c, m in zip(cfg.collision.capsules, moved, strict=True) if m > 1e-9]
    if bad:
        raise MappingConfigError(
            f"collision.capsules {bad}: the two ends are not on one rigid link (a joint moves "
            "one end but not the other); split the capsule at that joint")
