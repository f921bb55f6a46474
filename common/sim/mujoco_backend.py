"""The ``mujoco`` robot backend: :class:`RobotSim` stepped in real time behind RobotBackend."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from common.robot_backend import BackendError, RobotBackend
from common.sim.realtime import RealTimePacer
from common.sim.robot_sim import HOME_SLAVE_ARM_Q_RAD, RobotSim, home_q_rad


class MujocoBackend(RobotBackend):
    """The simulated iiwa + hand. ``poll(now_s)`` runs the physics steps the wall clock owes
    (2 ms timestep), so simulated time follows real time; the real-time factor and the cost
    of a step are reported in :meth:`stats`.

    Config fields read: ``objects``, ``scene_seed``, ``max_catch_up_steps`` and, if present,
    ``home_slave_arm_q_rad`` (9 values).
    """

    name = "mujoco"

    def __init__(self, config: Any) -> None:
        self._objects = list(getattr(config, "objects", ["bottle"]))
        self._seed = int(getattr(config, "scene_seed", 0))
        self._max_catch_up = int(getattr(config, "max_catch_up_steps", 8))
        self._home_arm = tuple(getattr(config, "home_slave_arm_q_rad", None)
                               or HOME_SLAVE_ARM_Q_RAD)
        self.sim: RobotSim | None = None
        self.pacer: RealTimePacer | None = None
        self._started = False

    def connect(self) -> None:
        try:
            self.sim = RobotSim(self._objects, home_q_rad(self._home_arm), self._seed)
        except (KeyError, ValueError) as exc:
            raise BackendError(f"mujoco scene: {exc.args[0] if exc.args else exc}") from None
        self.pacer = RealTimePacer(self.sim.timestep_s, self._max_catch_up, time.monotonic())

    def _need_sim(self) -> RobotSim:
        if self.sim is None:
            raise BackendError("mujoco backend used before connect()")
        return self.sim

    def poll(self, now_s: float) -> None:
        sim, pacer = self._need_sim(), self.pacer
        if not self._started:  # the clock starts at the first control tick, not at connect
            pacer.restart(now_s)
            self._started = True
        n = pacer.due(now_s)
        if n:
            t0 = time.perf_counter()
            sim.step(n)
            pacer.record(n, time.perf_counter() - t0, now_s)

    def read_state(self, q_rad: np.ndarray, dq_rad_s: np.ndarray) -> None:
        sim = self._need_sim()
        sim.read_q(q_rad)
        sim.read_dq(dq_rad_s)

    def command(self, q_rad: np.ndarray) -> None:
        self._need_sim().command(q_rad)

    def hold(self) -> None:
        # The driver freezes its command on hold; the position servos keep the robot there.
        return None

    def disconnect(self) -> None:
        self.sim = None

    def read_fingertip_forces(self, forces_n: np.ndarray) -> bool:
        self._need_sim().fingertip_forces_world_n(forces_n)
        return True

    def scene(self) -> tuple[list[str], np.ndarray] | None:
        sim = self._need_sim()
        poses = np.empty(7 * len(sim.scene_names))
        sim.scene_poses(poses)
        return sim.scene_names, poses

    def reset_scene(self, seed: int) -> list[str]:
        sim = self._need_sim()
        sim.reset_objects(seed)
        return list(sim.object_names)

    def home(self) -> None:
        sim = self._need_sim()
        sim.set_robot_q(sim.home_rad)

    def stats(self) -> dict[str, float]:
        p = self.pacer
        if p is None:
            return {}
        return {"sim.rtf": p.rtf, "sim.max_rtf": p.max_rtf, "sim.step_ms": p.step_cost_ms,
                "sim.dropped_steps": float(p.dropped_steps),
                "sim.time_s": self.sim.time_s if self.sim else 0.0}
