"""Baseline: direct joint mapping, robot joint = scale * human joint + offset (no optimisation)."""

from __future__ import annotations

import time

import numpy as np

from common.mapping.hand.config import HandMappingConfig
from common.mapping.hand.mapper import HandMapper, MapResult, register_mode
from common.mapping.hand.robot import build_joint_map, build_kinematics
from common.mapping.hand.vectors import build_vector_group


@register_mode
class DirectJointMapper(HandMapper):
    """Corresponding joints copied (scaled, offset), coupled joints follow, limits clamp.

    Robot joints without a correspondence stay at 0 (clamped into their limits).
    """

    mode = "direct_joint"

    @classmethod
    def from_config(cls, cfg: HandMappingConfig) -> DirectJointMapper:
        kin = build_kinematics(cfg, build_vector_group(cfg).points)
        return cls(cfg, kin, build_joint_map(cfg, kin))

    def __init__(self, cfg, kin, joint_map) -> None:
        super().__init__(cfg, kin, joint_map)
        # Free joints take their value from the map; coupled joints go through q = B u + c.
        free_of_q = {int(iq): i for i, iq in enumerate(kin.free_from_q(np.arange(kin.nq)))}
        self._entries = np.array(
            [e for e, iq in enumerate(joint_map.q_index) if int(iq) in free_of_q], dtype=int)
        self._u_index = np.array([free_of_q[int(joint_map.q_index[e])] for e in self._entries],
                                 dtype=int)
        self._u = np.zeros(kin.nu)

    def _map(self, keypoints_m: np.ndarray, human_q_rad: np.ndarray) -> MapResult:
        t0 = time.perf_counter()
        u = self._u
        u[:] = 0.0
        u[self._u_index] = self.joint_map.robot_from_human(human_q_rad)[self._entries]
        q = self.kin.expand(self.kin.clamp_free(u)).copy()
        return MapResult(q, True, time.perf_counter() - t0, 0)
