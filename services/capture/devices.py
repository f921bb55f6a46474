"""Capture devices behind one small interface, each with a config registered by name.

The lerobot shape: a device is one class with ``connect``, ``calibrate``, ``read``,
``send_feedback`` and ``disconnect``, and a pydantic config class registered under the
device's name. A lab adds its own glove or IMU set like this::

    class MyGloveConfig(DeviceConfig):
        port: str = "/dev/ttyUSB0"

    @register_device("my_glove", MyGloveConfig)
    class MyGlove(Device):
        def connect(self): self.serial = open_port(self.config.port)
        def read(self, now_s): return Reading(glove_fibres=parse(self.serial.read(...)))

and selects it with ``[capture] device_module = "mylab.glove"`` (imported first, so the
registration runs), ``backend = "my_glove"`` and ``[capture.device] port = …``.
The capture service publishes whatever a reading holds: ``operator/glove`` for the 19
fibres, ``operator/imu`` for the three quaternions, with the capture time as ``src_t_ns``.

The built-in ``sim`` device is the simulated operator of ``common.sim.operator``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from common.config import ConfigError, validate
from common.human.hand import default_hand
from common.sim.operator import Event, Observation, OperatorParams, SimOperator
from common.sim.operator_tasks import build_task

__all__ = [
    "DEVICES",
    "Device",
    "DeviceConfig",
    "Reading",
    "SimOperatorConfig",
    "SimOperatorDevice",
    "make_device",
    "register_device",
]


class DeviceConfig(BaseModel):
    """Base of a device's configuration (the ``[capture.device]`` table)."""

    model_config = ConfigDict(extra="forbid")


class Reading(NamedTuple):
    """What a device measured now; None for a stream it has nothing new on."""

    glove_fibres: np.ndarray | None = None
    imu_quats: np.ndarray | None = None  # (3, 4): upper arm, forearm, hand [w, x, y, z]
    events: list[Event] = []
    status: str = ""


class Device:
    """One capture device (or set of devices read together)."""

    name: ClassVar[str] = "device"
    config_cls: ClassVar[type[DeviceConfig]] = DeviceConfig

    def __init__(self, config: DeviceConfig) -> None:
        self.config = config

    def connect(self) -> None:
        """Open the hardware (ports, sockets). Raise with a hint if it is not there."""

    def calibrate(self) -> None:
        """Device-side calibration, if the device has one (most calibrate in the mappers)."""

    def read(self, now_s: float) -> Reading:
        """The newest measurement; called at the capture rate (``now_s`` monotonic [s])."""
        raise NotImplementedError

    def send_feedback(self, forces_n: np.ndarray) -> None:
        """Fingertip forces the operator feels now [N] (for devices that react to them)."""

    def observe(self, **observations: Any) -> None:
        """What the operator sees of the robot side (only the simulated operator uses it)."""

    def disconnect(self) -> None:
        """Release the hardware."""


DEVICES: dict[str, type[Device]] = {}


def register_device(name: str, config_cls: type[DeviceConfig]) -> Callable[[type[Device]],
                                                                             type[Device]]:
    """Class decorator: register a :class:`Device` and its config under ``name``."""

    def deco(cls: type[Device]) -> type[Device]:
        cls.name = name
        cls.config_cls = config_cls
        DEVICES[name] = cls
        return cls

    return deco


def make_device(name: str, config: dict[str, Any]) -> Device:
    """Build device ``name`` from its config table.

    Raises:
        ConfigError: unknown device (listing the registered ones) or a bad field.
    """
    cls = DEVICES.get(name)
    if cls is None:
        raise ConfigError(f"field 'capture.backend': unknown device {name!r}; devices: "
                          f"{sorted(DEVICES)} (or 'replay')")
    return cls(validate(cls.config_cls, config, f"capture.device ({name})"))


# --------------------------------------------------------------------------- simulated


class SimOperatorConfig(DeviceConfig):
    """The simulated operator: which task it performs and how it behaves."""

    task: str = "grasp_bottle"
    lift_m: float = 0.12
    hold_s: float = 7.0
    motion_rate_hz: float = Field(100.0, gt=0.0, le=1000.0)
    """How often the operator decides and moves (perception, IK) [Hz]; a faster capture
    rate re-reads the devices (new noise) on the posture in between."""
    operator: OperatorParams = OperatorParams()


@register_device("sim", SimOperatorConfig)
class SimOperatorDevice(Device):
    """Glove + IMUs worn by the simulated operator of ``common.sim.operator``.

    ``observe`` feeds it what a person would see (robot joints → palm pose, object poses,
    robot mode) and feel (``send_feedback``); ``read`` advances the operator one tick.
    """

    def __init__(self, config: SimOperatorConfig) -> None:
        super().__init__(config)
        hand = default_hand()
        steps = build_task(config.task, config.operator, hand, lift_m=config.lift_m,
                           hold_s=config.hold_s)
        self.operator = SimOperator(steps, config.operator, hand=hand)
        self._t0_s: float | None = None
        self._next_motion_s = 0.0
        self._obs = Observation(t_s=0.0)
        self._view = None

    def connect(self) -> None:
        from common.sim.robot_view import RobotHandView

        self._view = RobotHandView()

    def observe(self, robot_q_rad: np.ndarray | None = None, robot_mode: str | None = None,
                robot_reason: str | None = None, objects: dict[str, np.ndarray] | None = None,
                control_ack: tuple[Event, bool] | None = None, **_: Any) -> None:
        if control_ack is not None:
            self.operator.acknowledge(*control_ack)
        if robot_q_rad is not None and self._view is not None:
            self._obs.hand_pos_m, self._obs.hand_rot = self._view.palm_pose(robot_q_rad)
        if robot_mode is not None:
            self._obs.robot_mode = robot_mode
        if robot_reason is not None:
            self._obs.robot_reason = robot_reason
        if objects is not None:
            self._obs.objects = objects

    def send_feedback(self, forces_n: np.ndarray) -> None:
        self._obs.felt_force_n = np.asarray(forces_n, float)

    def read(self, now_s: float) -> Reading:
        if self._t0_s is None:
            self._t0_s = now_s
        t_s = now_s - self._t0_s
        if t_s + 1e-4 < self._next_motion_s:
            out = self.operator.sample(t_s)
        else:
            self._next_motion_s = max(self._next_motion_s + 1.0 / self.config.motion_rate_hz,
                                      t_s)
            self._obs.t_s = t_s
            out = self.operator.tick(self._obs)
        return Reading(out.glove_fibres, out.imu_quats, out.events, out.phase)
