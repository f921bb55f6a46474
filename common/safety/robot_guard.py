"""The robot's :class:`SafetyGuard` as the robot driver configures it: one place for the set-up.

The robot driver service and the in-process lockstep loop (``common.sim.lockstep``) guard the
same robot with the same settings; both build the guard here, so a new safety setting in
``RobotDriverConfig`` reaches both. The guard has two command streams: ``arm`` (the 7 arm
joints arm_mapper commands) and ``hand`` (the hand joints hand_mapper commands), indexed in
``ROBOT_JOINT_NAMES`` order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from common.models import HAND_MAPPER_JOINT_NAMES, ROBOT_JOINT_NAMES, SLAVE_ARM_JOINT_NAMES
from common.safety.guard import SafetyGuard
from common.safety.limits import JointLimits

if TYPE_CHECKING:
    from common.service_configs import RobotDriverConfig

__all__ = ["ARM_STREAM", "HAND_STREAM", "robot_guard"]

ARM_STREAM, HAND_STREAM = "arm", "hand"


def _robot_streams() -> dict[str, list[int]]:
    """Stream name -> indices of its joints in the full ``ROBOT_JOINT_NAMES`` vector."""
    index = {name: i for i, name in enumerate(ROBOT_JOINT_NAMES)}
    return {ARM_STREAM: [index[j] for j in SLAVE_ARM_JOINT_NAMES],
            HAND_STREAM: [index[j] for j in HAND_MAPPER_JOINT_NAMES]}


def robot_guard(config: RobotDriverConfig, position_limits_rad: tuple[np.ndarray, np.ndarray],
                speed_limits_rad_s: np.ndarray, q_rad: np.ndarray, now_s: float) -> SafetyGuard:
    """The guard of the full robot (``ROBOT_JOINT_NAMES`` order), set up from ``config``.

    Args:
        config: the robot driver's config (limit margin, timeouts, speed scale, re-arm speed).
        position_limits_rad: (lower, upper) joint limits of the full vector [rad], as the
            backend reports them.
        speed_limits_rad_s: joint speed limits of the full vector [rad/s].
        q_rad: the measured position at start [rad]; the command starts there.
        now_s: the monotonic clock at construction [s].

    Raises:
        SafetyConfigError: the limits do not match the robot's joints, or a value is invalid.
    """
    lo, hi = position_limits_rad
    return SafetyGuard(
        JointLimits(lo, hi, ROBOT_JOINT_NAMES, config.limit_margin_rad), speed_limits_rad_s,
        _robot_streams(), q_rad, hold_timeout_s=config.hold_timeout_s,
        estop_timeout_s=config.estop_timeout_s, speed_scale=config.speed_scale,
        rearm_speed_fraction=config.rearm_speed_fraction, now_s=now_s)
