"""The robot behind the robot driver: one small interface, many backends (simulation, hardware).

The driver owns safety (limits, rate limits, watchdog, modes; see ``common.safety``) and
talks to a backend only through :class:`RobotBackend`: it reads the measured joint state,
sends a position command for all 32 joints every control tick (``control_rate_hz``), and
calls :meth:`RobotBackend.hold` when it enters hold or e-stop. A backend never decides
*what* to command; it only carries the already-safe command to the robot.

Backends by name (``[robot_driver] backend = ...``):

- ``mujoco`` (default): the simulated iiwa + CASIA-like hand (``common.sim.mujoco_backend``);
- ``"package.module:ClassName"``: any class implementing :class:`RobotBackend`, imported when
  the driver starts (so a lab's SDK is only needed on the lab's machine);
- names added with :func:`register_backend`.

How to add a real robot (KUKA iiwa over FRI + a hand over its own bus)
---------------------------------------------------------------------

1. Write ``my_lab/iiwa_fri.py`` with ``class FriBackend(RobotBackend)``; its ``__init__``
   takes the driver's config (add your own fields to a TOML section you read there, e.g.
   the controller's IP, or hard-code them).
2. ``connect()``: open the FRI session (KUKA Sunrise: start a ``FRIJointOverlay``
   application in position-control mode on the controller; the client side — e.g. the
   ``fri`` client SDK or ``lbr_fri_ros2``'s ``AppClient`` — runs its own 1 kHz thread)
   and the hand's bus. Wait until the FRI session is in ``COMMANDING_ACTIVE`` and the
   hand answers; raise :class:`BackendError` with what to check if not.
3. ``read_state(q, dq)``: copy the newest measured positions (FRI ``getMeasuredJointPosition``)
   into ``q[0:7]`` and the hand encoders into ``q[7:32]`` (order ``ROBOT_JOINT_NAMES``); the
   velocities too (difference the encoders if the device gives none).
4. ``command(q)``: hand ``q[0:7]`` to the FRI thread as the next ``setJointPosition`` target
   (FRI interpolates at 1 kHz; our command is already within limits and speed), and the 21
   actuated hand joints (skip the four ``*_dip``: they follow their PIP mechanically) to the
   hand. Never block here: store the target and let the device threads send it.
5. ``hold()``: keep commanding the current measured position (FRI) / the hand's hold
   command. ``disconnect()``: end the FRI session so the controller's own safety takes over.
6. Optionally ``read_fingertip_forces(out)`` (the hand's 3-D tip sensors, world frame: rotate
   by the tip orientation from forward kinematics), and keep ``scene()`` returning None.
7. Run it: ``teleop run robot_driver --set 'backend="my_lab.iiwa_fri:FriBackend"'``.

The driver's watchdog still applies; the controller's own safety (KUKA SafeOperation,
workspace limits, the physical e-stop) must stay configured independently of this software.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from common.models import ROBOT_JOINT_NAMES, joint_limits_rad, velocity_limits_rad_s


class BackendError(RuntimeError):
    """A backend could not do what was asked; the message says what to check."""


class RobotBackend(ABC):
    """One robot (arm + hand) as the driver sees it. Arrays follow ``ROBOT_JOINT_NAMES``.

    Life cycle: ``connect()`` once; then per control tick ``poll(now_s)``, ``command(q)`` and,
    at the publication rates, ``read_state`` / ``read_fingertip_forces`` / ``scene``; finally
    ``disconnect()``. All calls come from one thread at a time.
    """

    name: ClassVar[str] = "backend"
    joint_names: tuple[str, ...] = ROBOT_JOINT_NAMES

    @abstractmethod
    def connect(self) -> None:
        """Open the device (or build the simulation). Raises :class:`BackendError`."""

    @abstractmethod
    def read_state(self, q_rad: np.ndarray, dq_rad_s: np.ndarray) -> None:
        """Fill the measured joint positions [rad] and velocities [rad/s] (32 each) in place."""

    @abstractmethod
    def command(self, q_rad: np.ndarray) -> None:
        """Send the position command of all 32 joints [rad] (already clamped and
        rate-limited). Coupled joints (the ``*_dip``) may be ignored by the device."""

    @abstractmethod
    def hold(self) -> None:
        """Stop where the robot is (called on entering hold or e-stop)."""

    @abstractmethod
    def disconnect(self) -> None:
        """Release the device; the robot must be left in a safe state."""

    # ------------------------------------------------------------- optional capabilities
    def poll(self, now_s: float) -> None:
        """Periodic work at each control tick (``now_s``: monotonic clock [s]). The
        simulation advances its physics to the wall clock here; hardware usually has none."""
        return None

    def joint_limits_rad(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) position limits [rad]; default: the robot model's."""
        return joint_limits_rad(self.joint_names)

    def velocity_limits_rad_s(self) -> np.ndarray:
        """Joint speed limits [rad/s]; default: the robot model's."""
        return velocity_limits_rad_s(self.joint_names)

    def read_fingertip_forces(self, forces_n: np.ndarray) -> bool:
        """Fill 3-D fingertip forces [N] (world frame, thumb … little, 15 values); returns
        False when the robot has no tip sensors."""
        return False

    def scene(self) -> tuple[list[str], np.ndarray] | None:
        """Object names and poses (7 per object, robot base frame) — simulation only."""
        return None

    def reset_scene(self, seed: int) -> list[str]:
        """Re-place the scene's objects for a new trial; returns their names.

        Raises:
            BackendError: the backend has no scene (hardware).
        """
        raise BackendError(f"backend {self.name!r} has no scene to reset (simulation only)")

    def home(self) -> None:
        """Put the robot at its home pose instantly (simulation only: teleport).

        Raises:
            BackendError: the backend cannot (hardware must be moved by commands).
        """
        raise BackendError(f"backend {self.name!r} cannot teleport the robot; move it by "
                           "commands")

    def stats(self) -> dict[str, float]:
        """Gauges for the metrics (e.g. the simulation's real-time factor)."""
        return {}


_REGISTRY: dict[str, Callable[..., RobotBackend]] = {}
_BUILTIN: dict[str, str] = {"mujoco": "common.sim.mujoco_backend:MujocoBackend"}


def register_backend(name: str) -> Callable[[type[RobotBackend]], type[RobotBackend]]:
    """Class decorator: make a backend available as ``backend = "<name>"``."""

    def deco(cls: type[RobotBackend]) -> type[RobotBackend]:
        _REGISTRY[name] = cls
        return cls

    return deco


def _import(path: str) -> Callable[..., RobotBackend]:
    module_name, _, cls_name = path.partition(":")
    try:
        module = importlib.import_module(module_name)
        cls = getattr(module, cls_name)
    except (ImportError, AttributeError) as exc:
        raise BackendError(f"cannot load robot backend {path!r}: {exc}; give "
                           "'package.module:ClassName' of a RobotBackend subclass") from None
    if not (isinstance(cls, type) and issubclass(cls, RobotBackend)):
        raise BackendError(f"{path!r} is not a RobotBackend subclass")
    return cls


def create_backend(name: str, config: Any) -> RobotBackend:
    """Build the backend called ``name`` with the driver's config (not yet connected).

    Raises:
        BackendError: unknown name or an import that fails; the message lists the choices.
    """
    if name in _REGISTRY:
        return _REGISTRY[name](config)
    if name in _BUILTIN:
        return _import(_BUILTIN[name])(config)
    if ":" in name:
        return _import(name)(config)
    raise BackendError(f"unknown robot backend {name!r}; choose one of "
                       f"{sorted(set(_BUILTIN) | set(_REGISTRY))} or 'package.module:Class'")
