"""robot_driver wiring: target keys → safety guard → backend; state, forces and scene out.

No maths here: limits, rate limits, watchdog and modes are ``common.safety``; the robot is a
``common.robot_backend.RobotBackend`` (``mujoco`` by default).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from common.messages import (
    ArmTarget,
    ControlReply,
    ControlRequest,
    FingertipForce,
    HandTarget,
    RobotState,
    SceneState,
)
from common.models import ROBOT_JOINT_NAMES
from common.robot_backend import BackendError, RobotBackend, create_backend
from common.runtime import Service
from common.safety import Mode, Transition, Verdict
from common.safety.robot_guard import ARM_STREAM, HAND_STREAM, robot_guard

log = logging.getLogger(__name__)

_STOPPED = (Mode.HOLD, Mode.ESTOP)


class _Schedule:
    """Due times of a periodic publication on the monotonic clock. Late control ticks are
    made up over the following ticks (one publication per tick, each with fresh data) so
    jitter does not lower the rate; after a stall of more than ``MAX_BEHIND`` periods the
    schedule restarts instead of bursting."""

    MAX_BEHIND = 3
    __slots__ = ("period_s", "next_s")

    def __init__(self, rate_hz: float, now_s: float) -> None:
        self.period_s = 1.0 / rate_hz
        self.next_s = now_s

    def due(self, now_s: float) -> bool:
        if now_s < self.next_s:
            return False
        self.next_s += self.period_s
        if self.next_s < now_s - self.MAX_BEHIND * self.period_s:
            self.next_s = now_s + self.period_s
        return True


class RobotDriverService(Service):
    """Follows ``robot/arm/target`` and ``robot/hand/target`` through the safety guard.

    A target is applied the moment it arrives (the guard advances the command and the
    backend gets it at once, so the applied latency is not a control period); the control
    tick keeps the ramps going, steps the simulation and publishes.
    """

    name = "robot_driver"

    def __init__(self, config, node) -> None:
        super().__init__(config, node)
        self.rate_hz = config.control_rate_hz
        self.backend: RobotBackend | None = None
        n = len(ROBOT_JOINT_NAMES)
        self.q_rad = np.zeros(n)
        self.dq_rad_s = np.zeros(n)
        self.forces_n = np.zeros(15)
        self._src_t_ns = 0  # capture time of the newest applied target
        self._applied_t_ns = 0
        self._last_mode = Mode.IDLE
        self._last_rx: dict[str, tuple[float, int]] = {}  # stream -> (receipt [s], t_ns)
        self._gap_logged_s = -1e9

    # ------------------------------------------------------------------ set-up
    def setup(self) -> None:
        cfg = self.config
        backend = create_backend(cfg.backend, cfg)
        backend.connect()
        self.backend = backend
        backend.read_state(self.q_rad, self.dq_rad_s)
        now_s = time.monotonic()
        self.guard = robot_guard(cfg, backend.joint_limits_rad(), backend.velocity_limits_rad_s(),
                                 self.q_rad, now_s)
        backend.command(self.guard.command_rad)

        self._state_due = _Schedule(cfg.state_rate_hz, now_s)
        self._force_due = _Schedule(cfg.force_rate_hz, now_s)
        self._scene_due = _Schedule(cfg.scene_rate_hz, now_s)
        node = self.node
        self.state_pub = node.publisher("robot/state", RobotState)
        self.force_pub = node.publisher("robot/fingertip_force", FingertipForce)
        self.scene_pub = node.publisher("robot/scene", SceneState)
        self._state = RobotState(q_rad=self.q_rad, dq_rad_s=self.dq_rad_s)
        self._force = FingertipForce(forces_n=self.forces_n)
        self._has_forces = backend.read_fingertip_forces(self.forces_n)
        self._has_scene = backend.scene() is not None
        node.subscriber("robot/arm/target", ArmTarget, self._on_arm)
        node.subscriber("robot/hand/target", HandTarget, self._on_hand)
        node.control("arm", self._ctl_arm)
        node.control("hold", self._ctl_hold)
        node.control("estop", self._ctl_estop)
        node.control("reset", self._ctl_reset)
        node.control("scene_reset", self._ctl_scene_reset)
        if cfg.auto_arm:
            self._log(self.guard.arm(self.q_rad, now_s), "auto_arm")
        self._last_mode = self.guard.mode
        self._publish_state()

    # ------------------------------------------------------------------ targets
    def _on_arm(self, msg: ArmTarget) -> None:
        # Disengaged (clutch open) or uncalibrated: the mapper is alive but has no pose for
        # the robot; keep the watchdog fed and the arm where it is.
        usable = msg.engaged and msg.status != "uncalibrated"
        self._offer(ARM_STREAM, msg.q_rad if usable else None, msg.src_t_ns, msg.t_ns)

    def _on_hand(self, msg: HandTarget) -> None:
        # A failed solve keeps the previous hand goal (the mapper is alive).
        self._offer(HAND_STREAM, msg.q_rad if msg.solve_ok else None, msg.src_t_ns, msg.t_ns)

    def _offer(self, stream: str, q_rad: np.ndarray | None, src_t_ns: int, t_ns: int) -> None:
        now_s = time.monotonic()
        guard, metrics = self.guard, self.node.metrics
        self._note_gap(stream, now_s, t_ns)
        if q_rad is None:
            guard.keepalive(stream, now_s)
            metrics.inc(f"targets.{stream}.held")
            return
        verdict = guard.submit(stream, q_rad, now_s)
        metrics.inc(f"targets.{stream}.{verdict.value}")
        if verdict is not Verdict.APPLIED:
            return
        # The watchdog is the control tick's job: here the other stream's commands may
        # still be queued behind this one.
        self.backend.command(guard.update(now_s, check_watchdog=False))
        self._applied_t_ns = time.time_ns()
        self._src_t_ns = src_t_ns
        if src_t_ns:
            metrics.observe_ms("e2e", (self._applied_t_ns - src_t_ns) * 1e-6)
        self._after_update(now_s)

    def _note_gap(self, stream: str, now_s: float, t_ns: int) -> None:
        """When a stream resumes after more than the hold timeout, say whose pause it was:
        the sender's (gap between its publish times) or the way here (receipt gap only)."""
        prev = self._last_rx.get(stream)
        self._last_rx[stream] = (now_s, t_ns)
        if prev is None:
            return
        rx_gap_s = now_s - prev[0]
        if rx_gap_s <= self.config.hold_timeout_s:
            return
        sent_gap_s = (t_ns - prev[1]) * 1e-9
        self.node.metrics.inc(f"targets.{stream}.gaps")
        self.node.metrics.observe_ms(f"gap.{stream}.sender", sent_gap_s * 1e3)
        if now_s - self._gap_logged_s > 5.0:  # a stalling stack must not flood the log
            self._gap_logged_s = now_s
            log.warning("%s targets paused %.0f ms (the sender's publish times are %.0f ms "
                        "apart: %s)", stream, rx_gap_s * 1e3, sent_gap_s * 1e3,
                        "the sender paused" if sent_gap_s > 0.5 * rx_gap_s
                        else "delayed on the way or in this process")

    # ------------------------------------------------------------------ control tick
    def tick(self, now_s: float) -> None:
        t0 = time.perf_counter()
        backend = self.backend
        backend.poll(now_s)
        backend.command(self.guard.update(now_s))
        self._after_update(now_s)
        if self._state_due.due(now_s):
            self._publish_state()
        if self._has_forces and self._force_due.due(now_s):
            backend.read_fingertip_forces(self.forces_n)
            self.force_pub.put(self._force, self._src_t_ns or None)
        if self._has_scene and self._scene_due.due(now_s):
            self._publish_scene()
        self.node.metrics.observe_ms("tick", (time.perf_counter() - t0) * 1e3)

    def _after_update(self, now_s: float) -> None:
        """React to a mode change the guard made (watchdog): tell the backend, publish."""
        mode = self.guard.mode
        if mode is self._last_mode:
            return
        log.warning("mode %s -> %s: %s", self._last_mode.value, mode.value, self.guard.reason)
        if mode in _STOPPED:
            self.backend.hold()
        self._last_mode = mode
        self._publish_state()  # make a mode change visible at once, not at the next period

    def _publish_state(self) -> None:
        self.backend.read_state(self.q_rad, self.dq_rad_s)
        st = self._state
        st.mode = self.guard.mode.value
        st.reason = self.guard.reason
        st.applied_t_ns = self._applied_t_ns
        st.src_t_ns = self._src_t_ns
        self.state_pub.put(st, self._src_t_ns or None)

    def _publish_scene(self) -> None:
        names, poses = self.backend.scene()
        self.scene_pub.put(SceneState(names=names, poses=poses), self._src_t_ns or None)

    # ------------------------------------------------------------------ control actions
    def _reply(self, tr: Transition) -> ControlReply:
        return ControlReply(ok=tr.ok, message=tr.message, mode=self.guard.mode.value)

    def _log(self, tr: Transition, action: str) -> None:
        if tr.changed:
            log.info("%s: %s", action, tr.message)

    def _transition(self, tr: Transition, action: str) -> ControlReply:
        self._log(tr, action)
        self._after_update(time.monotonic())
        return self._reply(tr)

    def _ctl_arm(self, req: ControlRequest) -> ControlReply:
        now_s = time.monotonic()
        self.backend.read_state(self.q_rad, self.dq_rad_s)
        tr = self.guard.arm(self.q_rad, now_s)
        self.backend.command(self.guard.command_rad)
        return self._transition(tr, "control/arm")

    def _ctl_hold(self, req: ControlRequest) -> ControlReply:
        return self._transition(self.guard.hold(time.monotonic()), "control/hold")

    def _ctl_estop(self, req: ControlRequest) -> ControlReply:
        reason = str(req.args.get("reason", "control/estop"))
        return self._transition(self.guard.estop(time.monotonic(), reason), "control/estop")

    def _ctl_reset(self, req: ControlRequest) -> ControlReply:
        return self._transition(self.guard.reset(time.monotonic()), "control/reset")

    def _ctl_scene_reset(self, req: ControlRequest) -> ControlReply:
        """args: ``seed`` (int, default the config's), ``home`` (bool: also put the robot
        at home; only while it does not follow commands)."""
        seed = req.args.get("seed", self.config.scene_seed)
        if type(seed) is not int or seed < 0:
            return ControlReply(ok=False, message=f"seed must be an int >= 0, got {seed!r}",
                                mode=self.guard.mode.value)
        home = bool(req.args.get("home", False))
        try:
            if home:
                if self.guard.mode in (Mode.ARMED, Mode.RUNNING):
                    return ControlReply(ok=False, mode=self.guard.mode.value,
                                        message="home only while idle, hold or estop: call "
                                                "control/hold first")
                self.backend.home()
                self.backend.read_state(self.q_rad, self.dq_rad_s)
                self.guard.sync(self.q_rad)
            names = self.backend.reset_scene(seed)
        except BackendError as exc:
            return ControlReply(ok=False, message=str(exc), mode=self.guard.mode.value)
        self.node.metrics.inc("scene.resets")
        if self._has_scene:
            self._publish_scene()
        return ControlReply(ok=True, message=f"scene reset (seed {seed}): {', '.join(names)}",
                            mode=self.guard.mode.value)

    # ------------------------------------------------------------------ metrics, teardown
    def metrics_values(self) -> dict[str, float | str]:
        now_s = time.monotonic()
        values: dict[str, float | str] = {"mode": self.guard.mode.value,
                                          "reason": self.guard.reason}
        for k, v in self.guard.counters.items():
            values[f"safety.{k}"] = float(v)
        for stream, age in self.guard.staleness_s(now_s).items():
            values[f"age_ms.{stream}"] = min(age * 1e3, 1e9)
        for k, v in self.backend.stats().items():
            values[k] = float(v) if np.isfinite(v) else 0.0
        return values

    def teardown(self) -> None:
        if self.backend is not None:
            try:
                self.backend.hold()
            finally:
                self.backend.disconnect()
