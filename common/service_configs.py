"""The configuration section of each service, registered with :mod:`common.config`.

Each class is what ``[<service>]`` in a stack file may hold (plus the shared fields of
:class:`common.config.ServiceConfig`). Defaults are the paper's values where it gives them.
Algorithm parameters live in the modules that own the algorithm (as pydantic models) and
are embedded here, so there is still one place that validates every file.
"""

from __future__ import annotations

from pydantic import Field

from common.config import ServiceConfig, register


@register("capture")
class CaptureConfig(ServiceConfig):
    """The operator's devices: glove, IMUs (or the simulated operator / a replay)."""

    backend: str = "sim"
    glove_rate_hz: float = Field(100.0, gt=0.0, le=2000.0)
    imu_rate_hz: float = Field(100.0, gt=0.0, le=2000.0)


@register("hand_mapper")
class HandMapperConfig(ServiceConfig):
    """Glove / keypoints → robot hand joint targets (eq 1–4)."""

    mode: str = "hybrid"
    input: str = "glove"


@register("arm_mapper")
class ArmMapperConfig(ServiceConfig):
    """Three IMUs → slave-arm joint targets (eq 5–8)."""


@register("force_mapper")
class ForceMapperConfig(ServiceConfig):
    """Robot fingertip forces → exoskeleton forces (eq 9)."""


@register("exoskeleton_driver")
class ExoskeletonDriverConfig(ServiceConfig):
    """Exoskeleton force commands over CAN."""


@register("robot_driver")
class RobotDriverConfig(ServiceConfig):
    """The robot (MuJoCo simulation or hardware) behind the safety layer."""

    backend: str = "mujoco"
