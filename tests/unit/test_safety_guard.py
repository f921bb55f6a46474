"""The composed safety guard, driven with a fake clock: limits, ramps, watchdog, re-arming."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.safety import JointLimits, Mode, SafetyGuard, Verdict

N = 5
LOWER = np.array([-1.0, -1.0, 0.0, -0.5, -2.0])
UPPER = np.array([1.0, 1.0, 1.5, 0.5, 2.0])
SPEED = np.array([1.0, 1.0, 2.0, 2.0, 0.5])  # rad/s
STREAMS = {"arm": [0, 1], "hand": [2, 3, 4]}
DT = 0.002


def make_guard(q0=None, **kw) -> SafetyGuard:
    q0 = np.zeros(N) if q0 is None else np.asarray(q0, dtype=float)
    return SafetyGuard(JointLimits(LOWER, UPPER), SPEED, STREAMS, q0, now_s=0.0, **kw)


def run(guard: SafetyGuard, t0: float, t1: float, feed=None) -> float:
    """Step the guard from t0 to t1 every DT; ``feed(t)`` submits commands."""
    t = t0
    while t < t1 - 1e-12:
        t += DT
        if feed is not None:
            feed(t)
        guard.update(t)
    return t


def test_idle_ignores_commands():
    g = make_guard()
    assert g.submit("arm", np.array([0.5, 0.5]), 0.01) is Verdict.IGNORED
    g.update(0.02)
    np.testing.assert_array_equal(g.command_rad, np.zeros(N))


def test_arm_starts_from_the_measured_position():
    g = make_guard()
    measured = np.array([0.3, -0.2, 0.4, 0.1, 1.0])
    g.arm(measured, 1.0)
    assert g.mode is Mode.ARMED
    np.testing.assert_array_equal(g.command_rad, measured)
    g.submit("arm", np.array([0.3, -0.2]), 1.001)
    assert g.mode is Mode.RUNNING
    g.update(1.002)
    np.testing.assert_array_equal(g.command_rad, measured)  # no jump toward the old zero command


def test_first_command_after_arming_ramps_at_the_rearm_fraction():
    g = make_guard(rearm_speed_fraction=0.5)
    g.arm(np.zeros(N), 0.0)
    g.submit("arm", np.array([1.0, 0.0]), 0.0)
    g.update(0.01)
    assert g.command_rad[0] == pytest.approx(0.5 * 1.0 * 0.01)


def test_full_speed_once_caught_up():
    g = make_guard(rearm_speed_fraction=0.5)
    g.arm(np.zeros(N), 0.0)
    g.submit("arm", np.array([0.001, 0.0]), 0.0)
    t = run(g, 0.0, 0.01)
    g.submit("arm", np.array([1.0, 0.0]), t)
    before = g.command_rad[0]
    g.update(t + 0.01)
    assert g.command_rad[0] - before == pytest.approx(1.0 * 0.01)


def test_out_of_range_commands_are_clamped_to_limits():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    run(g, 0.0, 9.0, lambda t: g.submit("hand", np.array([9.0, -9.0, 9.0]), t))
    np.testing.assert_allclose(g.command_rad[2:], [1.5, -0.5, 2.0])
    assert g.counters["clamped_joints"] > 0


def test_non_finite_or_wrong_length_commands_are_rejected():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    assert g.submit("arm", np.array([np.nan, 0.0]), 0.001) is Verdict.REJECTED
    assert g.submit("arm", np.array([np.inf, 0.0]), 0.001) is Verdict.REJECTED
    assert g.submit("arm", np.zeros(3), 0.001) is Verdict.REJECTED
    assert g.mode is Mode.ARMED
    assert g.counters["rejected"] == 3
    assert np.isfinite(g.update(0.002)).all()


def test_hold_when_commands_stop():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    last = run(g, 0.0, 0.5, lambda t: g.submit("arm", np.array([0.1 * t, 0.0]), t))
    assert g.mode is Mode.RUNNING
    t = last
    while g.mode is Mode.RUNNING:
        t += DT
        g.update(t)
    assert g.mode is Mode.HOLD
    assert 0.1 < t - last <= 0.1 + DT + 1e-9
    frozen = g.command_rad.copy()
    run(g, t, t + 0.5)
    np.testing.assert_array_equal(g.command_rad, frozen)


def test_one_stale_stream_holds_the_whole_robot():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)

    def feed(t):
        g.submit("hand", np.array([0.5, 0.0, 0.0]), t)
        if t < 0.2:
            g.submit("arm", np.array([0.5, 0.0]), t)

    run(g, 0.0, 0.35, feed)
    assert g.mode is Mode.HOLD
    assert "arm" in g.reason


def test_estop_after_the_estop_timeout_and_no_jump_when_commands_resume():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    run(g, 0.0, 0.2, lambda t: g.submit("arm", np.array([0.2, 0.0]), t))
    t = run(g, 0.2, 1.25)
    assert g.mode is Mode.ESTOP
    frozen = g.command_rad.copy()
    # commands come back: still stopped, and arm is refused until reset
    t = run(g, t, t + 0.3, lambda t: g.submit("arm", np.array([-1.0, 1.0]), t))
    np.testing.assert_array_equal(g.command_rad, frozen)
    assert not g.arm(frozen, t).ok
    assert g.reset(t).mode is Mode.IDLE
    assert g.arm(frozen, t).mode is Mode.ARMED


def test_commands_returning_after_hold_move_only_after_arm():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    t = run(g, 0.0, 0.2, lambda t: g.submit("arm", np.array([0.1, 0.0]), t))
    t = run(g, t, t + 0.3)
    assert g.mode is Mode.HOLD
    frozen = g.command_rad.copy()
    t = run(g, t, t + 0.3, lambda t: g.submit("arm", np.array([0.9, 0.9]), t))
    assert g.mode is Mode.HOLD
    np.testing.assert_array_equal(g.command_rad, frozen)
    g.arm(frozen, t)
    t = run(g, t, t + 0.2, lambda t: g.submit("arm", np.array([0.9, 0.9]), t))
    assert g.mode is Mode.RUNNING
    assert g.command_rad[0] > frozen[0]


def test_control_hold_and_estop_freeze_the_command():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    t = run(g, 0.0, 0.05, lambda t: g.submit("arm", np.array([1.0, 1.0]), t))
    g.hold(t)
    frozen = g.command_rad.copy()
    run(g, t, t + 0.05, lambda t: g.submit("arm", np.array([1.0, 1.0]), t))
    np.testing.assert_array_equal(g.command_rad, frozen)
    g.arm(frozen, t + 0.05)
    t = run(g, t + 0.05, t + 0.1, lambda t: g.submit("arm", np.array([1.0, 1.0]), t))
    g.estop(t)
    frozen = g.command_rad.copy()
    run(g, t, t + 0.05, lambda t: g.submit("arm", np.array([1.0, 1.0]), t))
    np.testing.assert_array_equal(g.command_rad, frozen)
    assert g.mode is Mode.ESTOP


def test_stall_of_the_loop_is_not_one_big_step():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    g.submit("arm", np.array([1.0, 0.0]), 0.0)
    g.update(0.001)
    g.submit("arm", np.array([1.0, 0.0]), 0.05)  # loop stalled 50 ms; commands still fresh
    before = g.command_rad[0]
    g.update(0.05)
    assert g.command_rad[0] - before <= 0.5 * 1.0 * 0.02 + 1e-12


finite = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False)
anything = st.one_of(finite, st.just(np.nan), st.just(np.inf), st.just(-np.inf))


@settings(max_examples=60, deadline=None)
@given(cmds=st.lists(st.tuples(st.sampled_from(["arm", "hand"]), st.lists(anything, min_size=2,
                                                                          max_size=3),
                               st.floats(min_value=0.0, max_value=0.05)),
                     min_size=1, max_size=40))
def test_command_never_exceeds_limits_or_speed(cmds):
    g = make_guard(q0=np.array([0.9, -0.9, 1.4, 0.4, -1.9]))
    t = 0.0
    g.arm(g.command_rad.copy(), t)
    prev = g.command_rad.copy()
    for stream, values, gap in cmds:
        q = np.array(values)
        if q.size == len(STREAMS[stream]) or gap > 0.03:
            g.submit(stream, q, t)
        t += gap
        g.update(t)
        cmd = g.command_rad
        assert np.isfinite(cmd).all()
        assert (cmd >= LOWER).all() and (cmd <= UPPER).all()
        assert (np.abs(cmd - prev) <= SPEED * min(gap, 0.02) + 1e-12).all()
        prev = cmd.copy()


def test_keepalive_prevents_hold_without_moving():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    t = run(g, 0.0, 0.05, lambda t: g.submit("arm", np.array([0.02, 0.0]), t))
    reached = run(g, t, t + 0.05, lambda t: g.submit("arm", np.array([0.02, 0.0]), t))
    frozen = g.command_rad.copy()
    run(g, reached, reached + 0.5, lambda t: g.keepalive("arm", t))
    assert g.mode is Mode.RUNNING
    np.testing.assert_array_equal(g.command_rad, frozen)


def test_keepalive_alone_does_not_start_running():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    run(g, 0.0, 0.3, lambda t: g.keepalive("arm", t))
    assert g.mode is Mode.ARMED


def test_a_stall_of_the_driver_waits_briefly_for_queued_commands():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    t = run(g, 0.0, 0.2, lambda t: g.submit("arm", np.array([0.1, 0.0]), t))
    # The driver is not scheduled for 150 ms; commands sent meanwhile are still queued.
    t_wake = t + 0.15
    g.update(t_wake)
    assert g.mode is Mode.RUNNING  # no verdict before the queue has drained
    g.submit("arm", np.array([0.1, 0.0]), t_wake + 0.001)  # the backlog arrives
    run(g, t_wake, t_wake + 0.05)
    assert g.mode is Mode.RUNNING
    assert g.counters["stalls"] == 1


def test_a_stall_with_nothing_queued_still_holds_right_after_the_grace():
    g = make_guard()
    g.arm(np.zeros(N), 0.0)
    t = run(g, 0.0, 0.2, lambda t: g.submit("arm", np.array([0.1, 0.0]), t))
    t_wake = t + 0.15
    g.update(t_wake)
    t = t_wake
    while g.mode is Mode.RUNNING:
        t += DT
        g.update(t)
    assert g.mode is Mode.HOLD
    assert 0.01 <= t - t_wake <= 0.01 + DT + 1e-9


def test_robot_guard_takes_its_streams_and_timeouts_from_the_driver_config():
    from common.models import (
        HAND_MAPPER_JOINT_NAMES,
        ROBOT_JOINT_NAMES,
        SLAVE_ARM_JOINT_NAMES,
        joint_limits_rad,
        velocity_limits_rad_s,
    )
    from common.safety.robot_guard import ARM_STREAM, HAND_STREAM, robot_guard
    from common.service_configs import RobotDriverConfig

    cfg = RobotDriverConfig(hold_timeout_s=0.04, estop_timeout_s=0.5)
    q0 = np.zeros(len(ROBOT_JOINT_NAMES))
    g = robot_guard(cfg, joint_limits_rad(ROBOT_JOINT_NAMES),
                    velocity_limits_rad_s(ROBOT_JOINT_NAMES), q0, 0.0)
    names = np.array(ROBOT_JOINT_NAMES)
    assert list(names[g.streams[ARM_STREAM]]) == list(SLAVE_ARM_JOINT_NAMES)
    assert list(names[g.streams[HAND_STREAM]]) == list(HAND_MAPPER_JOINT_NAMES)
    g.arm(q0, 0.0)
    arm_q, hand_q = q0[g.streams[ARM_STREAM]], q0[g.streams[HAND_STREAM]]

    def feed(t):
        g.submit(ARM_STREAM, arm_q, t)
        g.submit(HAND_STREAM, hand_q, t)

    last = run(g, 0.0, 0.2, feed)
    assert g.mode is Mode.RUNNING
    run(g, last, last + 0.03)  # within the config's 40 ms, not the 100 ms default
    assert g.mode is Mode.RUNNING
    run(g, last + 0.03, last + 0.045)
    assert g.mode is Mode.HOLD
