"""Safety building blocks: joint limits, rate limits, the watchdog and the mode machine."""

import math

import numpy as np
import pytest

from common.safety import (
    Event,
    JointLimits,
    Mode,
    ModeMachine,
    RateLimiter,
    SafetyConfigError,
    Staleness,
    Watchdog,
)


def test_clamp_moves_out_of_range_joints_onto_the_limit():
    lim = JointLimits([-1.0, 0.0, -2.0], [1.0, 0.5, 2.0])
    q = np.array([3.0, -0.2, 1.0])
    assert lim.clamp(q) == 2
    np.testing.assert_array_equal(q, [1.0, 0.0, 1.0])


def test_clamp_margin_keeps_commands_inside_the_hard_limits():
    lim = JointLimits([-1.0], [1.0], margin_rad=0.01)
    q = np.array([1.0])
    lim.clamp(q)
    assert q[0] == pytest.approx(0.99)


def test_limits_refuse_inverted_pairs_naming_the_joint():
    with pytest.raises(SafetyConfigError, match="elbow"):
        JointLimits([0.0, 1.0], [1.0, 0.0], names=["shoulder", "elbow"])


def test_rate_limit_moves_at_most_max_speed_times_dt():
    rl = RateLimiter([1.0, 2.0, 10.0])
    cmd = np.zeros(3)
    assert rl.step(cmd, np.array([1.0, -1.0, 0.05]), 0.01)
    np.testing.assert_allclose(cmd, [0.01, -0.02, 0.05])


def test_rate_limit_reaches_goal_without_overshoot():
    rl = RateLimiter([1.0])
    cmd, goal = np.zeros(1), np.array([0.035])
    for _ in range(10):
        rl.step(cmd, goal, 0.01)
    assert cmd[0] == pytest.approx(0.035)
    assert not rl.step(cmd, goal, 0.01)


def test_rate_limit_scale_and_fraction_slow_it_down():
    rl = RateLimiter([2.0], scale=0.5)
    cmd = np.zeros(1)
    rl.step(cmd, np.array([1.0]), 0.1, fraction=0.5)
    assert cmd[0] == pytest.approx(0.05)


def test_rate_limit_ignores_a_clock_going_backwards():
    rl = RateLimiter([1.0])
    cmd = np.zeros(1)
    rl.step(cmd, np.array([1.0]), -0.5)
    assert cmd[0] == 0.0


def test_rate_limit_refuses_non_positive_speeds():
    with pytest.raises(SafetyConfigError):
        RateLimiter([1.0, 0.0])
    with pytest.raises(SafetyConfigError):
        RateLimiter([math.nan])


def test_watchdog_levels_follow_the_two_timeouts():
    wd = Watchdog(0.1, 1.0)
    assert wd.check(5.0) is Staleness.NEVER
    wd.feed(5.0)
    assert wd.check(5.1) is Staleness.FRESH
    assert wd.check(5.1001) is Staleness.HOLD
    assert wd.check(6.0) is Staleness.HOLD
    assert wd.check(6.0001) is Staleness.ESTOP
    wd.reset()
    assert wd.check(6.0) is Staleness.NEVER


def test_watchdog_needs_hold_before_estop():
    with pytest.raises(SafetyConfigError, match="hold_timeout_s < estop_timeout_s"):
        Watchdog(1.0, 0.5)


def test_mode_machine_full_cycle():
    mm = ModeMachine()
    steps = [(Event.ARM, Mode.ARMED), (Event.COMMAND, Mode.RUNNING), (Event.STALE, Mode.HOLD),
             (Event.COMMAND, Mode.HOLD), (Event.DEAD, Mode.ESTOP), (Event.RESET, Mode.IDLE),
             (Event.ARM, Mode.ARMED)]
    for t, (event, expected) in enumerate(steps):
        mm.handle(event, float(t))
        assert mm.mode is expected, f"after {event}"


def test_hold_needs_a_rearm_before_commands_move_the_robot():
    mm = ModeMachine(mode=Mode.HOLD)
    assert mm.handle(Event.COMMAND, 0.0).mode is Mode.HOLD
    assert mm.handle(Event.ARM, 0.0).mode is Mode.ARMED


def test_estop_is_latched_until_reset():
    mm = ModeMachine(mode=Mode.RUNNING)
    mm.handle(Event.ESTOP, 1.0, "test")
    tr = mm.handle(Event.ARM, 2.0)
    assert not tr.ok and mm.mode is Mode.ESTOP and "reset" in tr.message
    assert mm.handle(Event.HOLD, 2.0).mode is Mode.ESTOP
    assert mm.handle(Event.RESET, 3.0).mode is Mode.IDLE


def test_commands_never_leave_idle():
    mm = ModeMachine()
    for event in (Event.COMMAND, Event.STALE, Event.DEAD, Event.HOLD):
        mm.handle(event, 0.0)
        assert mm.mode is Mode.IDLE


def test_reset_refused_while_following_commands():
    mm = ModeMachine(mode=Mode.RUNNING)
    tr = mm.handle(Event.RESET, 0.0)
    assert not tr.ok and mm.mode is Mode.RUNNING and "hold" in tr.message


def test_every_mode_can_estop():
    for mode in Mode:
        mm = ModeMachine(mode=mode)
        assert mm.handle(Event.ESTOP, 0.0).mode is Mode.ESTOP
