"""Force feedback path as separate processes: robot/fingertip_force -> force_mapper (eq 9) ->
operator/feedback -> exoskeleton_driver -> EXO_FORCE_CMD on a udp_multicast CAN bus, with the
simulated exoskeleton as its own process on that bus.

Everything runs in a throw-away network namespace (its loopback carries the multicast CAN
bus and the Zenoh mesh); tests/integration/force_agent.py publishes and listens in there for
the test. Frames are decoded here with plain cantools from the DBC file.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cantools
import numpy as np
import pytest

from benchmarks.force import ForceChain
from common.can.exoskeleton import DBC_PATH
from common.can.netns import MulticastNetns, netns_unavailable_reason

pytestmark = [pytest.mark.integration, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
DB = cantools.database.load_file(str(DBC_PATH))
CMD = DB.get_message_by_name("EXO_FORCE_CMD")
STATUS = DB.get_message_by_name("EXO_STATUS")
TIPS = ("Thumb", "Index", "Middle", "Ring", "Little")
HALF_QUANTUM_N = 0.001 + 1e-9  # EXO_FORCE_CMD resolution is 0.002 N
# Timeouts of the chain under test: twice the defaults, so that a starved process on a
# shared 2-core machine does not trip a watchdog in the tests that check steady values.
HEARTBEAT_TIMEOUT_S = 0.2
FEEDBACK_TIMEOUT_S = 0.2
DRIVER_SETS = [f"driver.heartbeat_timeout_s={HEARTBEAT_TIMEOUT_S}",
               f"driver.feedback_timeout_s={FEEDBACK_TIMEOUT_S}"]
MAPPER_SETS = [f"force_law.stale_timeout_s={FEEDBACK_TIMEOUT_S}"]
SCHED_SLACK_S = 0.1  # allow for process scheduling on a loaded machine


def eq9(f_r: np.ndarray) -> np.ndarray:
    return np.clip(2.0 * (1.0 - np.exp(-0.5 * f_r)), 0.0, 6.5)


class Agent:
    """JSON-line client of force_agent.py running inside the namespace."""

    def __init__(self, ns: MulticastNetns, log_path: Path) -> None:
        env = dict(os.environ, PYTHONPATH=str(REPO))
        self.log = open(log_path, "wb")  # noqa: SIM115 (closed in close())
        self.proc = subprocess.Popen(
            ns.wrap([sys.executable, str(REPO / "tests/integration/force_agent.py")]),
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log, text=True,
            env=env, cwd=str(REPO))
        first = self.proc.stdout.readline()
        if not first:
            raise RuntimeError(f"force agent did not start; see {log_path}")

    def call(self, op: str, **kw):
        self.proc.stdin.write(json.dumps({"op": op, **kw}) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError("force agent died")
        return json.loads(line)["reply"]

    def commands(self, clear: bool = True) -> list[tuple[float, np.ndarray]]:
        """EXO_FORCE_CMD frames on the bus, decoded with plain cantools: (t_s, forces [N])."""
        return self.split(self.call("frames", clear=clear))[0]

    @staticmethod
    def split(raw) -> tuple[list[tuple[float, np.ndarray]], list[tuple[float, np.ndarray]]]:
        """(commands, heartbeats): (t_s, commanded forces [N]) and (t_s, measured forces [N])."""
        commands, heartbeats = [], []
        for t, frame_id, data in raw:
            if frame_id == CMD.frame_id:
                d = CMD.decode(bytes.fromhex(data))
                commands.append((t, np.array([d[f"{tip}_Force_Cmd"] for tip in TIPS])))
            elif frame_id == STATUS.frame_id:
                d = STATUS.decode(bytes.fromhex(data))
                heartbeats.append((t, np.array([d[f"{tip}_Force_Meas"] for tip in TIPS])))
        return commands, heartbeats

    def close(self) -> None:
        self.proc.stdin.close()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()


def wait_for(predicate, timeout_s: float = 10.0, period_s: float = 0.05):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(period_s)
    raise AssertionError(f"condition not met within {timeout_s} s")


def forces_along(magnitudes_n) -> list[float]:
    """15 floats: each tip's force of the given magnitude, in a different direction."""
    dirs = np.array([[0, 0, 1], [0.6, 0, -0.8], [0, -1, 0], [0.48, 0.6, 0.64], [-1, 0, 0]])
    return (dirs * np.asarray(magnitudes_n, dtype=float)[:, None]).ravel().tolist()


@pytest.fixture(scope="module")
def netns():
    reason = netns_unavailable_reason()
    if reason is not None:
        pytest.skip(reason)
    with MulticastNetns(prefix="test-force") as ns:
        yield ns


def _start(netns, log_dir: Path, **chain_kw):
    chain = ForceChain(netns.wrap, log_dir, **chain_kw).__enter__()
    try:
        agent = Agent(netns, log_dir / "agent.log")
    except Exception:
        chain.stop()
        raise
    return chain, agent


@pytest.fixture(scope="module")
def rig(netns, tmp_path_factory):
    chain, agent = _start(netns, tmp_path_factory.mktemp("force-chain"),
                          driver_sets=DRIVER_SETS, mapper_sets=MAPPER_SETS)
    try:
        # Up when a streamed force comes back as a non-zero command.
        agent.call("stream", forces_n=forces_along([1.0] * 5), rate_hz=200)
        wait_for(lambda: any(c.max() > 0 for _, c in agent.commands()), timeout_s=30)
        agent.call("stop_stream")
        yield chain, agent
    finally:
        agent.close()
        chain.stop()


def settle(agent: Agent, forces_n: list[float], duration_s: float = 0.5,
           window_s: float = 0.3, min_frames: int = 20):
    """Stream forces for a while; return the frames of the last window_s.

    Waits longer (up to 5 s) while a starved host delivers fewer than min_frames in it.
    """
    agent.commands()
    agent.call("stream", forces_n=forces_n, rate_hz=200)
    time.sleep(duration_s)
    frames = agent.commands()
    deadline = time.monotonic() + 5.0
    while True:
        tail = [(t, c) for t, c in frames if frames and t > frames[-1][0] - window_s]
        if len(tail) >= min_frames or time.monotonic() > deadline:
            return tail
        time.sleep(0.2)
        frames += agent.commands()


def assert_steady_at(frames, expected_n: np.ndarray, min_hits: int = 10) -> None:
    """Frames sit at expected_n (half a quantum) and never above it.

    A frame below is allowed: a starved process can trip a watchdog (zero, then a ramp).
    """
    hits = [c for _, c in frames if np.all(np.abs(c - expected_n) <= HALF_QUANTUM_N)]
    assert len(hits) >= min_hits, f"{len(hits)} of {len(frames)} frames at {expected_n}"
    for _, c in frames:
        assert np.all(c <= expected_n + HALF_QUANTUM_N), f"{c} above {expected_n}"


def test_force_arrives_on_can_as_eq9_value(rig):
    chain, agent = rig
    magnitudes = np.array([0.3, 1.0, 2.0, 4.0, 8.0])
    tail = settle(agent, forces_along(magnitudes))
    time.sleep(0.05)
    _, heartbeats = agent.split(agent.call("frames", clear=True))
    agent.call("stop_stream")
    assert_steady_at(tail, eq9(magnitudes))
    np.testing.assert_allclose(agent.call("feedback"), eq9(magnitudes), rtol=1e-9)
    src_t_ns, ours = agent.call("feedback_src")
    assert ours, f"feedback src_t_ns {src_t_ns} is not the capture time of a published force"
    # the simulated exoskeleton applies it (its heartbeat reports 0.01 N steps, 20 ms lag)
    assert any(np.allclose(m, eq9(magnitudes), atol=0.006) for _, m in heartbeats), heartbeats


def test_forces_beyond_law_range_never_exceed_limit(rig):
    chain, agent = rig
    tail = settle(agent, forces_along([1000.0] * 5))  # FingertipForce's largest value
    agent.call("put", key="operator/feedback", type="FingertipFeedback",
               fields={"forces_n": [7.0] * 5})  # above the exoskeleton: must be dropped
    time.sleep(0.1)
    later = agent.commands()
    agent.call("stop_stream")
    assert max(c.max() for _, c in tail + later) <= 6.5
    assert_steady_at(tail + later, np.full(5, 2.0))  # eq 9's asymptote, sigma * xi


def test_nan_and_negative_forces_rejected(rig):
    chain, agent = rig
    before = agent.call("metrics", service="exoskeleton_driver")["counters"]
    before_fm = agent.call("metrics", service="force_mapper")["counters"]
    settle(agent, forces_along([1.0] * 5))
    nan_force = forces_along([1.0] * 5)
    nan_force[4] = math.nan
    agent.call("put", key="robot/fingertip_force", type="FingertipForce",
               fields={"forces_n": nan_force})
    agent.call("put", key="operator/feedback", type="FingertipFeedback",
               fields={"forces_n": [-1.0, 0.5, 0.5, 0.5, 0.5]})
    agent.call("put", key="operator/feedback", type="FingertipFeedback",
               fields={"forces_n": [math.nan, 0.5, 0.5, 0.5, 0.5]})
    time.sleep(0.5)
    frames = agent.commands()
    agent.call("stop_stream")
    # only the valid 1 N mapping reached the device
    assert_steady_at(frames, eq9(np.ones(5)), min_hits=3)
    after = agent.call("metrics", service="exoskeleton_driver")["counters"]
    after_fm = agent.call("metrics", service="force_mapper")["counters"]
    rejected = "operator/feedback.rejected"
    assert after.get(rejected, 0) - before.get(rejected, 0) >= 2
    rejected_fm = "robot/fingertip_force.rejected"
    assert after_fm.get(rejected_fm, 0) - before_fm.get(rejected_fm, 0) >= 1


def test_silent_device_drives_zero_force_and_fault_within_heartbeat_timeout(rig):
    chain, agent = rig
    settle(agent, forces_along([2.0] * 5))
    agent.call("frames", clear=True)
    time.sleep(0.1)  # a few heartbeats on record before the silence
    chain.signal("device", signal.SIGUSR1)  # fall silent
    try:
        time.sleep(0.8)  # timeout + slack, and room for frames after it
        frames, heartbeats = agent.split(agent.call("frames", clear=True))
        status = agent.call("metrics", service="exoskeleton_driver")["values"]
    finally:
        chain.signal("device", signal.SIGUSR1)  # speak again
    assert heartbeats, "the device sent heartbeats before it fell silent"
    t_last_heartbeat = heartbeats[-1][0]
    late = [c for t, c in frames if t > t_last_heartbeat + HEARTBEAT_TIMEOUT_S + SCHED_SLACK_S]
    assert late, "the driver must keep sending (zero) commands"
    assert all(np.all(c == 0.0) for c in late)
    assert status["state"] == "device_silent" and status["fault"] == 1
    # the device answers again: force comes back (ramped) while feedback flows
    wait_for(lambda: any(c.min() > 1.0 for _, c in agent.commands()), timeout_s=5)
    agent.call("stop_stream")


def test_feedback_stops_then_zero_force(rig):
    chain, agent = rig
    settle(agent, forces_along([2.0] * 5))
    agent.call("stop_stream")
    t0 = agent.call("now")
    time.sleep(0.8)  # timeout + slack, and room for frames after it
    frames = agent.commands()
    late = [c for t, c in frames if t > t0 + FEEDBACK_TIMEOUT_S + SCHED_SLACK_S]
    assert late and all(np.all(c == 0.0) for c in late)
    assert agent.call("feedback") == [0.0] * 5  # force_mapper's one zero on stale input
    # That zero is itself fresh feedback for a moment; then the driver's watchdog trips.
    wait_for(lambda: agent.call("metrics", service="exoskeleton_driver")["values"]["state"]
             == "feedback_stale", timeout_s=5)


def test_device_fault_latches_zero_until_cleared(rig):
    chain, agent = rig
    settle(agent, forces_along([2.0] * 5))
    chain.signal("device", signal.SIGUSR2)  # OVERCURRENT
    time.sleep(0.3)
    agent.commands()
    time.sleep(0.2)
    frames = agent.commands()
    assert frames and all(np.all(c == 0.0) for _, c in frames)
    assert agent.call("metrics", service="exoskeleton_driver")["values"]["state"] == \
        "device_fault"
    ok, _ = agent.call("control", action="clear_fault")
    assert ok
    wait_for(lambda: any(c.min() > 1.0 for _, c in agent.commands()), timeout_s=5)
    agent.call("stop_stream")


def test_driver_clamps_an_aggressive_law_to_the_exoskeleton_limit(rig):
    # sigma = 10 N puts eq 9's range far above 6.5 N: only the clamps stand between.
    # Runs last: it restarts force_mapper with that law.
    chain, agent = rig
    magnitudes = np.array([0.5, 1.0, 3.0, 50.0, 1000.0])
    chain.restart("force_mapper", ["force_law.sigma_n=10.0"])
    agent.call("stream", forces_n=forces_along(magnitudes), rate_hz=200)
    try:
        wait_for(lambda: any(c.max() > 6.0 for _, c in agent.commands(clear=False)),
                 timeout_s=30)
        time.sleep(0.3)
        frames = agent.commands()
    finally:
        agent.call("stop_stream")
    assert max(c.max() for _, c in frames) <= 6.5
    assert_steady_at(frames, np.clip(10.0 * (1 - np.exp(-0.5 * magnitudes)), 0, 6.5))
