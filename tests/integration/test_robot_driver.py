"""robot_driver as its own process over Zenoh: bad targets never push the robot past its
limits, the watchdog holds within 150 ms and nothing moves afterwards, returning commands
move the robot only after control/arm, and control/estop stops it (latched until reset)."""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
import pytest

from common.config import ZenohConfig
from common.messages import ArmTarget, FingertipForce, HandTarget, RobotState
from common.models import HAND_MAPPER_JOINT_NAMES, ROBOT_JOINT_NAMES, joint_limits_rad
from common.sim.robot_sim import HOME_SLAVE_ARM_Q_RAD
from common.transport import (
    MetricsRegistry,
    Publisher,
    call_control,
    collect_metrics,
    full_key,
    open_session,
)
from common.transport.session import close_session
from tests.conftest import free_port, wait_for

pytestmark = pytest.mark.integration

LOWER, UPPER = joint_limits_rad(ROBOT_JOINT_NAMES)
HOME_ARM = np.array(HOME_SLAVE_ARM_Q_RAD)
HAND_OPEN = np.zeros(len(HAND_MAPPER_JOINT_NAMES))
J = {n: i for i, n in enumerate(ROBOT_JOINT_NAMES)}
WRIST_PITCH = 7  # index in ArmTarget.q_rad (iiwa 1..7, wrist_pitch, wrist_yaw)
HOLD_BUDGET_S = 0.150
# Measured joints may pass the clamped command's limit a little: servo overshoot on the arm;
# on the hand, MuJoCo's soft joint limits give way when a fully closed hand jams its fingers
# into each other (the weak finger servos cannot pull them back exactly).
LIMIT_TOL_RAD = np.where(np.arange(len(ROBOT_JOINT_NAMES)) < 7, 0.02, 0.06)
# "does not move": joint drift bound while stopped; the hand's soft servos may still settle
# onto the held command by a few mrad after the hold begins (measured lag up to ~5 mrad)
STILL_RAD = np.where(np.arange(len(ROBOT_JOINT_NAMES)) < 7, 0.01, 0.02)


def moved_rad(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Per joint, the largest distance of ``q`` (one state or a row per state) from ``q_ref``."""
    return np.abs(np.atleast_2d(q) - q_ref).max(axis=0)


def is_still(q: np.ndarray, q_ref: np.ndarray) -> bool:
    return bool((moved_rad(q, q_ref) < STILL_RAD).all())


class Driver:
    """A robot_driver process plus this test's session on its loopback endpoint."""

    def __init__(self, processes, rig: str, *sets: str) -> None:
        self.rig = rig
        port = free_port()
        endpoint = f"tcp/127.0.0.1:{port}"
        # SCHED_FIFO where allowed (as on a robot's control computer): the watchdog timings
        # under test must not depend on what else loads this machine
        args = ["-m", "services.cli", "run", "robot_driver", "--rig", rig, "--mode", "peer",
                "--listen", endpoint, "--log-level", "warning", "--set", "realtime_priority=10"]
        for s in sets:
            args += ["--set", s]
        self.proc = processes.start([sys.executable, *args])
        self.session = open_session(ZenohConfig(mode="peer", connect=[endpoint]))
        self.states: list[tuple[int, RobotState]] = []  # (receive time [ns], state)
        self._lock = threading.Lock()
        self._sub = self.session.declare_subscriber(full_key(rig, "robot/state"), self._on_state)
        reg = MetricsRegistry()
        self.arm_pub = Publisher(self.session, full_key(rig, "robot/arm/target"), ArmTarget,
                                 reg, "arm")
        self.hand_pub = Publisher(self.session, full_key(rig, "robot/hand/target"), HandTarget,
                                  reg, "hand")
        wait_for(lambda: self.states or self.proc.poll() is not None, 30.0,
                 what="the first robot/state")
        assert self.proc.poll() is None, self.proc.stderr.read().decode()[-2000:]

    def _on_state(self, sample) -> None:
        t_ns = time.time_ns()
        msg = RobotState.decode(sample.payload.to_bytes())
        with self._lock:
            self.states.append((t_ns, msg))

    def latest(self) -> RobotState:
        with self._lock:
            return self.states[-1][1]

    def since(self, t_ns: int) -> list[tuple[int, RobotState]]:
        with self._lock:
            return [(t, s) for t, s in self.states if t >= t_ns]

    def control(self, action: str, **args):
        return call_control(self.session, self.rig, action, args, timeout_s=5.0)

    def send(self, arm_q: np.ndarray | None = None, hand_q: np.ndarray | None = None) -> None:
        if arm_q is not None:
            self.arm_pub.put(ArmTarget(q_rad=np.asarray(arm_q, dtype=float)))
        if hand_q is not None:
            self.hand_pub.put(HandTarget(q_rad=np.asarray(hand_q, dtype=float)))

    def stream(self, duration_s: float, arm_fn=None, hand_fn=None, rate_hz: float = 100.0,
               extra=None) -> int:
        """Publish targets at ``rate_hz`` for ``duration_s``; returns the last put's time [ns].

        ``self.max_gap_s`` is then the longest pause between two puts: a loaded machine may
        not schedule this process for longer than the hold timeout, and the driver then
        (rightly) holds.
        """
        t0 = time.monotonic()
        last_ns = 0
        k = 0
        max_gap_s = 0.0
        while (t := time.monotonic() - t0) < duration_s:
            self.send(arm_fn(t) if arm_fn else None, hand_fn(t) if hand_fn else None)
            if extra is not None:
                extra(k)
            now_ns = time.time_ns()
            if last_ns:
                max_gap_s = max(max_gap_s, (now_ns - last_ns) * 1e-9)
            last_ns = now_ns
            k += 1
            time.sleep(max(0.0, t0 + k / rate_hz - time.monotonic()))
        self.max_gap_s = max_gap_s
        return last_ns

    def close(self) -> None:
        self._sub.undeclare()
        close_session(self.session)


@pytest.fixture
def driver_factory(processes, rig):
    made: list[Driver] = []

    def make(*sets: str) -> Driver:
        d = Driver(processes, rig, *sets)
        made.append(d)
        return d

    yield make
    for d in made:
        d.close()


def q_of(states) -> np.ndarray:
    return np.array([s.q_rad for _, s in states])


# Tests that are not about the watchdog use a longer hold timeout: on a loaded 2-core machine
# a scheduling stall of the test's publisher must not turn into a (correct) hold there.
RELAXED = ("hold_timeout_s=0.5", "estop_timeout_s=3.0")


def test_bad_targets_never_move_the_robot_beyond_its_limits(driver_factory):
    d = driver_factory("auto_arm=true", *RELAXED)
    out_arm = HOME_ARM.copy()
    out_arm[3] = -6.0  # iiwa_joint_4, limit -120 deg
    out_arm[WRIST_PITCH] = -6.0  # limit -1.05 rad
    out_arm[8] = 6.0  # wrist_yaw, limit +0.35 rad
    out_hand = np.full(len(HAND_MAPPER_JOINT_NAMES), 6.0)
    nan_arm = HOME_ARM.copy()
    nan_arm[0] = np.nan
    beyond_schema = np.full(len(HAND_MAPPER_JOINT_NAMES), 50.0)  # outside the ±2π wire range
    key_arm = full_key(d.rig, "robot/arm/target")
    key_hand = full_key(d.rig, "robot/hand/target")

    def bad(k: int) -> None:
        d.session.put(key_arm, b"\x00\xff garbage \x13")  # raw bytes, not msgpack
        d.session.put(key_hand, b"\x93\x01\x02")  # msgpack, but not a map
        d.send(arm_q=nan_arm)
        d.hand_pub.put(HandTarget(q_rad=beyond_schema))
        if k % 10 == 0:
            wrong_len = ArmTarget(q_rad=np.full(12, 1.0))
            d.session.put(key_arm, wrong_len.stamped(k).encode())

    t0 = time.time_ns()
    d.stream(2.5, lambda t: out_arm, lambda t: out_hand, extra=bad)
    time.sleep(0.3)
    states = d.since(t0)
    q = q_of(states)
    assert len(q) > 200
    assert np.isfinite(q).all()
    over = np.maximum(q - (UPPER + LIMIT_TOL_RAD), 0) + np.maximum((LOWER - LIMIT_TOL_RAD) - q, 0)
    worst = int(np.argmax(over.max(axis=0)))
    assert over.max() == 0.0, (f"{ROBOT_JOINT_NAMES[worst]} left its limits by "
                               f"{over.max():.3f} rad")
    # The clamped targets were applied: the robot went to the limits it was pushed toward
    # (where nothing blocks it: a fully closed hand jams its fingers into each other).
    last = q[-1]
    modes = [(s.mode, s.reason) for _, s in states]
    assert last[J["iiwa_joint_4"]] < LOWER[J["iiwa_joint_4"]] + 0.05, sorted(set(modes))
    assert last[J["wrist_yaw"]] > UPPER[J["wrist_yaw"]] - 0.05
    assert last[J["index_mcp_flex"]] > 0.5
    assert states[-1][1].mode in ("running", "hold")
    # Every kind of bad sample was counted as rejected, by field.
    counters = collect_metrics(d.session, d.rig, 1.5)["robot_driver"].counters
    assert counters.get("robot/arm/target.rejected.<payload>", 0) > 0  # garbage bytes
    assert counters.get("robot/arm/target.rejected.q_rad", 0) > 0  # NaN, wrong length
    assert counters.get("robot/hand/target.rejected.<payload>", 0) > 0  # not a map
    assert counters.get("robot/hand/target.rejected.q_rad", 0) > 0  # beyond ±2π


def test_hold_when_arm_commands_stop_and_robot_stays_still(driver_factory):
    """As if arm_mapper were killed: arm targets stop, hand targets keep coming."""
    d = driver_factory("auto_arm=true")

    def arm(t: float) -> np.ndarray:
        q = HOME_ARM.copy()
        q[6] += 0.15 * np.sin(2.0 * t)  # iiwa_joint_7 swings slowly
        q[WRIST_PITCH] += 0.1 * t
        return q

    def hand(t: float) -> np.ndarray:
        return HAND_OPEN + 0.3 * min(t, 1.0)  # the hand keeps closing

    hand_gap_s = [0.0]

    def hand_stream() -> None:
        t0 = time.monotonic()
        prev = t0
        while (now := time.monotonic()) - t0 < 3.0:
            d.send(hand_q=hand(now - t0))
            hand_gap_s[0] = max(hand_gap_s[0], now - prev)
            prev = now
            time.sleep(0.01)

    for attempt in range(3):  # a trial is void when this process stalled past the timeout
        if attempt:
            d.control("reset")
            d.control("arm")
        hand_gap_s[0] = 0.0
        stalls_before = _driver_stalls(d)
        hand_thread = threading.Thread(target=hand_stream)
        hand_thread.start()
        try:
            t_start = time.time_ns()
            last_ns = d.stream(0.8, arm, None)
            stalled = max(d.max_gap_s, hand_gap_s[0]) > 0.08
            early = [s for _, s in d.since(t_start) if s.t_ns < last_ns and s.mode == "hold"]
            if early and stalled:
                continue
            assert not early, f"hold while commands were flowing: {early[0].reason}"
            wait_for(lambda: d.latest().mode == "hold", 1.0, 0.005, "hold")
            if hand_gap_s[0] > 0.08:
                continue
            if not _hold_in_budget(d, last_ns) and _driver_stalls(d) > stalls_before:
                continue  # the driver itself was not scheduled on time: void, as above
            _check_hold_and_stillness(d, last_ns)
            return
        finally:
            hand_thread.join()
    pytest.skip("this process or the driver was not scheduled on time in 3 trials: machine "
                "overloaded")


def _driver_stalls(d: Driver) -> int:
    """The driver's count of waits for its next control tick the OS overslept by > 25 ms
    (a loaded machine; a tick the driver itself ran long is an overrun, not counted here)."""
    m = collect_metrics(d.session, d.rig, 1.2).get("robot_driver")  # > one metrics period
    return m.counters.get("tick.stalls", 0) if m else 0


def _first_hold(d: Driver, last_ns: int):
    return next((t, s) for t, s in d.since(last_ns) if s.mode == "hold")


def _hold_in_budget(d: Driver, last_ns: int) -> bool:
    return (_first_hold(d, last_ns)[1].t_ns - last_ns) * 1e-9 <= HOLD_BUDGET_S


def _check_hold_and_stillness(d: Driver, last_ns: int) -> None:
    first_hold = _first_hold(d, last_ns)
    # The driver's publish time of that state (same machine clock): what the driver did, not
    # when this (possibly descheduled) test process got to read it.
    latency_s = (first_hold[1].t_ns - last_ns) * 1e-9
    assert latency_s <= HOLD_BUDGET_S, (
        f"hold published {latency_s * 1e3:.0f} ms after the last command (received here "
        f"after {(first_hold[0] - last_ns) * 1e-6:.0f} ms)")
    assert "arm commands stale" in first_hold[1].reason
    time.sleep(0.6)
    after = q_of(d.since(first_hold[0]))
    drift = moved_rad(after, first_hold[1].q_rad)
    assert is_still(after, first_hold[1].q_rad), f"robot moved {drift.max():.4f} rad in hold"
    # ... and past the e-stop timeout it latches an e-stop, still without moving.
    wait_for(lambda: d.latest().mode == "estop", 1.5, 0.01, "estop")
    assert is_still(d.latest().q_rad, first_hold[1].q_rad)
    reply = d.control("arm")
    assert not reply.ok and reply.mode == "estop"


def test_commands_returning_after_hold_move_only_after_arm(driver_factory):
    d = driver_factory("auto_arm=true")
    d.stream(0.4, lambda t: HOME_ARM, lambda t: HAND_OPEN)
    wait_for(lambda: d.latest().mode == "hold", 1.0, 0.005, "hold")
    q_hold = d.latest().q_rad.copy()
    moved = HOME_ARM.copy()
    moved[WRIST_PITCH] += 0.4
    t_resume = time.time_ns()
    d.stream(0.5, lambda t: moved, lambda t: HAND_OPEN)  # ends before the 1 s e-stop timeout
    resumed = d.since(t_resume)
    assert all(s.mode == "hold" for _, s in resumed)
    assert is_still(q_of(resumed), q_hold)
    t_arm = time.time_ns()
    reply = d.control("arm")
    assert reply.ok and reply.mode == "armed", reply.message
    d.stream(0.6, lambda t: moved, lambda t: HAND_OPEN)
    after_arm = d.since(t_arm)
    assert "running" in {s.mode for _, s in after_arm}
    assert q_of(after_arm)[:, J["wrist_pitch"]].max() - q_hold[J["wrist_pitch"]] > 0.2
    st = d.latest()
    assert st.applied_t_ns > 0 and st.src_t_ns > 0


def test_starts_idle_and_ignores_commands_until_armed(driver_factory):
    d = driver_factory(*RELAXED)
    assert d.latest().mode == "idle"
    q0 = d.latest().q_rad.copy()
    moved = HOME_ARM.copy()
    moved[WRIST_PITCH] += 0.4
    t0 = time.time_ns()
    d.stream(0.3, lambda t: moved)
    assert all(s.mode == "idle" for _, s in d.since(t0))
    assert is_still(d.latest().q_rad, q0)
    t_arm = time.time_ns()
    assert d.control("arm").mode == "armed"
    d.stream(0.5, lambda t: moved)
    assert "running" in {s.mode for _, s in d.since(t_arm)}
    assert d.latest().q_rad[J["wrist_pitch"]] - q0[J["wrist_pitch"]] > 0.15


def test_control_estop_stops_the_robot_until_reset_and_arm(driver_factory):
    d = driver_factory("auto_arm=true", *RELAXED)

    def sweep(t: float) -> np.ndarray:
        q = HOME_ARM.copy()
        q[WRIST_PITCH] += 0.8 * t
        return q

    sent = threading.Thread(target=lambda: d.stream(3.0, sweep, lambda t: HAND_OPEN))
    sent.start()
    try:
        time.sleep(0.5)
        assert d.latest().mode == "running"
        reply = d.control("estop")
        assert reply.ok and reply.mode == "estop"
        t_stop = time.time_ns()
        time.sleep(0.1)
        q_stop = d.latest().q_rad.copy()
        time.sleep(0.5)  # commands keep coming: the robot must not follow them
        later = d.since(t_stop + 100_000_000)
        assert all(s.mode == "estop" for _, s in later)
        assert is_still(q_of(later), q_stop)
        assert not d.control("arm").ok
        assert d.control("reset").mode == "idle"
        assert d.control("arm").mode == "armed"
        time.sleep(0.3)
        assert d.latest().mode == "running"
    finally:
        sent.join()


def test_state_and_force_rates_and_scene(driver_factory):
    d = driver_factory("auto_arm=true", *RELAXED)
    got = {"force": [], "scene": []}

    def on_force(sample):
        got["force"].append(FingertipForce.decode(sample.payload.to_bytes()))

    def on_scene(sample):
        from common.messages import SceneState
        got["scene"].append(SceneState.decode(sample.payload.to_bytes()))

    subs = [d.session.declare_subscriber(full_key(d.rig, "robot/fingertip_force"), on_force),
            d.session.declare_subscriber(full_key(d.rig, "robot/scene"), on_scene)]
    t0 = time.time_ns()
    time.sleep(2.0)
    for s in subs:
        s.undeclare()

    def rate_hz(msgs) -> float:
        """The publisher's own rate: sequence numbers over its publish times (what this
        process received late or not at all does not count against it)."""
        return (msgs[-1].seq - msgs[0].seq) / ((msgs[-1].t_ns - msgs[0].t_ns) * 1e-9)

    state_hz = rate_hz([s for _, s in d.since(t0)])
    force_hz = rate_hz(got["force"])
    print(f"robot/state {state_hz:.1f} Hz, robot/fingertip_force {force_hz:.1f} Hz")
    assert state_hz >= 100 * 0.95, f"robot/state at {state_hz:.0f} Hz"
    assert force_hz >= 200 * 0.95, f"robot/fingertip_force at {force_hz:.0f} Hz"
    assert got["force"][-1].forces_n.shape == (15,)
    scene = got["scene"][-1]
    assert scene.names == ["table", "bottle"]
    bottle = np.asarray(scene.poses).reshape(-1, 7)[1]
    assert 0.05 < bottle[2] < 0.15  # standing on the table top (z = 0)
    reply = d.control("scene_reset", seed=3)
    assert reply.ok and "bottle" in reply.message
    assert not d.control("scene_reset", seed=-1).ok
    assert not d.control("scene_reset", home=True).ok  # armed: no teleporting
    d.control("hold")
    assert d.control("scene_reset", seed=0, home=True).ok
