"""Robot models: CASIA-like hand + KUKA iiwa 14, one MJCF source for Pinocchio and MuJoCo.

Public API (stable; add, don't rename):
- names: `ARM_JOINT_NAMES` (7), `HAND_JOINT_NAMES` (25, docs/contracts.md order),
  `ROBOT_JOINT_NAMES` (32), `SLAVE_ARM_JOINT_NAMES` (9), `HAND_MAPPER_JOINT_NAMES` (23),
  `HAND_ACTUATOR_NAMES` (21), `ARM_ACTUATOR_NAMES` (7), `TIP_SITE_NAMES`, `HAND_SITE_NAMES`,
  `DIP_PIP_COUPLING`, `COUPLED_JOINTS` (dip -> pip);
- limits: `joint_limits_rad(names)`, `velocity_limits_rad_s(names)`;
- loaders: `load_robot_pinocchio()`, `load_hand_pinocchio()`, `load_robot_mujoco()`,
  `load_hand_mujoco()`, `load_scene_mujoco(objects=...)`;
- index maps (Pinocchio/MuJoCo order joints depth first, not in wire order):
  `pin_q_index`, `mj_qpos_index`, `mj_dof_index`, `mj_actuator_index`, `coupled_q`;
- files: `generate_assets()`, `export_hand_urdf(path)`, `ROBOT_MJCF`, `HAND_MJCF`, `HAND_URDF`,
  `HAND_FINGERS_URDF`.
"""

from common.models.robot import (
    ARM_ACTUATOR_NAMES,
    ARM_JOINT_NAMES,
    COUPLED_JOINTS,
    DIP_PIP_COUPLING,
    HAND_ACTUATOR_NAMES,
    HAND_FINGERS_URDF,
    HAND_JOINT_NAMES,
    HAND_MAPPER_JOINT_NAMES,
    HAND_MJCF,
    HAND_MOUNT_QUAT_FLANGE,
    HAND_SITE_NAMES,
    HAND_URDF,
    ROBOT_ACTUATOR_NAMES,
    ROBOT_JOINT_NAMES,
    ROBOT_MJCF,
    ROBOT_SITE_NAMES,
    SLAVE_ARM_JOINT_NAMES,
    TIP_SITE_NAMES,
    coupled_q,
    export_hand_urdf,
    generate_assets,
    joint_limits_rad,
    load_hand_mujoco,
    load_hand_pinocchio,
    load_robot_mujoco,
    load_robot_pinocchio,
    load_scene_mujoco,
    mj_actuator_index,
    mj_dof_index,
    mj_qpos_index,
    pin_q_index,
    velocity_limits_rad_s,
)

__all__ = [
    "ARM_ACTUATOR_NAMES", "ARM_JOINT_NAMES", "COUPLED_JOINTS", "DIP_PIP_COUPLING",
    "HAND_ACTUATOR_NAMES", "HAND_FINGERS_URDF", "HAND_JOINT_NAMES", "HAND_MAPPER_JOINT_NAMES",
    "HAND_MJCF",
    "HAND_MOUNT_QUAT_FLANGE", "HAND_SITE_NAMES", "HAND_URDF", "ROBOT_ACTUATOR_NAMES",
    "ROBOT_JOINT_NAMES", "ROBOT_MJCF", "ROBOT_SITE_NAMES", "SLAVE_ARM_JOINT_NAMES",
    "TIP_SITE_NAMES", "coupled_q", "export_hand_urdf", "generate_assets", "joint_limits_rad",
    "load_hand_mujoco", "load_hand_pinocchio", "load_robot_mujoco", "load_robot_pinocchio",
    "load_scene_mujoco", "mj_actuator_index", "mj_dof_index", "mj_qpos_index", "pin_q_index",
    "velocity_limits_rad_s",
]
