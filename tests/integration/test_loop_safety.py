"""The whole stack as processes (`teleop up`'s process management): a mapper that dies.

Killing arm_mapper (SIGKILL, a crash) must put the robot driver in hold within 150 ms of the
last arm command, and the robot must not move afterwards (it stays in hold, then goes to the
latched e-stop when no command has come for the e-stop timeout).
"""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from common.config import ZenohConfig
from common.messages import ArmTarget, RobotState
from common.transport.client import call_control
from common.transport.session import close_session, open_session
from services.up import STACK_SERVICES, Stack, free_base_port

pytestmark = [pytest.mark.integration, pytest.mark.slow]
HOLD_DEADLINE_S = 0.150


class Watch:
    """robot/state and robot/arm/target as they arrive (receive time, message)."""

    def __init__(self, rig: str, base_port: int) -> None:
        self.rig = rig
        self.session = open_session(ZenohConfig(mode="peer", local_base_port=base_port), None)
        self.lock = threading.Lock()
        self.states: list[tuple[float, RobotState]] = []
        self.last_arm_rx_s = 0.0
        self.last_arm_sent_ns = 0  # arm_mapper's publish time of the newest arm target
        self._subs = [
            self.session.declare_subscriber(f"teleop/{rig}/robot/state", self._on_state),
            self.session.declare_subscriber(f"teleop/{rig}/robot/arm/target", self._on_arm),
        ]

    def _on_state(self, sample) -> None:
        msg = RobotState.decode(sample.payload.to_bytes())
        with self.lock:
            self.states.append((time.monotonic(), msg))

    def _on_arm(self, sample) -> None:
        msg = ArmTarget.decode(sample.payload.to_bytes())
        with self.lock:
            self.last_arm_rx_s = time.monotonic()
            self.last_arm_sent_ns = max(self.last_arm_sent_ns, msg.t_ns)

    def latest(self) -> RobotState | None:
        with self.lock:
            return self.states[-1][1] if self.states else None

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        close_session(self.session)


@pytest.fixture
def stack(tmp_path):
    rig, port = f"safe{os.getpid()}", free_base_port()
    # every service under SCHED_FIFO where allowed: the 150 ms hold under test must not
    # depend on what else loads this machine
    extra = {s: ["--set", "realtime_priority=10"] for s in STACK_SERVICES}
    extra["robot_driver"] += ["--set", "auto_arm=true", "--set", 'objects=["bottle"]']
    extra["exoskeleton_driver"] += ["--set", "simulate_device=true"]
    # The simulated operator must not press "arm" again after the hold under test.
    extra["capture"] += ["--set", "device.operator.rearm_on_hold=false",
                         "--set", "device.hold_s=600"]
    st = Stack(rig, port, extra, log_dir=str(tmp_path / "logs"))
    st.start()
    watch = Watch(rig, port)
    yield st, watch
    watch.close()
    codes = st.stop()
    # no orphans: every child is gone
    assert all(code is not None for code in codes.values())


def _wait_running(watch: Watch, stack: Stack, steady_s: float, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    since = None
    while time.monotonic() < deadline:
        assert not stack.exited(), {n: stack.log_tail(n) for n in stack.exited()}
        st = watch.latest()
        fresh_arm = time.monotonic() - watch.last_arm_rx_s < 0.05
        if st is not None and st.mode == "running" and fresh_arm:
            since = since or time.monotonic()
            if time.monotonic() - since >= steady_s:
                return
        else:
            since = None
            if st is not None and st.mode == "hold":  # a stall on a busy machine: re-arm
                call_control(watch.session, watch.rig, "arm", timeout_s=1.0)
                time.sleep(0.2)
        time.sleep(0.01)
    raise AssertionError(f"robot not running steadily within {timeout_s} s; last state "
                         f"{watch.latest() and watch.latest().mode}: "
                         f"{stack.log_tail('robot_driver')}")


def test_killing_arm_mapper_puts_the_robot_in_hold_within_150_ms_and_it_stays_still(stack):
    st, watch = stack
    _wait_running(watch, st, steady_s=1.0, timeout_s=90.0)
    last_cmd_s = watch.last_arm_rx_s
    st.kill("arm_mapper", signal.SIGKILL)
    time.sleep(1.5)
    last_sent_ns = watch.last_arm_sent_ns  # after the kill: nothing newer can come
    with watch.lock:
        after = [(t, m) for t, m in watch.states if t > last_cmd_s]
    hold = [(t, m) for t, m in after if m.mode == "hold"]
    assert hold, f"no hold after the kill; modes seen {sorted({m.mode for _, m in after})}"
    t_hold, first = hold[0]
    assert "arm" in first.reason  # held because the arm commands stopped
    # The driver's own publish time of the state that reports hold, against arm_mapper's
    # publish time of its last command (both this machine's wall clock): the robot side's
    # reaction, not how late this (normal-priority) test process heard of it.
    hold_after_s = (first.t_ns - last_sent_ns) * 1e-9
    assert 0.0 < hold_after_s <= HOLD_DEADLINE_S, (
        f"hold {hold_after_s * 1e3:.0f} ms after the last arm command (this process heard "
        f"of it {(t_hold - last_cmd_s) * 1e3:.0f} ms after)")
    # and it does not move afterwards (arm joints within 2 mrad of where the hold began)
    q_hold = first.q_rad[:7]
    later = [m for t, m in after if t > t_hold]
    # hold, then (no command for the e-stop timeout, 1 s) the latched safe stop
    assert later and {m.mode for m in later} <= {"hold", "estop"}
    drift = max(float(np.abs(m.q_rad[:7] - q_hold).max()) for m in later)
    assert drift < 2e-3
