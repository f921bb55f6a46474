"""Arm motion mapping: IMU kinematics (eq 5–7), IK (eq 8), clutch, workspace bound."""

from common.mapping.arm.clutch import Clutch, ClutchError, ClutchState
from common.mapping.arm.ik import ArmIK, IkParams, IkResult, load_slave_arm
from common.mapping.arm.mapper import (
    HOME_Q_RAD,
    ArmInputError,
    ArmMapper,
    ArmMapperParams,
    ArmStepResult,
)
from common.mapping.arm.motion import MotionMap, MotionParams
from common.mapping.arm.workspace import Workspace

__all__ = [
    "HOME_Q_RAD",
    "ArmIK",
    "ArmInputError",
    "ArmMapper",
    "ArmMapperParams",
    "ArmStepResult",
    "Clutch",
    "ClutchError",
    "ClutchState",
    "IkParams",
    "IkResult",
    "MotionMap",
    "MotionParams",
    "Workspace",
    "load_slave_arm",
]
