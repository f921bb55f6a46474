"""Exoskeleton driver logic: feedback targets -> safe EXO_FORCE_CMD frames, with watchdogs.

Safety rules (design.md, Safety):
- a command never exceeds the force limit (the smaller of the configured and the DBC's);
- changes are rate-limited [N/s];
- no heartbeat for heartbeat_timeout_s -> DEVICE_SILENT, zero force;
- the device reports a fault -> DEVICE_FAULT, zero force, until the device reports it cleared;
- no fresh feedback for feedback_timeout_s -> FEEDBACK_STALE, zero force.
Zero force is applied at once (no ramp); leaving a zero state ramps up at the rate limit.
"""

from __future__ import annotations

import contextlib
import enum
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import can
import numpy as np

from common.can.exoskeleton import (
    CodecError,
    ControlRequest,
    DeviceFault,
    DeviceStatus,
    ExoCodec,
    ExoState,
)
from common.can.params import ExoDriverParams
from common.force import N_TIPS
from common.safety.force_limits import ForceLimiter

log = logging.getLogger(__name__)


class DriverState(enum.Enum):
    """What the driver is commanding and why. Every state but ACTIVE commands zero force."""

    WAITING = "waiting"  # no heartbeat yet, still within heartbeat_timeout_s of start
    ACTIVE = "active"
    FEEDBACK_STALE = "feedback_stale"
    DEVICE_SILENT = "device_silent"
    DEVICE_FAULT = "device_fault"

    @property
    def is_fault(self) -> bool:
        """True for the fault states (all command zero force)."""
        return self in (
            DriverState.FEEDBACK_STALE,
            DriverState.DEVICE_SILENT,
            DriverState.DEVICE_FAULT,
        )


@dataclass
class DriverCounters:
    """Counters for metrics."""

    commands_sent: int = 0
    heartbeats: int = 0
    heartbeat_gaps: int = 0
    device_faults: int = 0
    feedback_received: int = 0
    feedback_rejected: int = 0
    bad_frames: int = 0
    send_errors: int = 0
    fault_entries: int = 0


class ExoDriver:
    """Turns operator feedback into limited force commands on a CAN bus and watches the device.

    Thread-safe: `set_target` may be called from a transport callback while `run` (or
    `handle_frame` / `step`) runs in an IO thread.
    """

    def __init__(
        self,
        bus: can.BusABC,
        params: ExoDriverParams | None = None,
        codec: ExoCodec | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.bus = bus
        self.params = params or ExoDriverParams()
        self.codec = codec or ExoCodec()
        self._clock = clock
        self.limit_n = min(self.params.force_limit_n, self.codec.force_limit_n)
        self.command_period_s = self.params.command_period_s or self.codec.command_period_s
        self._limiter = ForceLimiter(self.limit_n, self.params.max_rate_n_per_s, N_TIPS)
        self._target_n = np.zeros(N_TIPS)
        self._zero_n = np.zeros(N_TIPS)
        self._lock = threading.RLock()
        self._counter = 0
        self._start_s = clock()
        self._last_heartbeat_s: float | None = None
        self._last_status_counter: int | None = None
        self._last_feedback_s: float | None = None
        self._last_send_s: float | None = None
        self._device_fault = False
        self.last_fault_code: int | None = None
        self.last_status: DeviceStatus | None = None
        self.state = DriverState.WAITING
        self.counters = DriverCounters()
        self.on_state_change: Callable[[DriverState, DriverState], None] | None = None
        self._logged_transitions: set[tuple[DriverState, DriverState]] = set()
        # Some backends cannot filter; decode() ignores foreign ids anyway.
        with contextlib.suppress(NotImplementedError, can.CanError):
            bus.set_filters(
                [
                    {"can_id": self.codec.ids.status, "can_mask": 0x7FF, "extended": False},
                    {"can_id": self.codec.ids.fault, "can_mask": 0x7FF, "extended": False},
                ]
            )

    # --- inputs ---------------------------------------------------------------------------

    @property
    def command_n(self) -> np.ndarray:
        """The last commanded force [N] per tip (copy)."""
        with self._lock:
            return self._limiter.value_n.copy()

    def set_target(self, force_n: np.ndarray, now_s: float | None = None) -> np.ndarray:
        """New operator feedback [N] (5 tips): refresh the feedback watchdog and send at once.

        Returns the command actually sent [N] (a copy).

        Raises:
            ValueError: a non-finite or negative target, or the wrong shape (nothing is sent;
                the last valid target stays, and the feedback watchdog keeps running).
        """
        f = np.asarray(force_n, dtype=float)
        if f.shape != (N_TIPS,) or not np.all(np.isfinite(f)) or np.any(f < 0.0):
            with self._lock:
                self.counters.feedback_rejected += 1
            raise ValueError(f"feedback force must be 5 finite values >= 0 N, got {f.tolist()}")
        with self._lock:
            now = self._clock() if now_s is None else now_s
            self._target_n[:] = f
            self._last_feedback_s = now
            self.counters.feedback_received += 1
            self._update_state(now)
            return self._send(now).copy()

    def handle_frame(self, msg: can.Message, now_s: float | None = None) -> None:
        """Process one received CAN frame (status/fault; other ids are ignored)."""
        try:
            frame = self.codec.decode(msg)
        except CodecError as exc:
            with self._lock:
                self.counters.bad_frames += 1
            log.warning("dropping malformed frame: %s", exc)
            return
        if frame is None:
            return
        with self._lock:
            now = self._clock() if now_s is None else now_s
            if isinstance(frame, DeviceStatus):
                self._on_status(frame, now)
            elif isinstance(frame, DeviceFault):
                self.counters.device_faults += 1
                self.last_fault_code = frame.code
                self._device_fault = True
            else:
                return
            self._update_state(now)

    def _on_status(self, status: DeviceStatus, now: float) -> None:
        self.counters.heartbeats += 1
        if self._last_status_counter is not None:
            expected = (self._last_status_counter + 1) % self.codec.counter_modulo
            if status.counter != expected:
                self.counters.heartbeat_gaps += 1
        self._last_status_counter = status.counter
        self._last_heartbeat_s = now
        self.last_status = status
        self._device_fault = status.state == ExoState.FAULT

    def clear_device_fault(self) -> None:
        """Ask the device to clear a latched fault (EXO_CONTROL CLEAR_FAULT)."""
        with self._lock:
            self._bus_send(self.codec.encode_control(ControlRequest.CLEAR_FAULT))

    # --- periodic -------------------------------------------------------------------------

    def step(self, now_s: float | None = None) -> DriverState:
        """Run the watchdogs and send a keep-alive command when one is due; returns the state."""
        with self._lock:
            now = self._clock() if now_s is None else now_s
            changed = self._update_state(now)
            if (
                changed
                or self._last_send_s is None
                or now - self._last_send_s >= self.command_period_s
            ):
                self._send(now)
            return self.state

    def next_deadline_s(self) -> float:
        """Monotonic time [s] of the next keep-alive or watchdog expiry."""
        with self._lock:
            p = self.params
            times = [self._start_s + p.heartbeat_timeout_s]
            if self._last_send_s is not None:
                times.append(self._last_send_s + self.command_period_s)
            if self._last_heartbeat_s is not None:
                times.append(self._last_heartbeat_s + p.heartbeat_timeout_s)
            if self._last_feedback_s is not None:
                times.append(self._last_feedback_s + p.feedback_timeout_s)
            now = self._clock()
            future = [t for t in times if t > now]
            return min(future) if future else now + self.command_period_s

    def run(self, stop: threading.Event, max_wait_s: float = 0.01) -> None:
        """IO loop: receive frames, run watchdogs, keep commands flowing until stop is set.

        Sleeps in the bus until a frame arrives or the next deadline (no fixed polling, so
        the thread rarely competes with the feedback callback for the interpreter).
        Sends one zero command on the way out so the device does not keep the last force.
        """
        try:
            while not stop.is_set():
                wait_s = min(max(self.next_deadline_s() - self._clock(), 0.0002), max_wait_s)
                msg = self.bus.recv(timeout=wait_s)
                now = self._clock()
                if msg is not None:
                    self.handle_frame(msg, now)
                self.step(now)
        finally:
            self.send_zero()

    def send_zero(self) -> None:
        """Command zero force now (used on shutdown)."""
        with self._lock:
            self._limiter.reset()
            self._target_n[:] = 0.0
            self._last_feedback_s = None
            self._bus_send(self.codec.encode_force_command(self._zero_n, self._counter))
            self._counter = (self._counter + 1) % self.codec.counter_modulo

    # --- internals (call with the lock held) ------------------------------------------------

    def _evaluate_state(self, now: float) -> DriverState:
        if self._device_fault:
            return DriverState.DEVICE_FAULT
        if self._last_heartbeat_s is None:
            if now - self._start_s > self.params.heartbeat_timeout_s:
                return DriverState.DEVICE_SILENT
            return DriverState.WAITING
        if now - self._last_heartbeat_s > self.params.heartbeat_timeout_s:
            return DriverState.DEVICE_SILENT
        if (
            self._last_feedback_s is None
            or now - self._last_feedback_s > self.params.feedback_timeout_s
        ):
            return DriverState.FEEDBACK_STALE
        return DriverState.ACTIVE

    def _update_state(self, now: float) -> bool:
        new = self._evaluate_state(now)
        old = self.state
        if new is old:
            return False
        self.state = new
        if new is not DriverState.ACTIVE:
            self._limiter.reset()  # zero at once, ramp up again when ACTIVE returns
        if new.is_fault:
            self.counters.fault_entries += 1
        # Once per kind of transition: a watchdog flapping on a loaded host must not flood the
        # log (every transition is counted in `counters` and the service's metrics).
        kind = (old, new)
        if kind not in self._logged_transitions:
            self._logged_transitions.add(kind)
            level = logging.WARNING if new.is_fault and old is DriverState.ACTIVE else logging.INFO
            log.log(level, "exoskeleton driver: %s -> %s (logged once; counted from now on)",
                    old.value, new.value)
        if self.on_state_change is not None:
            self.on_state_change(old, new)
        return True

    def _send(self, now: float) -> np.ndarray:
        dt_s = 0.0 if self._last_send_s is None else now - self._last_send_s
        goal = self._target_n if self.state is DriverState.ACTIVE else self._zero_n
        cmd = self._limiter.step(goal, dt_s)
        try:
            frame = self.codec.encode_force_command(cmd, self._counter)
        except CodecError:  # cannot happen after the limiter; if it does, zero is the answer
            log.exception("force command %s not encodable; sending zero", cmd)
            self._limiter.reset()
            frame = self.codec.encode_force_command(self._zero_n, self._counter)
        self._bus_send(frame)
        self._counter = (self._counter + 1) % self.codec.counter_modulo
        self._last_send_s = now
        return cmd

    def _bus_send(self, msg: can.Message) -> None:
        try:
            self.bus.send(msg)
            if msg.arbitration_id == self.codec.ids.force_cmd:
                self.counters.commands_sent += 1
        except can.CanError as exc:
            self.counters.send_errors += 1
            log.warning("CAN send failed: %s", exc)
