"""The hand mapper interface: human hand (keypoints, joint angles) in, robot hand joints out."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from common.mapping.hand.config import N_KEYPOINTS, HandMappingConfig
from common.mapping.hand.errors import MappingConfigError
from common.mapping.hand.kinematics import HandKinematics
from common.mapping.hand.robot import JointMap


class MapResult(NamedTuple):
    """One mapped frame."""

    q_rad: np.ndarray  # robot joints in ``HandMapper.joint_names`` order [rad] (a copy)
    ok: bool  # False: the solver failed and q_rad is the last good solution
    solve_time_s: float
    n_evals: int  # objective evaluations (0 for direct_joint)


@dataclass
class MapperCounters:
    """Counters a service publishes in its metrics."""

    frames: int = 0
    solver_failures: int = 0  # frames answered with the last good solution
    budget_hits: int = 0  # frames stopped by the per-frame budget (time or max_evals)
    rejected_inputs: int = 0  # non-finite or wrongly shaped input, answered with the last q
    evals: int = 0
    # Optimising modes: wall time inside NLopt's optimize calls, and the part of it spent in
    # our objective/constraint callbacks [s]; the difference is SLSQP's own work.
    solver_s: float = 0.0
    callbacks_s: float = 0.0
    extra: dict = field(default_factory=dict)


class HandMapper(ABC):
    """Maps one human hand frame to robot joint angles; keeps its own warm-start state."""

    mode: ClassVar[str]

    def __init__(self, cfg: HandMappingConfig, kin: HandKinematics, joint_map: JointMap) -> None:
        self.cfg = cfg
        self.kin = kin
        self.joint_map = joint_map
        self.counters = MapperCounters()
        self._q_last = np.clip(kin.expand(np.zeros(kin.nu)).copy(), kin.q_lower_rad,
                               kin.q_upper_rad)

    @property
    def joint_names(self) -> list[str]:
        """Robot joints of ``MapResult.q_rad``, in order (the reduced model's)."""
        return self.kin.joint_names

    def reset(self) -> None:
        """Forget the warm start and the pinch state (e.g. after a calibration)."""
        self._q_last = np.clip(self.kin.expand(np.zeros(self.kin.nu)).copy(),
                               self.kin.q_lower_rad, self.kin.q_upper_rad)

    def map(self, keypoints_m: np.ndarray, human_q_rad: np.ndarray | None = None) -> MapResult:
        """Map one frame.

        Args:
            keypoints_m: 21 human keypoints, MANO/MediaPipe order, wrist frame [m], (21, 3).
            human_q_rad: the 20 human joint angles [rad] if known (glove input); estimated
                from the keypoints when None (vision input).

        Returns:
            MapResult; on invalid input the last result is repeated with ok=False.
        """
        self.counters.frames += 1
        kp = np.asarray(keypoints_m, dtype=float)
        if kp.shape != (N_KEYPOINTS, 3) or not np.isfinite(kp).all() or (
            human_q_rad is not None
            and (np.shape(human_q_rad) != (20,) or not np.isfinite(human_q_rad).all())
        ):
            self.counters.rejected_inputs += 1
            return MapResult(self._q_last.copy(), False, 0.0, 0)
        if human_q_rad is None:
            from common.mapping.hand.human_angles import angles_from_keypoints

            human_q_rad = angles_from_keypoints(kp)
        result = self._map(kp, np.asarray(human_q_rad, dtype=float))
        self._q_last = result.q_rad
        self.counters.evals += result.n_evals
        return result

    @abstractmethod
    def _map(self, keypoints_m: np.ndarray, human_q_rad: np.ndarray) -> MapResult:
        """One frame of valid input."""


_MODES: dict[str, type[HandMapper]] = {}


def register_mode(cls: type[HandMapper]) -> type[HandMapper]:
    """Class decorator: make a mapper available by its ``mode`` name."""
    _MODES[cls.mode] = cls
    return cls


def available_modes() -> list[str]:
    """Names accepted by ``create_mapper``."""
    from common.mapping.hand import direct_joint, optimizing  # noqa: F401  (registration)

    return sorted(_MODES)


def create_mapper(cfg: HandMappingConfig | str, mode: str = "hybrid") -> HandMapper:
    """A mapper of ``mode`` ('hybrid', 'direct_joint', 'direct_cartesian') for a mapping.

    Args:
        cfg: a loaded mapping, or a path / built-in name for ``load_mapping``.
        mode: the mapping mode.

    Raises:
        MappingConfigError: unknown mode, or the mapping does not fit its robot.
    """
    from common.mapping.hand.config import load_mapping

    modes = available_modes()
    if mode not in modes:
        raise MappingConfigError(f"unknown hand mapping mode {mode!r}; valid modes: {modes}")
    if not isinstance(cfg, HandMappingConfig):
        cfg = load_mapping(cfg)
    return _MODES[mode].from_config(cfg)
