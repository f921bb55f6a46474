"""The configuration section of each service, registered with :mod:`common.config`.

Each class is what ``[<service>]`` in a stack file may hold (plus the shared fields of
:class:`common.config.ServiceConfig`). Defaults are the paper's values where it gives them.
Algorithm parameters live in the modules that own the algorithm (as pydantic models) and
are embedded here, so there is still one place that validates every file.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from common.can.params import ExoDriverParams, SimExoParams
from common.config import ServiceConfig, register
from common.force import ForceLawParams
from common.mapping.arm.mapper import ArmMapperParams


@register("capture")
class CaptureConfig(ServiceConfig):
    """The operator's devices: glove, IMUs (or the simulated operator / a replay)."""

    backend: str = "sim"
    """``sim`` (the simulated operator), ``replay`` (a session file) or a registered device
    (``services.capture.devices.DEVICES``)."""
    glove_rate_hz: float = Field(100.0, gt=0.0, le=2000.0)
    """``operator/glove`` rate [Hz]."""
    imu_rate_hz: float = Field(100.0, gt=0.0, le=2000.0)
    """``operator/imu`` rate [Hz]."""
    device: dict[str, Any] = Field(default_factory=dict)
    """The device's own settings, validated by its config class. For ``sim``: ``task``
    (``grasp_bottle``, ``pinch_phone``, ``stack_blocks``, ``grasp_<object>``), ``lift_m``,
    ``hold_s`` and ``operator`` (``common.sim.operator.OperatorParams``)."""
    device_module: str | None = None
    """Python module to import first: where a lab's own ``Device`` registers itself."""
    replay_file: str | None = None
    """Session file for the ``replay`` backend (``teleop record --out FILE``)."""
    replay_speed: float = Field(1.0, gt=0.0, le=100.0)
    """Replay time scale (2: twice as fast)."""
    replay_loop: bool = False
    """Start the replay over at its end."""
    control_timeout_s: float = Field(5.0, gt=0.0)
    """How long a control call (calibrate, clutch) is retried until a service does it [s]."""


@register("hand_mapper")
class HandMapperConfig(ServiceConfig):
    """Glove / keypoints → robot hand joint targets (eq 1–4)."""

    mode: Literal["hybrid", "direct_joint", "direct_cartesian"] = "hybrid"
    """Mapping mode (``common.mapping.hand``): eq 1–4 or one of the paper's baselines."""
    input: Literal["glove", "keypoints"] = "glove"
    """``glove``: ``operator/glove`` through the calibration and the human hand model;
    ``keypoints``: ``operator/hand_keypoints`` (a vision tracker)."""
    mapping: str = "casia"
    """Hand mapping file (TOML path) or built-in name (``common/mapping/hand/configs``)."""
    calibration_samples: int = Field(20, ge=1, le=1000)
    """Glove samples averaged per calibration pose (the last ones received)."""
    glove_calibration: dict[str, Any] | None = None
    """A stored glove calibration (``GloveCalibration.to_dict()``); None: wait for
    ``control/calibrate`` (flat hand, then fist) before publishing."""


@register("arm_mapper")
class ArmMapperConfig(ServiceConfig):
    """Three IMUs → slave-arm joint targets (eq 5–8)."""

    mapping: ArmMapperParams = Field(default_factory=ArmMapperParams)
    """Eq 5–8 parameters, workspace, operator arm (``common.mapping.arm.ArmMapperParams``)."""
    calibration_samples: int = Field(10, ge=1, le=1000)
    """IMU samples averaged by control/calibrate (the last ones received)."""
    engage_from_robot_state: bool = True
    """Engage from the measured robot pose (``robot/state``) rather than the last target."""
    robot_state_max_age_s: float = Field(0.5, gt=0.0)
    """A ``robot/state`` older than this is not used to engage [s]."""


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
    """The robot (MuJoCo simulation or hardware) behind the safety layer.

    Publications are scheduled on the clock and sent from the control tick, so no rate can
    exceed ``control_rate_hz``. Safety values: design.md "Safety".
    """

    backend: str = "mujoco"
    """``mujoco`` (simulated robot) or a registered hardware backend (see
    ``common.robot_backend``)."""
    objects: list[str] = Field(default_factory=lambda: ["bottle"])
    """Scene objects of the ``mujoco`` backend (e.g. ``["bottle"]``, ``["phone"]``)."""
    scene_seed: int = Field(0, ge=0)
    """Seed of the object placement at start (``control/scene_reset`` may pass another)."""
    auto_arm: bool = False
    """Arm at start (``teleop up``); otherwise the driver starts idle and waits for control/arm."""
    control_rate_hz: float = Field(500.0, ge=50.0, le=2000.0)
    """Servo loop: safety update, command to the backend, physics pacing [Hz]."""
    state_rate_hz: float = Field(125.0, ge=100.0, le=1000.0)
    """``robot/state`` rate [Hz] (≥ 100)."""
    force_rate_hz: float = Field(250.0, ge=200.0, le=1000.0)
    """``robot/fingertip_force`` rate [Hz] (≥ 200)."""
    scene_rate_hz: float = Field(31.25, gt=0.0, le=250.0)
    """``robot/scene`` rate [Hz] (simulation only)."""
    hold_timeout_s: float = Field(0.1, gt=0.0)
    """No fresh valid command for this long → hold position [s]."""
    estop_timeout_s: float = Field(1.0, gt=0.0)
    """No command for this long → e-stop, latched until control/reset + control/arm [s]."""
    speed_scale: float = Field(1.0, gt=0.0, le=1.0)
    """Fraction of the model's joint speed limits commands may use."""
    rearm_speed_fraction: float = Field(0.5, gt=0.0, le=1.0)
    """Fraction of that speed used after arming until the command has caught up."""
    limit_margin_rad: float = Field(0.005, ge=0.0, le=0.1)
    """Commands stay this far inside the model's joint limits [rad]."""
    home_slave_arm_q_rad: list[float] | None = Field(None, min_length=9, max_length=9)
    """Simulated robot's start pose: iiwa 1..7, wrist pitch, yaw [rad] (None: the hand
    over the table, ``common.sim.robot_sim.HOME_SLAVE_ARM_Q_RAD``)."""
    max_catch_up_steps: int = Field(8, ge=1, le=100)
    """Physics steps one control tick may run to catch up with the wall clock; beyond that
    the simulation drops time (counted as ``sim.dropped_steps``) rather than lag forever."""

    @model_validator(mode="after")
    def _estop_after_hold(self) -> RobotDriverConfig:
        if self.estop_timeout_s <= self.hold_timeout_s:
            raise ValueError(f"estop_timeout_s ({self.estop_timeout_s}) must be longer than "
                             f"hold_timeout_s ({self.hold_timeout_s})")
        return self


@register("cli")
class ToolConfig(ServiceConfig):
    """The ``teleop`` tools (status, echo, control): shared fields only, e.g. the zenoh
    endpoints and TLS identity to join a deployed fabric (``teleop status --config …``)."""
