"""Exoskeleton driver against the simulated device on a virtual CAN bus, with a manual clock."""

import uuid

import can
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.can.exo_driver import DriverState, ExoDriver, ExoDriverParams
from common.can.exoskeleton import ExoCodec, ExoState, FaultCode, ForceCommand
from common.sim.exoskeleton import SimExoParams, SimExoskeleton

CODEC = ExoCodec()


class Rig:
    """Driver + device + a bus listener on one virtual bus, stepped by hand."""

    def __init__(self, driver_params=None, device_params=None):
        channel = f"exo-{uuid.uuid4().hex}"
        self.t = 0.0
        self.buses = [can.Bus(interface="virtual", channel=channel) for _ in range(3)]
        clock = lambda: self.t  # noqa: E731
        self.driver = ExoDriver(self.buses[0], driver_params, clock=clock)
        self.device = SimExoskeleton(self.buses[1], device_params, clock=clock)
        self.listener = self.buses[2]
        self.commands: list[tuple[float, np.ndarray]] = []

    def advance(self, duration_s, dt_s=0.001, feedback_n=None):
        end = self.t + duration_s
        while self.t < end - 1e-12:
            self.t += dt_s
            self.device.step()
            self._drain(self.driver)
            if feedback_n is not None:
                self.driver.set_target(feedback_n)
            self.driver.step()
            self._drain(self.device)
            self._listen()

    def _drain(self, node):
        while (msg := node.bus.recv(0.0)) is not None:
            node.handle_frame(msg)

    def _listen(self):
        while (msg := self.listener.recv(0.0)) is not None:
            frame = CODEC.decode(msg)
            if isinstance(frame, ForceCommand):
                self.commands.append((self.t, frame.force_n))

    def close(self):
        for b in self.buses:
            b.shutdown()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_commands_track_feedback_once_device_alive(rig):
    rig.advance(0.15, feedback_n=np.full(5, 1.5))
    assert rig.driver.state is DriverState.ACTIVE
    np.testing.assert_allclose(rig.commands[-1][1], np.full(5, 1.5), atol=0.002)
    np.testing.assert_allclose(rig.device.applied_n, np.full(5, 1.5), atol=0.1)


def test_no_feedback_means_zero_force(rig):
    rig.advance(0.2)
    assert rig.driver.state is DriverState.FEEDBACK_STALE
    assert rig.commands and all(np.all(c == 0.0) for _, c in rig.commands)


def test_feedback_stops_then_zero_force_within_timeout(rig):
    rig.advance(0.05, feedback_n=np.full(5, 1.0))
    t_stop = rig.t
    rig.advance(0.15)
    timeout = rig.driver.params.feedback_timeout_s
    late = [c for t, c in rig.commands if t > t_stop + timeout + 0.002]
    assert late and all(np.all(c == 0.0) for c in late)
    assert rig.driver.state is DriverState.FEEDBACK_STALE and rig.driver.state.is_fault


def test_silent_device_drives_zero_force_and_fault_within_heartbeat_timeout(rig):
    rig.advance(0.05, feedback_n=np.full(5, 1.2))
    rig.device.set_silent(True)
    t_silent = rig.t
    timeout = rig.driver.params.heartbeat_timeout_s
    period = CODEC.heartbeat_period_s
    rig.advance(timeout + 0.05, feedback_n=np.full(5, 1.2))
    assert rig.driver.state is DriverState.DEVICE_SILENT
    # the last heartbeat came at most one period before silence: fault by timeout + period
    late = [c for t, c in rig.commands if t > t_silent + timeout + period + 0.002]
    assert late and all(np.all(c == 0.0) for c in late)


def test_device_recovers_with_ramp_after_silence(rig):
    rig.advance(0.05, feedback_n=np.full(5, 1.2))
    rig.device.set_silent(True)
    rig.advance(0.2, feedback_n=np.full(5, 1.2))
    rig.device.set_silent(False)
    n0 = len(rig.commands)
    rig.advance(0.03, feedback_n=np.full(5, 1.2))
    assert rig.driver.state is DriverState.ACTIVE
    steps = np.diff([c[0] for _, c in rig.commands[n0 - 1 :]])
    rate = rig.driver.params.max_rate_n_per_s
    assert np.all(steps <= rate * 0.001 + CODEC.force_resolution_n + 1e-9)


def test_device_fault_latches_zero_until_cleared(rig):
    rig.advance(0.05, feedback_n=np.full(5, 1.2))
    rig.device.inject_fault(FaultCode.OVERCURRENT)
    rig.advance(0.01, feedback_n=np.full(5, 1.2))
    assert rig.driver.state is DriverState.DEVICE_FAULT
    assert rig.driver.last_fault_code == FaultCode.OVERCURRENT
    assert np.all(rig.commands[-1][1] == 0.0)
    rig.advance(0.05, feedback_n=np.full(5, 1.2))
    assert rig.driver.state is DriverState.DEVICE_FAULT  # latched
    rig.driver.clear_device_fault()
    rig.advance(0.05, feedback_n=np.full(5, 1.2))
    assert rig.device.state == ExoState.ACTIVE
    assert rig.driver.state is DriverState.ACTIVE


def test_feedback_above_limit_never_commanded_above_limit():
    r = Rig(driver_params=ExoDriverParams(max_rate_n_per_s=1e6))
    try:
        r.advance(0.05, feedback_n=np.array([50.0, 6.6, 6.5, 3.0, 0.0]))
        assert max(c.max() for _, c in r.commands) <= 6.5
        np.testing.assert_allclose(r.commands[-1][1], [6.5, 6.5, 6.5, 3.0, 0.0], atol=0.002)
        assert r.device.over_limit_commands == 0
    finally:
        r.close()


def test_rate_limit_bounds_every_step():
    r = Rig(driver_params=ExoDriverParams(max_rate_n_per_s=50.0))
    try:
        r.advance(0.02)
        r.advance(0.1, feedback_n=np.full(5, 2.0))
        forces = np.array([c for _, c in r.commands])
        times = np.array([t for t, _ in r.commands])
        ok = np.diff(times) > 0
        rate = np.abs(np.diff(forces[:, 0]))[ok] / np.diff(times)[ok]
        assert rate.max() <= 50.0 * 1.05 + CODEC.force_resolution_n / 0.001
        assert forces[-1, 0] == pytest.approx(2.0, abs=0.002)
    finally:
        r.close()


@pytest.mark.parametrize("bad", [[np.nan, 0, 0, 0, 0], [-1.0, 0, 0, 0, 0], [1.0] * 4])
def test_invalid_feedback_rejected_and_not_sent(rig, bad):
    rig.advance(0.05, feedback_n=np.full(5, 1.0))
    n = len(rig.commands)
    with pytest.raises(ValueError):
        rig.driver.set_target(np.array(bad))
    rig._listen()
    assert len(rig.commands) == n
    assert rig.driver.counters.feedback_rejected == 1


def test_keepalive_commands_flow_without_feedback_changes(rig):
    rig.advance(0.1)
    period = rig.driver.command_period_s
    times = np.array([t for t, _ in rig.commands])
    assert np.max(np.diff(times)) <= period + 0.0015


def test_device_applies_force_with_lag_and_limit():
    r = Rig(device_params=SimExoParams(time_constant_s=0.02, force_limit_n=3.0))
    try:
        r.advance(0.01, feedback_n=np.full(5, 0.0))
        r.advance(0.02, dt_s=0.001, feedback_n=np.full(5, 5.0))
        applied = r.device.applied_n[0]
        assert 0.0 < applied < 3.0  # still rising (lag), below the actuator limit
        r.advance(0.3, feedback_n=np.full(5, 5.0))
        assert r.device.applied_n[0] == pytest.approx(3.0, abs=0.01)
        assert r.device.max_applied_n <= 3.0 + 1e-9
    finally:
        r.close()


def test_device_zeroes_force_when_commands_stop():
    r = Rig()
    try:
        r.advance(0.05, feedback_n=np.full(5, 1.0))
        r.driver.bus = None  # driver gone: no more commands
        for _ in range(200):
            r.t += 0.001
            r.device.step()
        assert r.device.cmd_timeout and np.all(r.device.applied_n < 0.01)
    finally:
        r.close()


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0.0, 100.0), st.floats(1e-5, 0.02), st.booleans()),
        min_size=1,
        max_size=60,
    )
)
def test_commands_never_exceed_limit_or_rate(steps):
    """Any feedback sequence, any timing, heartbeats or not: the limits hold on every frame."""
    bus = can.Bus(interface="virtual", channel=f"exo-{uuid.uuid4().hex}")
    t = [0.0]
    params = ExoDriverParams(max_rate_n_per_s=100.0)
    driver = ExoDriver(bus, params, clock=lambda: t[0])
    status = CODEC.encode_status(ExoState.ACTIVE, 0, np.zeros(5))
    try:
        last = np.zeros(5)
        last_t = 0.0
        for target, dt, heartbeat in steps:
            t[0] += dt
            if heartbeat:
                driver.handle_frame(status)
            sent = driver.set_target(np.array([target, target / 2, 0.0, 6.5, 100.0]))
            assert np.all(sent <= 6.5) and np.all(sent >= 0.0)
            if driver.state is DriverState.ACTIVE and np.any(sent > 0):
                assert np.all(np.abs(sent - last) <= 100.0 * (t[0] - last_t) + 1e-9)
            last, last_t = sent, t[0]
    finally:
        bus.shutdown()
