"""Self-collision avoidance for the optimising mapper: a one-sided capsule-capsule penalty.

Every pair of capsules on different digits costs ``weight * h^2`` with
``h = max(0, r_a + r_b + margin - dist(segment_a, segment_b))``: zero while the links keep
their clearance, growing smoothly (C1) as they close in, so SLSQP sees one smooth cost. The
gradient over the segment end points follows from the closest points (envelope theorem: the
closest-point parameters s, t are held), and reaches the joints through the same point-force
path as the vector terms (``HandKinematics.force_grad_to_q``).

Per frame a broad phase (bounding spheres at the warm start) keeps only the pairs that can
come near; a frame with none costs one comparison per evaluation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.mapping.hand.config import CollisionConfig
from common.mapping.hand.errors import MappingConfigError
from common.mapping.hand.kinematics import PointSpec

# Rows of M = L @ [p1, q1, p2, q2]: d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2.
_L = np.array([[-1.0, 1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 1.0], [1.0, 0.0, -1.0, 0.0]])
_TINY = 1e-12
_YZX, _ZXY = np.array([1, 2, 0]), np.array([2, 0, 1])  # (p x f) = p_yzx f_zxy - p_zxy f_yzx


def _clip01(x: np.ndarray) -> np.ndarray:
    """x clipped to [0, 1] in place (two ufunc calls; np.clip's wrapper costs more)."""
    np.maximum(x, 0.0, out=x)
    return np.minimum(x, 1.0, out=x)


def capsule_points(cfg: CollisionConfig) -> list[PointSpec]:
    """The robot points the capsules need (both ends of each segment)."""
    pts = []
    for c in cfg.capsules:
        pts.append(PointSpec(f"cap_{c.name}_a", c.a.frame, c.a.offset_m))
        pts.append(PointSpec(f"cap_{c.name}_b", c.b.frame, c.b.offset_m))
    return pts


def segment_distances(P: np.ndarray) -> tuple[np.ndarray, ...]:
    """Closest points of segment pairs; ``P`` is (4, n, 3) = p1, q1, p2, q2 [m].

    Returns (dist, diff, s, t): the distance (n,), c1 - c2 (n, 3), and the parameters of the
    closest points c1 = p1 + s (q1 - p1), c2 = p2 + t (q2 - p2). Two alternating clamped
    minimisations after the unconstrained solution (Ericson's algorithm plus one refinement
    of t), every pair at once.
    """
    M = (_L @ P.reshape(4, -1)).reshape(3, -1, 3)  # d1, d2, r
    G = np.einsum("ank,bnk->abn", M, M)
    a, b, c, e, f = G[0, 0], G[0, 1], G[0, 2], G[1, 1], G[1, 2]
    np.maximum(a, _TINY, out=a)
    np.maximum(e, _TINY, out=e)
    s = b * f
    s -= c * e
    s /= np.maximum(a * e - b * b, _TINY)
    _clip01(s)
    t = _clip01((b * s + f) / e)
    s = _clip01((b * t - c) / a)
    t = _clip01((b * s + f) / e)
    diff = M[2] + s[:, None] * M[0] - t[:, None] * M[1]
    dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    return dist, diff, s, t


class CapsuleCollision:
    """The collision term over a hand's capsules; points indexed into the mapper's point list."""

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
        self.n_pairs = len(pa)
        radius = np.array([c.radius_m for c in caps])
        self._safe_m = radius[pa] + radius[pb] + cfg.margin_m
        self._radius = radius
        self._cap_a, self._cap_b = idx[:, 0], idx[:, 1]
        self._pa, self._pb = pa, pb
        # (4, n_pairs) point rows of p1, q1, p2, q2.
        self._ends_all = np.stack([idx[pa, 0], idx[pa, 1], idx[pb, 0], idx[pb, 1]])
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
        self._support = np.asarray(support_mask, dtype=float)
        self._K = self._support.shape[0]
        self._allowed = np.ones(self.n_pairs, dtype=bool)
        self._active_mask = np.zeros(self.n_pairs, dtype=bool)
        # Active set of the current frame (set by ``begin_frame``).
        self.n_active = 0
        self._ends = np.zeros(0, dtype=int)
        self._safe = np.zeros(0)

    def begin_frame(self, P: np.ndarray, pinching: np.ndarray) -> int:
        """Pick the pairs that can come near this frame: clearance below ``broad_phase_m``
        at positions P (the warm start).

        ``pinching``: per S1 vector, True where the thumb may touch that finger (the pinch).
        Returns the number of active pairs (constraints this frame).
        """
        allowed = self._allowed
        allowed[:] = True
        pinch = self._pinch_pair[pinching]
        allowed[pinch[pinch >= 0]] = False
        near = allowed & (self._clearance(P) < self._broad_m)
        self._active_mask = near
        return self._set_active(near)

    def extend(self, P: np.ndarray) -> int:
        """Activate the allowed pairs that intrude into their clearance at P (a solution) but
        were left out (the solver moved further than the selection foresaw); returns how
        many."""
        new = self._allowed & ~self._active_mask & (self._clearance(P) < 0.0)
        n_new = int(new.sum())
        if n_new:
            self._active_mask |= new
            self._set_active(self._active_mask)
        return n_new

    def _clearance(self, P: np.ndarray) -> np.ndarray:
        X = P[self._ends_all.ravel()].reshape(4, self.n_pairs, 3)
        return segment_distances(X)[0] - self._safe_m

    def _set_active(self, mask: np.ndarray) -> int:
        act = np.flatnonzero(mask)
        self.n_active = len(act)
        self.active = act
        self._ends = self._ends_all[:, act].ravel()
        self._safe = self._safe_m[act]
        self._w4 = np.zeros((4, self.n_active))
        self._mask_ends = self._support[self._ends]
        return self.n_active

    def constraints(self, P: np.ndarray, J_world: np.ndarray, value: np.ndarray,
                    jac_q: np.ndarray) -> float:
        """SLSQP inequality constraints ``r_a + r_b + margin - dist <= 0`` of the active pairs.

        Args:
            P: point positions (K, 3) [m].
            J_world: the world-frame joint Jacobian of that FK (6, nv): rows 0-2 linear,
                3-5 angular (Pinocchio's ``data.J``).
            value: out, (n_active,) [m]; jac_q: out, (n_active, nv), d value / d q.

        Returns:
            the largest value (> 0: a pair closer than its clearance) [m].
        """
        n = self.n_active
        X = P[self._ends].reshape(4, n, 3)
        dist, diff, s, t = segment_distances(X)
        np.subtract(self._safe, dist, out=value)
        w4 = self._w4
        np.subtract(1.0, s, out=w4[0])
        w4[1] = s
        np.subtract(t, 1.0, out=w4[2])
        np.negative(t, out=w4[3])
        # d dist / dq with s, t held (envelope theorem): c1 - c2 = sum_k w4_k X_k, so end
        # point k carries the "force" f_k = w4_k * unit, and (virtual work, as for the vector
        # terms) dist_q_j = sum_k M_kj (f_k . v_j + (p_k x f_k) . w_j).
        w4 /= np.maximum(dist, _TINY)
        f = (w4[:, :, None] * diff[None]).reshape(4 * n, 3)
        p = X.reshape(4 * n, 3)
        pf = p[:, _YZX] * f[:, _ZXY]
        pf -= p[:, _ZXY] * f[:, _YZX]
        A = f @ J_world[:3]
        A += pf @ J_world[3:]
        A *= self._mask_ends
        np.negative(A.reshape(4, n, -1).sum(axis=0), out=jac_q)
        return float(value.max())

    def min_clearance_m(self, P: np.ndarray) -> np.ndarray:
        """Signed clearance dist - r_a - r_b of every allowed pair at positions P (checks)."""
        X = P[self._ends_all.ravel()].reshape(4, self.n_pairs, 3)
        dist = segment_distances(X)[0]
        return dist - self._radius[self._pa] - self._radius[self._pb]
