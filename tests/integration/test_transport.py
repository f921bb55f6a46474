"""Services as separate processes exchanging messages through a router process."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time

import msgpack
import numpy as np
import pytest

from common.config import ZenohConfig
from common.fastpath import compiled
from common.messages import ImuSample
from common.transport import Node, alive_services, open_session
from tests.conftest import free_port, wait_for

pytestmark = pytest.mark.integration


@pytest.fixture
def router(processes, rig):
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    processes.teleop("run", "router", "--rig", rig, "--listen", endpoint, "--log-level", "warning")
    return endpoint


def _echo(processes, rig, router_ep):
    return processes.start([sys.executable, "-m", "benchmarks.transport", "--role", "echo-project",
                            "--rig", rig, "--mode", "client", "--connect", router_ep])


def _client(router_ep):
    return open_session(ZenohConfig(mode="client", connect=[router_ep]), None)


@pytest.fixture
def echo_client(processes, rig, router):
    """An echo service behind the router, and this test's session, ping publisher and pongs."""
    _echo(processes, rig, router)
    session = _client(router)
    node = Node(session, rig, "test_client")
    got: list[ImuSample] = []
    node.subscriber("bench/pong", ImuSample, got.append)
    pub = node.publisher("bench/ping", ImuSample)
    yield session, pub, got
    node.close()
    session.close()


def test_two_processes_exchange_messages_through_a_router(echo_client):
    _, pub, got = echo_client
    q = np.array([0.5, 0.5, 0.5, 0.5])
    wait_for(lambda: (pub.put(ImuSample(hand_quat=q), src_t_ns=42), got)[1], 15,
             period_s=0.1, what="an echoed sample")
    assert got[0].src_t_ns == 42  # carried through the other process
    np.testing.assert_allclose(got[0].hand_quat, q)


def test_bad_samples_are_counted_and_dropped_by_the_receiver(echo_client, rig, router):
    session, pub, got = echo_client
    raw = session.declare_publisher(f"teleop/{rig}/bench/ping")
    wait_for(lambda: (pub.put(ImuSample()), got)[1], 15, period_s=0.1, what="echo up")
    time.sleep(0.3)  # let echoes of the warm-up samples drain
    n_before = len(got)
    bad = ImuSample().stamped(1).to_dict()
    bad["hand_quat"] = [float("nan"), 0.0, 0.0, 0.0]
    for payload in (b"garbage", msgpack.packb(bad)):
        raw.put(payload)
    time.sleep(0.5)
    assert len(got) == n_before  # nothing echoed for the bad ones
    result = subprocess.run(
        [sys.executable, "-m", "services.cli", "status", "--rig", rig, "--mode", "client",
         "--connect", router, "--json", "--listen-s", "1.5"],
        capture_output=True, text=True, timeout=30)
    status = json.loads(result.stdout)
    counters = status["services"]["bench_echo"]["counters"]
    assert counters["bench/ping.rejected"] == 2
    assert counters["bench/ping.rejected.hand_quat"] == 1
    assert counters["bench/ping.rejected.<payload>"] == 1


def test_status_shows_a_service_appear_and_disappear(processes, rig, router):
    session = _client(router)
    try:
        assert "bench_echo" not in alive_services(session, rig)
        echo = _echo(processes, rig, router)
        wait_for(lambda: "bench_echo" in alive_services(session, rig), 15, period_s=0.2,
                 what="bench_echo to appear")
        out = subprocess.run(
            [sys.executable, "-m", "services.cli", "status", "--rig", rig, "--mode", "client",
             "--connect", router, "--listen-s", "2.5"],  # > 2 metrics periods of 1 s
            capture_output=True, text=True, timeout=30).stdout
        assert "bench_echo" in out and "alive" in out
        hot_path = "python" if compiled is None else "compiled"
        assert f"hot_path={hot_path}" in out  # which path the service runs, from its metrics
        echo.send_signal(signal.SIGTERM)
        echo.wait(5)
        wait_for(lambda: "bench_echo" not in alive_services(session, rig), 5, period_s=0.1,
                 what="bench_echo to disappear")
    finally:
        session.close()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_a_service_within_two_seconds(processes, rig, router, sig):
    session = _client(router)
    try:
        echo = _echo(processes, rig, router)
        wait_for(lambda: "bench_echo" in alive_services(session, rig), 15, period_s=0.2,
                 what="bench_echo to start")
        t0 = time.monotonic()
        echo.send_signal(sig)
        echo.wait(5)
        elapsed_s = time.monotonic() - t0
        assert elapsed_s < 2.0
        assert echo.returncode == 0
    finally:
        session.close()


def test_router_itself_stops_on_sigterm_within_two_seconds(processes, rig):
    port = free_port()
    proc = processes.teleop("run", "router", "--rig", rig, "--listen", f"tcp/127.0.0.1:{port}")
    session = open_session(ZenohConfig(mode="client", connect=[f"tcp/127.0.0.1:{port}"]), None)
    try:
        wait_for(lambda: "router" in alive_services(session, rig), 15, what="router up")
    finally:
        session.close()
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    proc.wait(5)
    assert time.monotonic() - t0 < 2.0


def test_teleop_echo_prints_decoded_messages(processes, rig, router):
    echo_proc = processes.teleop("echo", "operator/imu", "--rig", rig, "--mode", "client",
                                 "--connect", router, "--count", "1", stdout=subprocess.PIPE)
    session = _client(router)
    node = Node(session, rig, "test_client")
    pub = node.publisher("operator/imu", ImuSample)
    stop = threading.Event()

    def spam() -> None:
        while not stop.is_set():
            pub.put(ImuSample())
            time.sleep(0.05)

    t = threading.Thread(target=spam, daemon=True)
    t.start()
    try:
        out, _ = echo_proc.communicate(timeout=20)
        line = json.loads(out.decode().strip().splitlines()[0])
        assert line["key"] == "operator/imu" and line["hand_quat"] == [1.0, 0.0, 0.0, 0.0]
    finally:
        stop.set()
        t.join()
        node.close()
        session.close()




def test_after_close_inputs_no_handler_runs_and_publishers_still_send(router, rig):
    """What the runtime does before a service's teardown."""
    session, watcher = _client(router), _client(router)
    try:
        node = Node(session, rig, "closing")
        seen: list[int] = []
        node.subscriber("operator/imu", ImuSample, lambda m: seen.append(m.seq))
        out = node.publisher("robot/state_probe", ImuSample)
        sent_after: list[int] = []
        watcher.declare_subscriber(f"teleop/{rig}/robot/state_probe",
                                   lambda s: sent_after.append(1))
        feeder = watcher.declare_publisher(f"teleop/{rig}/operator/imu")
        payload = ImuSample().stamped(1).encode()
        wait_for(lambda: feeder.put(payload) or seen, 10.0, what="the subscriber")
        node.close_inputs()
        time.sleep(0.2)  # anything in flight lands
        n_before = len(seen)
        for _ in range(20):
            feeder.put(payload)
            time.sleep(0.01)
        time.sleep(0.3)
        assert len(seen) == n_before  # no handler after close_inputs
        wait_for(lambda: out.put(ImuSample()) or sent_after, 10.0, what="a publish after it")
        node.close()
    finally:
        session.close()
        watcher.close()
