"""Safety layer: joint limits, rate limits, command watchdog, mode machine, and the guard
composing them (robot side); exoskeleton force limits (operator side)."""

from common.safety.errors import SafetyConfigError
from common.safety.guard import SafetyGuard, Verdict
from common.safety.limits import JointLimits
from common.safety.modes import Event, Mode, ModeMachine, Transition
from common.safety.rate_limit import RateLimiter
from common.safety.watchdog import ESTOP_TIMEOUT_S, HOLD_TIMEOUT_S, Staleness, Watchdog

__all__ = [
    "ESTOP_TIMEOUT_S", "HOLD_TIMEOUT_S", "Event", "JointLimits", "Mode", "ModeMachine",
    "RateLimiter", "SafetyConfigError", "SafetyGuard", "Staleness", "Transition", "Verdict",
    "Watchdog",
]
