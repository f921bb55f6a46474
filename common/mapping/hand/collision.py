"""Self-collision constraints for the optimising mapper: capsule-capsule clearances.

Every pair of capsules on different digits (minus the pinch contact) must keep
``dist(segment_a, segment_b) >= r_a + r_b + margin``; SLSQP gets ``r_a + r_b + margin - dist``
as inequality constraints. The gradient follows from the closest points (envelope theorem:
the closest-point parameters s, t are held) and the world-frame joint Jacobian, one matmul
for all pairs.

Per frame a broad phase (the exact clearance at the warm start, below ``broad_phase_m``)
keeps the pairs that can come near as constraints; every pair is still evaluated with them
(same cost: a handful of numpy calls either way), so the answer's check for left-out pairs
that it runs into needs no further kinematics.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.mapping.hand import kernels
from common.mapping.hand.config import CollisionConfig
from common.mapping.hand.errors import MappingConfigError
from common.mapping.hand.kinematics import PointSpec
from common.mapping.hand.kinematics import clip_ufunc as _clip

# Rows of M = L @ [p1, q1, p2, q2]: d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2.
_L = np.array([[-1.0, 1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 1.0], [1.0, 0.0, -1.0, 0.0]])
_TINY = 1e-12


def capsule_points(cfg: CollisionConfig) -> list[PointSpec]:
    """The robot points the capsules need (both ends of each segment)."""
    pts = []
    for c in cfg.capsules:
        pts.append(PointSpec(f"cap_{c.name}_a", c.a.frame, c.a.offset_m))
        pts.append(PointSpec(f"cap_{c.name}_b", c.b.frame, c.b.offset_m))
    return pts


def segment_distances(P: np.ndarray) -> tuple[np.ndarray, ...]:
    """Closest points of segment pairs; ``P`` is (4, n, 3) = p1, q1, p2, q2 [m].

    Returns (dist, diff, s, t, c1): the distance (n,), c1 - c2 (n, 3), the parameters of the
    closest points c1 = p1 + s (q1 - p1), c2 = p2 + t (q2 - p2), and c1 (n, 3). Ericson's
    algorithm, every
    pair at once: s of the unconstrained solution, clamped; t best for it, clamped; s best
    for that t, clamped (exact for convex segments; a parallel pair takes s = 0 first).
    """
    M = (_L @ P.reshape(4, -1)).reshape(3, -1, 3)  # d1, d2, r
    G = np.einsum("ank,bnk->abn", M, M)
    a, b, c, e, f = G[0, 0], G[0, 1], G[0, 2], G[1, 1], G[1, 2]
    inv_a = 1.0 / np.maximum(a, _TINY)
    inv_e = 1.0 / np.maximum(e, _TINY)
    s = b * f
    s -= c * e
    s /= np.maximum(a * e - b * b, _TINY)
    _clip(s, 0.0, 1.0, out=s)
    t = b * s
    t += f
    t *= inv_e
    _clip(t, 0.0, 1.0, out=t)
    np.multiply(b, t, out=s)
    s -= c
    s *= inv_a
    _clip(s, 0.0, 1.0, out=s)
    c1 = P[0] + s[:, None] * M[0]
    diff = c1 - P[2]
    diff -= t[:, None] * M[1]
    dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    return dist, diff, s, t, c1


class CapsuleCollision:
    """The clearance constraints over a hand's capsules; points indexed into the mapper's
    point list.

    One ``evaluate`` per FK computes every pair's value and Jacobian at once (the pair set is
    small: the overhead of a numpy call, not its size, is the cost); ``begin_frame`` picks the
    frame's constraints from those values, ``active`` copies them out for SLSQP, and the
    stored values at a solution answer the check for left-out pairs without another FK.
    """

    def __init__(self, cfg: CollisionConfig, point_index: Sequence[int],
                 support_mask: np.ndarray, pinch_fingers: Sequence[str]) -> None:
        """Args:
            cfg: the mapping file's [collision] section.
            point_index: for each point of ``capsule_points(cfg)``, its row in the mapper's
                point positions.
            support_mask: (K, nv), 1 where velocity column j moves point k
                (``HandKinematics.support_mask``).
            pinch_fingers: the finger of each S1 vector, in S1 order (for the pinch mask).

        Raises:
            MappingConfigError: a pinch capsule that is not a capsule.
        """
        caps = cfg.capsules
        names = [c.name for c in caps]
        for digit, name in cfg.pinch_capsules.items():
            if name not in names:
                raise MappingConfigError(
                    f"collision.pinch_capsules.{digit}: unknown capsule {name!r}; capsules: "
                    f"{names}")
        idx = np.asarray(point_index, dtype=int).reshape(len(caps), 2)
        self.capsule_point_rows = idx
        self._broad_m = cfg.broad_phase_m
        pa, pb = [], []
        for i in range(len(caps)):
            for j in range(i + 1, len(caps)):
                ci, cj = caps[i], caps[j]
                if ci.digit == cj.digit:
                    continue
                if (ci.only_with is None or cj.name in ci.only_with) and (
                        cj.only_with is None or ci.name in cj.only_with):
                    pa.append(i)
                    pb.append(j)
        self.pair_names = [(names[i], names[j]) for i, j in zip(pa, pb, strict=True)]
        pa, pb = np.asarray(pa, dtype=int), np.asarray(pb, dtype=int)
        n = self.n_pairs = len(pa)
        radius = np.array([c.radius_m for c in caps])
        self._touch_m = radius[pa] + radius[pb]  # centre-line distance at which they touch
        self._safe_m = self._touch_m + cfg.margin_m
        # Point rows of p1, q1, p2, q2 of every pair, flat: one take reads all of them.
        self._ends_flat = np.stack([idx[pa, 0], idx[pa, 1], idx[pb, 0], idx[pb, 1]]).ravel()
        # Pinch mask: S1 vector k (thumb -> finger) lets the thumb's pinch capsule touch the
        # finger's while it is projected.
        thumb = cfg.pinch_capsules.get("thumb")
        self._pinch_pair = np.full(len(pinch_fingers), -1, dtype=int)
        for k, finger in enumerate(pinch_fingers):
            other = cfg.pinch_capsules.get(finger)
            if thumb is None or other is None:
                continue
            pair = {names.index(thumb), names.index(other)}
            for p in range(self.n_pairs):
                if {pa[p], pb[p]} == pair:
                    self._pinch_pair[k] = p
        # A capsule is rigid on one link: the joints that move both its ends (the mapper
        # checks that no other joint moves either end). d dist / dq_j then is the line
        # (u, c1 x u) through the closest points against the joint twist, on the joints of a
        # minus those of b: +1 / -1 in this sign mask (value = -dist, so negated).
        support = np.asarray(support_mask, dtype=float)
        self.capsule_support = support[idx[:, 0]] * support[idx[:, 1]]
        self._jac_sign = self.capsule_support[pb] - self.capsule_support[pa]
        nv = support.shape[1]
        self._allowed = np.ones(n, dtype=bool)
        self._active_mask = np.zeros(n, dtype=bool)
        # Every pair's value and Jacobian at the last ``evaluate`` (preallocated).
        self.value = np.zeros(n)
        self.jac_q = np.zeros((n, nv))
        self._ends = self._ends_flat.reshape(4, n)
        self._no_jacobian = np.zeros((6, nv), order="F")  # placeholder J (value only)
        self.evaluations = 0  # calls of ``evaluate``: tells a caller its values are current
        # Active set of the current frame (set by ``begin_frame``).
        self.n_active = 0
        self.active = np.zeros(0, dtype=int)

    def evaluate(self, P: np.ndarray, J_world: np.ndarray | None = None) -> None:
        """Every pair's constraint value ``r_a + r_b + margin - dist`` [m] at positions P
        into ``value`` and, given the world-frame joint Jacobian of that FK (Pinocchio's
        ``data.J``, (6, nv): rows 0-2 linear, 3-5 angular), its gradient over q into
        ``jac_q``.

        The gradient holds the closest-point parameters (envelope theorem): moving joint j
        changes c1 - c2 by (v_j + w_j x c1) - (v_j + w_j x c2) on the joints that move one
        capsule and not the other, so d dist / dq_j = u . v_j + (c1 x u) . w_j, signed,
        where u = (c1 - c2) / dist (c2 x u = c1 x u: one line per pair against J's rows, in
        the kernel).
        """
        self.evaluations += 1
        # Compiled: segment_distances (the reference) per pair, then the line against J.
        with_jacobian = J_world is not None
        kernels.capsule_clearances(P, self._ends, self._safe_m, self._jac_sign,
                                   J_world if with_jacobian else self._no_jacobian,
                                   with_jacobian, self.value, self.jac_q)

    def begin_frame(self, pinching: np.ndarray) -> int:
        """Pick this frame's constraints: the pairs whose clearance at the last ``evaluate``
        (the warm start) is below ``broad_phase_m``.

        ``pinching``: per S1 vector, True where the thumb may touch that finger (the pinch).
        Returns the number of active pairs (constraints this frame).
        """
        near = self._active_mask
        kernels.select_near_pairs(self.value, self._broad_m, self._pinch_pair,
                                  np.asarray(pinching, dtype=np.bool_), self._allowed, near)
        return self._set_active(near)

    def take_active(self, value: np.ndarray, jac_q: np.ndarray) -> float:
        """The active pairs' values (n_active,) [m] and Jacobians (n_active, nv) of the last
        ``evaluate`` into ``value``, ``jac_q``; returns the largest value (> 0: a pair closer
        than its clearance) [m], -inf with none active."""
        if not self.n_active:
            return -np.inf
        self.value.take(self.active, out=value)  # ndarray methods: no np.* wrapper call
        self.jac_q.take(self.active, axis=0, out=jac_q)
        return float(value.max())

    def extend(self, value: np.ndarray) -> int:
        """Activate the allowed pairs that intrude into their clearance with the values
        ``value`` (every pair, at a solution) but were left out (the solver moved further
        than the selection foresaw); returns how many."""
        new = self._allowed & ~self._active_mask & (value > 0.0)
        n_new = int(new.sum())
        if n_new:
            self._active_mask |= new
            self._set_active(self._active_mask)
        return n_new

    def _set_active(self, mask: np.ndarray) -> int:
        self.active = np.flatnonzero(mask)
        self.n_active = len(self.active)
        return self.n_active

    def min_clearance_m(self, P: np.ndarray) -> np.ndarray:
        """Signed clearance dist - r_a - r_b of every pair at positions P (checks)."""
        X = P[self._ends_flat].reshape(4, self.n_pairs, 3)
        dist = segment_distances(X)[0]
        return dist - self._touch_m
