"""The safety layer between command streams and the robot: limits, rate limits, watchdog, modes.

Data flow per joint vector (wire order, e.g. the 32 joints of ``ROBOT_JOINT_NAMES``)::

    target stream (arm 9, hand 23) --finite? length?--> goal (clamped to limits)
    goal --rate limit (max speed x dt)--> command --clamp--> robot

Continuity: arming copies the *measured* position into both the goal and the command, so the
first command after (re)arming starts where the robot is and ramps toward the new target at
``rearm_speed_fraction`` of the joint speed limits until it has caught up; it never jumps.
The watchdog runs per stream: any stream that delivered a command since arming and then goes
quiet for ``hold_timeout_s`` puts the robot in hold; for ``estop_timeout_s``, in e-stop.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from enum import StrEnum

import numpy as np

from common.safety.errors import SafetyConfigError
from common.safety.limits import JointLimits
from common.safety.modes import Event, Mode, ModeMachine, Transition
from common.safety.rate_limit import RateLimiter
from common.safety.watchdog import ESTOP_TIMEOUT_S, HOLD_TIMEOUT_S, Staleness, Watchdog

MAX_DT_S = 0.02  # a stalled loop must not turn into one big step when it resumes
# After the guard itself was not updated for more than MAX_DT_S (the driver process was not
# scheduled), commands that arrived meanwhile may still sit in the transport's queues: the
# watchdog waits this long for them before judging staleness. Nothing can move the robot
# during a stall of the driver, so the wait adds no risk.
STALL_GRACE_S = 0.01


class Verdict(StrEnum):
    """What :meth:`SafetyGuard.submit` did with a command."""

    APPLIED = "applied"  # became the goal (clamped); the robot follows, rate-limited
    IGNORED = "ignored"  # valid, but the mode does not follow commands (idle, hold, estop)
    REJECTED = "rejected"  # wrong length or not finite: dropped, the robot does not move


_FOLLOWING = (Mode.ARMED, Mode.RUNNING)


class SafetyGuard:
    """Turns command streams into a safe joint position command.

    Args:
        limits: joint position limits of the full vector [rad].
        max_speed_rad_s: joint speed limits of the full vector [rad/s].
        streams: stream name -> indices of the joints it commands in the full vector.
        initial_q_rad: the measured position at start [rad] (the command starts there).
        hold_timeout_s: a stream quiet this long -> hold [s].
        estop_timeout_s: a stream quiet this long -> e-stop [s].
        speed_scale: fraction of the speed limits used in normal running (0, 1].
        rearm_speed_fraction: fraction of the (scaled) speed limits used after arming until
            the command has caught up with the goal (0, 1].
        now_s: the monotonic clock at construction [s].

    Raises:
        SafetyConfigError: sizes disagree, an index is out of range, or a value is invalid.
    """

    def __init__(self, limits: JointLimits, max_speed_rad_s: Sequence[float] | np.ndarray,
                 streams: Mapping[str, Sequence[int]], initial_q_rad: np.ndarray, *,
                 hold_timeout_s: float = HOLD_TIMEOUT_S,
                 estop_timeout_s: float = ESTOP_TIMEOUT_S, speed_scale: float = 1.0,
                 rearm_speed_fraction: float = 0.5, now_s: float = 0.0) -> None:
        n = limits.size
        self.limits = limits
        self.rate = RateLimiter(max_speed_rad_s, speed_scale)
        if self.rate.size != n:
            raise SafetyConfigError(f"{self.rate.size} speed limits for {n} joints")
        if not 0.0 < rearm_speed_fraction <= 1.0:
            raise SafetyConfigError(
                f"rearm_speed_fraction must be in (0, 1], got {rearm_speed_fraction}")
        self.rearm_speed_fraction = float(rearm_speed_fraction)
        self.streams: dict[str, np.ndarray] = {}
        for name, idx in streams.items():
            index = np.asarray(idx, dtype=np.int64)
            if index.size == 0 or index.min() < 0 or index.max() >= n:
                raise SafetyConfigError(f"stream {name!r}: joint indices must lie in [0, {n})")
            self.streams[name] = index
        self.watchdogs = {name: Watchdog(hold_timeout_s, estop_timeout_s)
                          for name in self.streams}
        self.modes = ModeMachine(now_s)
        self.command_rad = np.zeros(n)
        self.goal_rad = np.zeros(n)
        self._last_update_s = now_s
        self._grace_until_s = -np.inf
        self._catching_up = False
        self.counters: dict[str, int] = {"applied": 0, "ignored": 0, "rejected": 0,
                                         "clamped_joints": 0, "rate_limited_steps": 0, "stalls": 0}
        self.sync(initial_q_rad)

    # -------------------------------------------------------------------- state
    @property
    def mode(self) -> Mode:
        return self.modes.mode

    @property
    def reason(self) -> str:
        return self.modes.reason

    def sync(self, measured_q_rad: np.ndarray) -> None:
        """Command and goal := the measured position (clamped into the limits) [rad]."""
        q = np.asarray(measured_q_rad, dtype=np.float64)
        if q.shape != self.command_rad.shape or not np.isfinite(q).all():
            raise SafetyConfigError(f"measured q must be {self.command_rad.size} finite values "
                                    "[rad]; the backend returned something else")
        self.command_rad[:] = q
        self.limits.clamp(self.command_rad)
        self.goal_rad[:] = self.command_rad

    # -------------------------------------------------------------------- control actions
    def arm(self, measured_q_rad: np.ndarray, now_s: float) -> Transition:
        """control/arm: from idle or hold, start from the measured position [rad]."""
        tr = self.modes.handle(Event.ARM, now_s, "control/arm")
        if tr.ok and tr.mode is Mode.ARMED:
            self.sync(measured_q_rad)
            for wd in self.watchdogs.values():
                wd.reset()  # commands from before the arm never count as fresh
            self._catching_up = True
            self._last_update_s = now_s
        return tr

    def hold(self, now_s: float, reason: str = "control/hold") -> Transition:
        """control/hold: stop at the current command."""
        tr = self.modes.handle(Event.HOLD, now_s, reason)
        self._freeze()
        return tr

    def estop(self, now_s: float, reason: str = "control/estop") -> Transition:
        """control/estop: latched safe stop at the current command."""
        tr = self.modes.handle(Event.ESTOP, now_s, reason)
        self._freeze()
        return tr

    def reset(self, now_s: float) -> Transition:
        """control/reset: estop (or hold) -> idle. Arm afterwards to move again."""
        return self.modes.handle(Event.RESET, now_s, "control/reset")

    def _freeze(self) -> None:
        if self.modes.mode not in _FOLLOWING:
            self.goal_rad[:] = self.command_rad

    # -------------------------------------------------------------------- commands
    def submit(self, stream: str, q_rad: np.ndarray, now_s: float) -> Verdict:
        """Offer a command of ``stream`` [rad] received at ``now_s`` [s].

        Raises:
            KeyError: ``stream`` is not one of the configured streams (a wiring bug).
        """
        index = self.streams[stream]
        q = np.asarray(q_rad)
        if q.shape != index.shape or not np.isfinite(q).all():
            self.counters["rejected"] += 1
            return Verdict.REJECTED
        self.watchdogs[stream].feed(now_s)
        if self.modes.mode not in _FOLLOWING:
            self.counters["ignored"] += 1
            return Verdict.IGNORED
        goal = self.goal_rad
        goal[index] = q
        self.counters["clamped_joints"] += self.limits.clamp(goal)
        if self.modes.mode is Mode.ARMED:
            self.modes.handle(Event.COMMAND, now_s, f"first {stream} command")
        self.counters["applied"] += 1
        return Verdict.APPLIED

    def keepalive(self, stream: str, now_s: float) -> None:
        """The stream's source is alive but has no new goal (clutch open, failed solve):
        feed its watchdog; the goal stays where it is and an armed robot stays armed."""
        self.watchdogs[stream].feed(now_s)

    def update(self, now_s: float, check_watchdog: bool = True) -> np.ndarray:
        """Run the watchdog and advance the command to ``now_s`` [s]; returns the command [rad].

        ``check_watchdog`` False skips the staleness check: for updates made on the arrival
        of one stream's command, when the other streams' commands may still be in flight.
        The returned array is the guard's own buffer: copy it to keep it.
        """
        raw_dt_s = now_s - self._last_update_s
        if raw_dt_s > MAX_DT_S:
            self._grace_until_s = now_s + STALL_GRACE_S
            self.counters["stalls"] += 1
        dt_s = min(max(raw_dt_s, 0.0), MAX_DT_S)
        self._last_update_s = now_s
        if check_watchdog and now_s >= self._grace_until_s:
            self._check_watchdogs(now_s)
        if self.modes.mode is Mode.RUNNING:
            fraction = self.rearm_speed_fraction if self._catching_up else 1.0
            if self.rate.step(self.command_rad, self.goal_rad, dt_s, fraction):
                self.counters["rate_limited_steps"] += 1
            else:  # the command reached the goal: caught up
                self._catching_up = False
            self.limits.clamp(self.command_rad)  # last line: the command never leaves limits
        return self.command_rad

    def _check_watchdogs(self, now_s: float) -> None:
        mode = self.modes.mode
        if mode not in (Mode.RUNNING, Mode.HOLD):
            return
        worst, name = Staleness.FRESH, ""
        for stream, wd in self.watchdogs.items():
            level = wd.check(now_s)
            if level is Staleness.ESTOP or (level is Staleness.HOLD and worst is Staleness.FRESH):
                worst, name = level, stream
        if worst is Staleness.ESTOP:
            age = self.watchdogs[name].age_s(now_s)
            self.modes.handle(Event.DEAD, now_s, f"no {name} command for {age:.2f} s")
            self._freeze()
        elif worst is Staleness.HOLD and mode is Mode.RUNNING:
            age = self.watchdogs[name].age_s(now_s)
            self.modes.handle(Event.STALE, now_s, f"{name} commands stale for {age * 1e3:.0f} ms")
            self._freeze()

    def staleness_s(self, now_s: float) -> dict[str, float]:
        """Age of the newest command of each stream [s] (inf if none since arming)."""
        return {name: wd.age_s(now_s) for name, wd in self.watchdogs.items()}
