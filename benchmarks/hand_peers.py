"""The benchmark's peers in DexPilot mode: dexi-rs (Rust) and dex-retargeting (Python + torch).

Both read a URDF of the same hand, get the same human keypoints (rotated into the robot
frame, scaled by the same alpha through their ``scaling_factor``), and hand back joint
vectors that are re-ordered into the mapper's joint order, so the same metrics score them.
Their low-pass filters are switched off: jitter is then the optimiser's own, as is ours.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from common.mapping.hand.config import HandMappingConfig

# DexPilot's human indices: finger i (1-based) of the robot's tip list -> keypoint 4 i.
_TIP_KEYPOINTS = {"thumb": 4, "index": 8, "middle": 12, "ring": 16, "little": 20}


class PeerError(RuntimeError):
    """A peer could not be set up or run (the message says why)."""


def _link_name(cfg: HandMappingConfig, frame: str) -> str:
    return frame  # mapping frames of URDF hands and the CASIA sites are URDF link names


class DexPilotPeer:
    """One DexPilot retargeter of a peer library over the mapping's hand."""

    def __init__(self, library: str, cfg: HandMappingConfig, urdf_path: Path,
                 target_joints: list[str], fixed_joints: list[str], out_joints: list[str]) -> None:
        fingers = list(cfg.fingertips)
        for f in fingers:
            if cfg.fingertips[f].keypoint != _TIP_KEYPOINTS[f]:
                raise PeerError(f"fingertip {f} is not at its MANO tip keypoint")
        kwargs = dict(
            type="DexPilot" if library == "dexi" else "dexpilot",
            urdf_path=str(urdf_path),
            wrist_link_name=_link_name(cfg, cfg.wrist.frame),
            finger_tip_link_names=[_link_name(cfg, cfg.fingertips[f].frame) for f in fingers],
            target_joint_names=target_joints,
            scaling_factor=cfg.weights.alpha,
            project_dist=cfg.weights.s1.enter_m,
            escape_dist=cfg.weights.s1.exit_m,
            low_pass_alpha=-1.0,
        )
        # DexPilot's vectors, in its order: tip j -> tip i (i < j), then wrist -> tip i.
        n = len(fingers)
        kp = [cfg.wrist.keypoint] + [_TIP_KEYPOINTS[f] for f in fingers]
        origin, task = [], []
        for i in range(1, n):
            for j in range(i + 1, n + 1):
                origin.append(kp[j])
                task.append(kp[i])
        for i in range(1, n + 1):
            origin.append(kp[0])
            task.append(kp[i])
        self._origin = np.asarray(origin)
        self._task = np.asarray(task)
        self._R = cfg.human_to_robot_rotation
        self.library = library
        if library == "dexi":
            import dexi_rs

            kwargs["type"] = "dexpilot"
            self._retargeter = dexi_rs.RetargetingConfig(**kwargs).build()
            names = list(self._retargeter.joint_names)
        elif library == "dexret":
            from dex_retargeting.retargeting_config import RetargetingConfig

            self._retargeter = RetargetingConfig(**kwargs).build()
            names = list(self._retargeter.optimizer.robot.dof_joint_names)
        else:
            raise PeerError(f"unknown peer {library!r}")
        missing = [j for j in out_joints if j not in names]
        if missing:
            raise PeerError(f"peer model lacks joints {missing}")
        self._out_index = np.array([names.index(j) for j in out_joints])
        self._fixed = np.zeros(len(fixed_joints))

    def ref_value(self, keypoints_m: np.ndarray) -> np.ndarray:
        """DexPilot input: the vectors between keypoints, in the robot frame [m]."""
        return (keypoints_m[self._task] - keypoints_m[self._origin]) @ self._R.T

    def map(self, keypoints_m: np.ndarray) -> tuple[np.ndarray, float]:
        """Robot joints (mapper order) and the solve wall time [s] of one frame."""
        ref = self.ref_value(keypoints_m)
        t0 = time.perf_counter()
        if self.library == "dexi":
            q = self._retargeter.retarget(ref.ravel().tolist(), self._fixed.tolist())
        else:
            q = self._retargeter.retarget(ref, self._fixed)
        dt = time.perf_counter() - t0
        return np.asarray(q, dtype=float)[self._out_index], dt
