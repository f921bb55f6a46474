"""A robot hand as the mappers see it: the Pinocchio model of a mapping file, and its joint map."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from common.mapping.hand.config import HandMappingConfig, resolve_path
from common.mapping.hand.errors import MappingConfigError
from common.mapping.hand.kinematics import Coupling, HandKinematics, PointSpec


def _base_dir(cfg: HandMappingConfig) -> Path | None:
    return Path(cfg.source_path).parent if cfg.source_path else None


def load_robot_model(cfg: HandMappingConfig) -> tuple[pin.Model, list[Coupling]]:
    """The full Pinocchio model of the mapping's robot, and its joint couplings.

    Built-in hands bring their own couplings (CASIA: DIP = ratio * PIP, the ratio from
    ``common.models``); a mapping file may add more (URDF mimic joints).
    """
    couplings = [Coupling(c.joint, c.master, c.ratio, c.offset_rad) for c in cfg.robot.coupling]
    if cfg.robot.builtin == "casia":
        from common import models

        model = models.load_hand_pinocchio()
        if not cfg.robot.coupling:
            couplings = [
                Coupling(f"{f}_dip", f"{f}_pip", float(models.DIP_PIP_COUPLING))
                for f in ("index", "middle", "ring", "little")
            ]
        return model, couplings
    path = resolve_path(cfg.robot.urdf, _base_dir(cfg))
    try:
        model = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError with a C++ message
        raise MappingConfigError(f"robot.urdf: Pinocchio cannot load {path}: {exc}") from exc
    return model, couplings


@dataclass(frozen=True)
class JointMap:
    """Arrays of the mapping's joint correspondences (reduced-model q indices)."""

    q_index: np.ndarray  # robot q index of each entry
    human_index: np.ndarray  # index into the 20 human joints
    scale: np.ndarray
    offset_rad: np.ndarray
    finger: list[str]
    in_term: np.ndarray  # bool: part of the eq 1 joint-similarity term

    def robot_from_human(self, human_q_rad: np.ndarray) -> np.ndarray:
        """Robot joint values of every entry for 20 human joint angles [rad]."""
        return self.scale * human_q_rad[self.human_index] + self.offset_rad


def build_joint_map(cfg: HandMappingConfig, kin: HandKinematics) -> JointMap:
    """Check the joint correspondences against the robot and turn them into arrays."""
    valid = kin.joint_names
    q_index = []
    seen = set()
    for i, j in enumerate(cfg.joints):
        if j.robot not in valid:
            raise MappingConfigError(
                f"joints[{i}].robot: unknown or locked joint {j.robot!r}; valid joints: {valid}"
            )
        if j.robot in seen:
            raise MappingConfigError(f"joints[{i}].robot: {j.robot!r} is mapped twice")
        seen.add(j.robot)
        q_index.append(kin.model.joints[kin.model.getJointId(j.robot)].idx_q)
    return JointMap(
        q_index=np.asarray(q_index, dtype=int),
        human_index=np.asarray([j.human_index for j in cfg.joints], dtype=int),
        scale=np.asarray([j.scale for j in cfg.joints], dtype=float),
        offset_rad=np.asarray([j.offset_rad for j in cfg.joints], dtype=float),
        finger=[j.finger for j in cfg.joints],
        in_term=np.asarray([j.in_joint_term for j in cfg.joints], dtype=bool),
    )


def build_kinematics(cfg: HandMappingConfig, points: list[PointSpec],
                     model: pin.Model | None = None,
                     couplings: list[Coupling] | None = None) -> HandKinematics:
    """HandKinematics of the mapping's robot over ``points`` (wrist joints locked)."""
    if model is None:
        model, couplings = load_robot_model(cfg)
    return HandKinematics(model, points, locked_joints_rad=cfg.robot.locked_joints_rad,
                          couplings=couplings or [])
