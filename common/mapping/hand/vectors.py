"""The vector group of eq 1 (Fig 2b) and its distance-dependent targets and weights (eq 2-4).

Sets: S1 thumb tip -> each fingertip, S2 fingertip -> fingertip among the four fingers,
S3 neighbouring joints whose collision must be avoided, W wrist -> each fingertip (always
the ``d > eps`` branch). Every vector joins two robot points and the matching two human
keypoints; all per-frame work is vectorised over the vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.mapping.hand import kernels
from common.mapping.hand.config import FINGERS, HandMappingConfig, PointConfig
from common.mapping.hand.kinematics import PointSpec

S1, S2, S3, W = 0, 1, 2, 3
SET_NAMES = ("S1", "S2", "S3", "W")


@dataclass(frozen=True)
class VectorGroup:
    """Robot points and the vectors between them, with the matching human keypoints."""

    points: list[PointSpec]
    tip_point: dict[str, int]  # finger -> point index
    origin: np.ndarray  # (n,) point index where each vector starts
    task: np.ndarray  # (n,) point index where it ends
    human_origin: np.ndarray  # (n,) keypoint index
    human_task: np.ndarray  # (n,) keypoint index
    kind: np.ndarray  # (n,) S1/S2/S3/W
    finger: list[str | None]  # the S1 vector's finger (joint term), else None
    incidence: np.ndarray  # (n, K): +1 at task, -1 at origin, so V = incidence @ P

    @property
    def n(self) -> int:
        return len(self.kind)


def build_vector_group(cfg: HandMappingConfig, sets: tuple[int, ...] = (S1, S2, S3, W)
                       ) -> VectorGroup:
    """The vectors of a mapping file; ``sets`` picks which of S1/S2/S3/W to include."""
    points: list[PointSpec] = []
    keypoint_of: list[int] = []
    index_of: dict[tuple, int] = {}

    def point(name: str, pc: PointConfig) -> int:
        key = (pc.frame, pc.offset_m)
        if key not in index_of:
            index_of[key] = len(points)
            points.append(PointSpec(name, pc.frame, pc.offset_m))
            keypoint_of.append(pc.keypoint)
        return index_of[key]

    wrist = point("wrist", cfg.wrist)
    tips = {f: point(f"{f}_tip", pc) for f, pc in cfg.fingertips.items()}
    fingers = [f for f in FINGERS if f in tips and f != "thumb"]
    vecs: list[tuple[int, int, int, str | None]] = []
    if S1 in sets:
        vecs += [(tips["thumb"], tips[f], S1, f) for f in fingers]
    if S2 in sets:
        vecs += [(tips[a], tips[b], S2, None)
                 for i, a in enumerate(fingers) for b in fingers[i + 1:]]
    if S3 in sets:
        for j, (pa, pb) in enumerate(cfg.s3):
            vecs.append((point(f"s3_{j}_a", pa), point(f"s3_{j}_b", pb), S3, None))
    if W in sets:
        vecs += [(wrist, tips[f], W, None) for f in tips]
    origin = np.array([v[0] for v in vecs], dtype=int)
    task = np.array([v[1] for v in vecs], dtype=int)
    incidence = np.zeros((len(vecs), len(points)))
    incidence[np.arange(len(vecs)), task] += 1.0
    incidence[np.arange(len(vecs)), origin] -= 1.0
    kp = np.asarray(keypoint_of, dtype=int)
    return VectorGroup(
        points=points,
        tip_point=tips,
        origin=origin,
        task=task,
        human_origin=kp[origin],
        human_task=kp[task],
        kind=np.array([v[2] for v in vecs], dtype=int),
        finger=[v[3] for v in vecs],
        incidence=incidence,
    )


class VectorTargets:
    """Per-frame targets s(d) v_hat, weights w1(d), w2(d), with hysteresis on the projection."""

    def __init__(self, group: VectorGroup, cfg: HandMappingConfig) -> None:
        w = cfg.weights
        self.group = group
        kind = group.kind
        self.alpha = w.alpha
        self.R_robot_human = np.ascontiguousarray(cfg.human_to_robot_rotation, dtype=np.float64)
        self.eta_m = np.choose(kind, [w.eta1_m, w.eta2_m, w.eta3_m, 0.0])
        mu_wrist = w.mu4 if w.mu_wrist is None else w.mu_wrist
        self.mu_projected = np.choose(kind, [w.mu1, w.mu2, w.mu3, mu_wrist])
        self.mu_far = np.where(kind == W, mu_wrist, w.mu4)
        inf = np.inf
        self.enter_m = np.choose(kind, [w.s1.enter_m, w.s2.enter_m, w.s3.enter_m, -inf])
        self.exit_m = np.choose(kind, [w.s1.exit_m, w.s2.exit_m, w.s3.exit_m, -inf])
        self.is_s1 = kind == S1
        self.lambdas = (w.lambda1, w.lambda2, w.lambda3)
        self.eps1_m, self.eps2_m = w.eps1_m, w.eps2_m
        # searchsorted(edges, d) (side left) counts the edges below d: 0, 1 or 2.
        self._eps_edges = np.array([min(w.eps1_m, w.eps2_m), w.eps2_m])  # as the if-chain
        self._lambda_by_band = np.array([w.lambda3, w.lambda2, w.lambda1])
        self._s1_index = np.flatnonzero(self.is_s1)
        self.rotate = not np.allclose(self.R_robot_human, np.eye(3))
        self.projected = np.zeros(group.n, dtype=bool)
        # Outputs, preallocated.
        self.target_m = np.zeros((group.n, 3))
        self.w1 = np.zeros(group.n)
        self.human_dist_m = np.zeros(group.n)
        self.w2_s1 = np.zeros(int(self.is_s1.sum()))

    def reset(self) -> None:
        self.projected[:] = False

    def update(self, keypoints_m: np.ndarray) -> None:
        """Targets for one frame of 21 human keypoints (wrist frame) [m]."""
        # Hysteresis: enter below enter_m, leave only above exit_m, so a pinch holds.
        # eq 4: lambda1 beyond eps2, lambda2 beyond eps1, else lambda3 (one lookup).
        g = self.group
        kernels.vector_targets(
            np.ascontiguousarray(keypoints_m, dtype=np.float64), g.human_task,
            g.human_origin, self.R_robot_human, self.rotate, self.enter_m, self.exit_m,
            self.eta_m, self.alpha, self.mu_projected, self.mu_far, self._s1_index,
            self._eps_edges, self._lambda_by_band, self.projected, self.target_m, self.w1,
            self.human_dist_m, self.w2_s1)
