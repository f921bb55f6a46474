"""The robot's mode machine: idle / armed / running / hold / estop, explicit transitions.

::

    idle --arm--> armed --first fresh command--> running
    running --commands stale (hold timeout)--> hold --stale (e-stop timeout)--> estop
    armed|running --control/hold--> hold
    hold --arm--> armed          (commands returning after a hold do NOT move the robot)
    any --control/estop--> estop
    estop|hold --reset--> idle   (estop is latched: arm is refused until a reset)

Hold needs a re-arm rather than resuming by itself: after a gap the operator's pose and the
robot's may disagree, and the person must acknowledge before the robot follows again.
"""

from __future__ import annotations

from enum import StrEnum
from typing import NamedTuple


class Mode(StrEnum):
    """Robot driver modes (the wire strings of ``RobotState.mode``)."""

    IDLE = "idle"  # not following commands; position held
    ARMED = "armed"  # ready: the first fresh command starts motion
    RUNNING = "running"  # following commands through limits and rate limits
    HOLD = "hold"  # position held; needs control/arm to follow again
    ESTOP = "estop"  # safe stop, latched; needs control/reset, then control/arm


class Event(StrEnum):
    """What can happen to the mode machine."""

    ARM = "arm"  # control/arm
    COMMAND = "command"  # a fresh, valid command arrived after arming
    STALE = "stale"  # a command stream is older than the hold timeout
    DEAD = "dead"  # a command stream is older than the e-stop timeout
    HOLD = "hold"  # control/hold
    ESTOP = "estop"  # control/estop
    RESET = "reset"  # control/reset


class Transition(NamedTuple):
    """Result of one event: ``ok`` False means refused (the mode is unchanged)."""

    ok: bool
    previous: Mode
    mode: Mode
    message: str

    @property
    def changed(self) -> bool:
        return self.previous is not self.mode


_M, _E = Mode, Event
#: (mode, event) -> next mode. A pair that is absent leaves the mode unchanged: refused for
#: control events (see _REFUSALS), silently ignored for command/watchdog events.
TRANSITIONS: dict[tuple[Mode, Event], Mode] = {
    (_M.IDLE, _E.ARM): _M.ARMED,
    (_M.ARMED, _E.ARM): _M.ARMED,
    (_M.HOLD, _E.ARM): _M.ARMED,
    (_M.RUNNING, _E.ARM): _M.RUNNING,
    (_M.ARMED, _E.COMMAND): _M.RUNNING,
    (_M.RUNNING, _E.COMMAND): _M.RUNNING,
    (_M.RUNNING, _E.STALE): _M.HOLD,
    (_M.RUNNING, _E.DEAD): _M.ESTOP,
    (_M.HOLD, _E.DEAD): _M.ESTOP,
    (_M.IDLE, _E.HOLD): _M.IDLE,
    (_M.ARMED, _E.HOLD): _M.HOLD,
    (_M.RUNNING, _E.HOLD): _M.HOLD,
    (_M.HOLD, _E.HOLD): _M.HOLD,
    (_M.ESTOP, _E.HOLD): _M.ESTOP,
    **{(m, _E.ESTOP): _M.ESTOP for m in Mode},
    (_M.ESTOP, _E.RESET): _M.IDLE,
    (_M.HOLD, _E.RESET): _M.IDLE,
    (_M.IDLE, _E.RESET): _M.IDLE,
}

_REFUSALS: dict[tuple[Mode, Event], str] = {
    (_M.ESTOP, _E.ARM): "e-stop is latched: call control/reset, then control/arm",
    (_M.ARMED, _E.RESET): "armed: call control/hold (or control/estop) before control/reset",
    (_M.RUNNING, _E.RESET): "running: call control/hold (or control/estop) before "
                            "control/reset",
}


class ModeMachine:
    """Holds the current mode, why it was entered and when (``since_s``, monotonic [s])."""

    def __init__(self, now_s: float = 0.0, mode: Mode = Mode.IDLE) -> None:
        self.mode = mode
        self.reason = "startup"
        self.since_s = now_s
        self.transitions = 0

    def handle(self, event: Event, now_s: float, reason: str = "") -> Transition:
        """Apply ``event`` at ``now_s`` [s]; returns what happened (never raises)."""
        before = self.mode
        after = TRANSITIONS.get((before, event))
        if after is None:
            message = _REFUSALS.get((before, event), f"{event.value} ignored in {before.value}")
            return Transition(False, before, before, message)
        if after is not before:
            self.mode = after
            self.reason = reason or event.value
            self.since_s = now_s
            self.transitions += 1
        message = (f"{before.value} -> {after.value}" if after is not before
                   else f"{after.value} (unchanged)")
        return Transition(True, before, after, message)
