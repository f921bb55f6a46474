"""Command watchdog: how stale is the newest valid command (fresh / hold / e-stop)."""

from __future__ import annotations

import math
from enum import StrEnum

from common.safety.errors import SafetyConfigError

HOLD_TIMEOUT_S = 0.1  # design.md: no fresh command for 100 ms -> hold position
ESTOP_TIMEOUT_S = 1.0  # design.md: no command for 1 s -> safe stop needing a re-arm


class Staleness(StrEnum):
    """How old the newest command is, relative to the two timeouts."""

    NEVER = "never"  # no command since the last reset
    FRESH = "fresh"
    HOLD = "hold"  # older than hold_timeout_s
    ESTOP = "estop"  # older than estop_timeout_s


class Watchdog:
    """Tracks the arrival time of the newest valid command on one stream.

    Time is passed in (``now_s``, a monotonic clock [s]) so tests drive it with a fake clock.

    Args:
        hold_timeout_s: age beyond which the stream counts as stale → hold [s].
        estop_timeout_s: age beyond which the stream counts as dead → e-stop [s].

    Raises:
        SafetyConfigError: unless 0 < hold_timeout_s < estop_timeout_s.
    """

    __slots__ = ("hold_timeout_s", "estop_timeout_s", "last_s")

    def __init__(self, hold_timeout_s: float = HOLD_TIMEOUT_S,
                 estop_timeout_s: float = ESTOP_TIMEOUT_S) -> None:
        if not 0.0 < hold_timeout_s < estop_timeout_s:
            raise SafetyConfigError(
                f"need 0 < hold_timeout_s < estop_timeout_s, got {hold_timeout_s} and "
                f"{estop_timeout_s}")
        self.hold_timeout_s = float(hold_timeout_s)
        self.estop_timeout_s = float(estop_timeout_s)
        self.last_s = -math.inf

    def feed(self, now_s: float) -> None:
        """A valid command arrived at ``now_s`` [s]."""
        self.last_s = now_s

    def reset(self) -> None:
        """Forget every command (after a re-arm, earlier commands must not count)."""
        self.last_s = -math.inf

    @property
    def seen(self) -> bool:
        """True once a command arrived since the last reset."""
        return self.last_s != -math.inf

    def age_s(self, now_s: float) -> float:
        """Age of the newest command [s]; inf if none."""
        return now_s - self.last_s

    def check(self, now_s: float) -> Staleness:
        """Classify the newest command's age at ``now_s`` [s]."""
        if not self.seen:
            return Staleness.NEVER
        age = now_s - self.last_s
        if age > self.estop_timeout_s:
            return Staleness.ESTOP
        if age > self.hold_timeout_s:
            return Staleness.HOLD
        return Staleness.FRESH
