"""Quality metrics of a mapped motion: fingertip error, pinch gap, self-collisions,
joint similarity, jitter. Any joint trajectory of the robot can be scored (ours or a peer's).
"""

from __future__ import annotations

import numpy as np

from common.mapping.hand.config import HandMappingConfig
from common.mapping.hand.motion_set import MotionSet
from common.mapping.hand.robot import build_joint_map, build_kinematics
from common.mapping.hand.self_collision import collision_checker_for
from common.mapping.hand.vectors import W, build_vector_group


class QualityEvaluator:
    """Scores robot joint trajectories (``joint_names`` order) against one motion set."""

    def __init__(self, cfg: HandMappingConfig, motion: MotionSet,
                 with_collisions: bool = True) -> None:
        self.cfg = cfg
        self.motion = motion
        group = build_vector_group(cfg, (W,))
        self.kin = build_kinematics(cfg, group.points)
        self.joint_names = self.kin.joint_names
        self.joint_map = build_joint_map(cfg, self.kin)
        self._tips = group.tip_point
        self._wrist = int(group.origin[0])
        self._fingers = list(cfg.fingertips)
        R = cfg.human_to_robot_rotation
        kp = motion.keypoints_m
        # Human wrist -> tip vectors in the robot frame, scaled by alpha (eq 2, d > eps).
        tips_kp = np.array([cfg.fingertips[f].keypoint for f in self._fingers])
        self._target_m = cfg.weights.alpha * (kp[:, tips_kp] - kp[:, [cfg.wrist.keypoint]]) @ R.T
        jm = self.joint_map
        self._term = np.flatnonzero(jm.in_term)
        self._joint_target = np.stack([jm.robot_from_human(q)[self._term]
                                       for q in motion.q20_rad])
        self.collisions = collision_checker_for(cfg, self.joint_names) if with_collisions else None
        # Fingers the human thumb pinches in each frame (tips within the S1 projection
        # distance): there thumb-finger contact is the pinch itself.
        enter = cfg.weights.s1.enter_m
        others = [f for f in self._fingers if f != "thumb"]
        tkp = cfg.fingertips["thumb"].keypoint
        self._pinching = [
            tuple(f for f in others
                  if np.linalg.norm(k[tkp] - k[cfg.fingertips[f].keypoint]) < enter)
            for k in kp]

    def evaluate(self, q_rad: np.ndarray) -> dict[str, float | int | None]:
        """Metrics of a trajectory ``q_rad`` (N, n_joints) [rad], one row per motion frame.

        Keys (units in the name): tip_err_mm_mean / _p95 (robot wrist->tip vs alpha x human),
        pinch_gap_mm_max / _mean (thumb pad to the pinched finger's pad on pinch hold frames),
        self_collision_frames / _contacts (see ``self_collision``), pad_contact_frames (thumb
        touching a finger the human pinches), joint_err_rad_mean (the eq 1
        joint-term joints vs their human targets), power_joint_err_rad_mean (on power-grasp
        hold frames), jitter_rad_mean (mean |q[t+1] - 2 q[t] + q[t-1]|), step_rad_max.
        """
        q = np.asarray(q_rad, dtype=float)
        ms = self.motion
        if q.shape != (len(ms), len(self.joint_names)):
            raise ValueError(f"q_rad must be ({len(ms)}, {len(self.joint_names)}), got {q.shape}")
        pos = np.stack([self.kin.positions(qi) for qi in q])  # (N, K, 3)
        tip_idx = [self._tips[f] for f in self._fingers]
        vec = pos[:, tip_idx] - pos[:, [self._wrist]]
        tip_err = np.linalg.norm(vec - self._target_m, axis=-1) * 1e3
        out: dict[str, float | int | None] = {
            "tip_err_mm_mean": float(tip_err.mean()),
            "tip_err_mm_p95": float(np.percentile(tip_err, 95)),
        }
        gaps = []
        for t, finger in enumerate(ms.pinch_finger):
            if finger is not None and finger in self._tips:
                thumb, other = pos[t, self._tips["thumb"]], pos[t, self._tips[finger]]
                gaps.append(np.linalg.norm(thumb - other))
        gaps_mm = np.asarray(gaps) * 1e3
        out["pinch_gap_mm_max"] = float(gaps_mm.max()) if len(gaps) else None
        out["pinch_gap_mm_mean"] = float(gaps_mm.mean()) if len(gaps) else None
        if self.collisions is not None:
            counts = [self.collisions.count(qi, p) for qi, p in zip(q, self._pinching,
                                                                     strict=True)]
            out["self_collision_frames"] = int(sum(c.self_collisions > 0 for c in counts))
            out["self_collision_contacts"] = int(sum(c.self_collisions for c in counts))
            out["pad_contact_frames"] = int(sum(c.pad_contacts > 0 for c in counts))
        else:
            out["self_collision_frames"] = None
            out["self_collision_contacts"] = None
            out["pad_contact_frames"] = None
        jerr = np.abs(q[:, self.joint_map.q_index[self._term]] - self._joint_target)
        out["joint_err_rad_mean"] = float(jerr.mean()) if jerr.size else None
        out["power_joint_err_rad_mean"] = (
            float(jerr[ms.power].mean()) if jerr.size and ms.power.any() else None)
        d2 = np.linalg.norm(q[2:] - 2.0 * q[1:-1] + q[:-2], axis=1)
        out["jitter_rad_mean"] = float(d2.mean())
        out["step_rad_max"] = float(np.abs(np.diff(q, axis=0)).max())
        return out
