"""The configuration section of each service, registered with :mod:`common.config`.

Each class is what ``[<service>]`` in a stack file may hold (plus the shared fields of
:class:`common.config.ServiceConfig`). Defaults are the paper's values where it gives them.
Algorithm parameters live in the modules that own the algorithm (as pydantic models) and
are embedded here, so there is still one place that validates every file.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from common.can.params import ExoDriverParams, SimExoParams
from common.config import ServiceConfig, register
from common.force import ForceLawParams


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

    force_law: ForceLawParams = Field(default_factory=ForceLawParams)
    """sigma = 2 N, tau = -0.5 1/N, xi = 1 (eq 9), clamp 6.5 N, low-pass, staleness."""
    stale_check_hz: float = Field(100.0, gt=0.0, le=1000.0)
    """How often to look for stale input (then one zero feedback is published) [Hz]."""


@register("exoskeleton_driver")
class ExoskeletonDriverConfig(ServiceConfig):
    """Exoskeleton force commands over CAN (frames: common/can/exoskeleton.dbc)."""

    can_interface: Literal["virtual", "udp_multicast", "socketcan"] = "virtual"
    can_channel: str | None = None
    """virtual bus name / IPv4 multicast group / netdev (default per interface)."""
    can_bitrate: int | None = Field(None, gt=0)
    """socketcan only [bit/s]; None keeps the netdev's setting."""
    driver: ExoDriverParams = Field(default_factory=ExoDriverParams)
    """Force limit 6.5 N, rate limit, heartbeat and feedback timeouts."""
    simulate_device: bool = True
    """Run the simulated exoskeleton in this process (virtual / udp_multicast buses only)."""
    sim_device: SimExoParams = Field(default_factory=SimExoParams)

    @model_validator(mode="after")
    def _no_simulated_device_on_hardware(self) -> ExoskeletonDriverConfig:
        if self.simulate_device and self.can_interface == "socketcan":
            raise ValueError("simulate_device must be false with can_interface 'socketcan' "
                             "(the real exoskeleton is on that bus)")
        return self


@register("robot_driver")
class RobotDriverConfig(ServiceConfig):
    """The robot (MuJoCo simulation or hardware) behind the safety layer."""

    backend: str = "mujoco"
