"""A simulated hand exoskeleton on a python-can bus that speaks `common/can/exoskeleton.dbc`.

It applies the commanded fingertip forces through actuator limits (6.5 N) and a first-order
lag, sends EXO_STATUS heartbeats at the DBC's cycle time, drops to zero force if commands
stop (its own firmware watchdog), and can be told to fall silent or to report a fault.

Run as a process:  python -m common.sim.exoskeleton --interface udp_multicast
  SIGUSR1 toggles "silent" (no frames sent), SIGUSR2 injects an OVERCURRENT fault,
  SIGTERM/SIGINT stop it. It prints one line `exoskeleton sim ready` once the bus is open.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import signal
import sys
import threading
import time
from collections.abc import Callable

import can
import numpy as np

from common.can.bus import CAN_INTERFACES, open_bus
from common.can.exoskeleton import (
    CodecError,
    Control,
    ControlRequest,
    ExoCodec,
    ExoState,
    FaultCode,
    ForceCommand,
)
from common.can.params import SimExoParams
from common.force import N_TIPS

log = logging.getLogger(__name__)


class SimExoskeleton:
    """The device model; `run` (or `handle_frame` + `step`) drives it."""

    def __init__(
        self,
        bus: can.BusABC,
        params: SimExoParams | None = None,
        codec: ExoCodec | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.bus = bus
        self.params = params or SimExoParams()
        self.codec = codec or ExoCodec()
        self._clock = clock
        self.heartbeat_period_s = self.params.heartbeat_period_s or self.codec.heartbeat_period_s
        self.state = ExoState.BOOT
        self.silent = False
        self.commanded_n = np.zeros(N_TIPS)
        self.applied_n = np.zeros(N_TIPS)
        self._goal_n = np.zeros(N_TIPS)
        self._lock = threading.RLock()
        self._last_step_s: float | None = None
        self._last_cmd_s: float | None = None
        self._last_cmd_counter: int | None = None
        self._next_heartbeat_s = clock()
        self._status_counter = 0
        self._fault_counter = 0
        self.cmd_timeout = False
        self.commands_received = 0
        self.counter_errors = 0
        self.over_limit_commands = 0
        self.max_applied_n = 0.0
        # Some backends cannot filter; decode() ignores foreign ids anyway.
        with contextlib.suppress(NotImplementedError, can.CanError):
            bus.set_filters(
                [
                    {"can_id": self.codec.ids.force_cmd, "can_mask": 0x7FF, "extended": False},
                    {"can_id": self.codec.ids.control, "can_mask": 0x7FF, "extended": False},
                ]
            )

    # --- test hooks ---------------------------------------------------------------------

    def set_silent(self, silent: bool) -> None:
        """Stop (True) or resume (False) sending any frame; commands are still applied."""
        with self._lock:
            self.silent = silent

    def inject_fault(self, code: int = FaultCode.OVERCURRENT, finger: int = 7) -> None:
        """Enter FAULT: send EXO_FAULT, report FAULT, apply zero force until CLEAR_FAULT."""
        with self._lock:
            self.state = ExoState.FAULT
            self._send(self.codec.encode_fault(int(code), finger, self._fault_counter))
            self._fault_counter = (self._fault_counter + 1) % self.codec.counter_modulo

    # --- bus side -------------------------------------------------------------------------

    def handle_frame(self, msg: can.Message, now_s: float | None = None) -> None:
        """Apply a received EXO_FORCE_CMD or EXO_CONTROL; other frames are ignored."""
        try:
            frame = self.codec.decode(msg)
        except CodecError as exc:
            log.warning("sim exoskeleton: dropping malformed frame: %s", exc)
            return
        with self._lock:
            now = self._clock() if now_s is None else now_s
            if isinstance(frame, ForceCommand):
                self.commands_received += 1
                if self._last_cmd_counter is not None:
                    expected = (self._last_cmd_counter + 1) % self.codec.counter_modulo
                    if frame.counter != expected:
                        self.counter_errors += 1
                self._last_cmd_counter = frame.counter
                if np.any(frame.force_n > self.params.force_limit_n):
                    self.over_limit_commands += 1
                np.clip(frame.force_n, 0.0, self.params.force_limit_n, out=self.commanded_n)
                self._last_cmd_s = now
                self.cmd_timeout = False
                if self.state in (ExoState.BOOT, ExoState.READY):
                    self.state = ExoState.ACTIVE
            elif (
                isinstance(frame, Control)
                and frame.request == ControlRequest.CLEAR_FAULT
                and self.state == ExoState.FAULT
            ):
                self.state = ExoState.READY
                self.commanded_n[:] = 0.0

    def step(self, now_s: float | None = None) -> None:
        """Advance the actuators to now and send a heartbeat when one is due."""
        with self._lock:
            now = self._clock() if now_s is None else now_s
            if self.state == ExoState.BOOT and self._last_step_s is not None:
                self.state = ExoState.READY
            if (
                self.state == ExoState.ACTIVE
                and self._last_cmd_s is not None
                and now - self._last_cmd_s > self.params.command_timeout_s
            ):
                self.state = ExoState.READY
                self.cmd_timeout = True
                self.commanded_n[:] = 0.0
            if self.state == ExoState.ACTIVE:
                self._goal_n[:] = self.commanded_n
            else:
                self._goal_n[:] = 0.0
            dt_s = 0.0 if self._last_step_s is None else max(now - self._last_step_s, 0.0)
            alpha = 1.0 - math.exp(-dt_s / self.params.time_constant_s)
            self.applied_n += alpha * (self._goal_n - self.applied_n)
            self.max_applied_n = max(self.max_applied_n, float(self.applied_n.max()))
            self._last_step_s = now
            if now >= self._next_heartbeat_s:
                self._send(
                    self.codec.encode_status(
                        self.state,
                        self._status_counter,
                        self.applied_n,
                        self.params.temperature_c,
                        self.cmd_timeout,
                    )
                )
                self._status_counter = (self._status_counter + 1) % self.codec.counter_modulo
                # Schedule from the previous due time so the rate does not drift.
                self._next_heartbeat_s = max(
                    self._next_heartbeat_s + self.heartbeat_period_s, now - self.heartbeat_period_s
                )

    def _send(self, msg: can.Message) -> None:
        if self.silent:
            return
        try:
            self.bus.send(msg)
        except can.CanError as exc:
            log.warning("sim exoskeleton: send failed: %s", exc)

    # --- life cycle -------------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        """Receive and step until stop is set."""
        while not stop.is_set():
            with self._lock:
                wait_s = self._next_heartbeat_s - self._clock()
            msg = self.bus.recv(timeout=min(max(wait_s, 0.0), 0.005))
            now = self._clock()
            if msg is not None:
                self.handle_frame(msg, now)
            self.step(now)

    def start(self) -> threading.Thread:
        """Run in a daemon thread; `stop()` ends it."""
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self.run, args=(self._stop,), daemon=True, name="sim-exoskeleton"
        )
        self._thread.start()
        return self._thread

    def stop(self) -> None:
        """Stop the thread started by `start`."""
        self._stop.set()
        self._thread.join(timeout=2.0)


def main(argv: list[str] | None = None) -> int:
    """CLI entry point: run the simulated exoskeleton on a CAN bus until SIGTERM/SIGINT."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--interface", default="udp_multicast", choices=CAN_INTERFACES)
    parser.add_argument("--channel", default=None, help="bus name / multicast group / netdev")
    parser.add_argument("--time-constant-s", type=float, default=0.02)
    parser.add_argument("--heartbeat-period-s", type=float, default=None)
    parser.add_argument("--command-timeout-s", type=float, default=0.1)
    parser.add_argument("--silent", action="store_true", help="start without sending frames")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    params = SimExoParams(
        time_constant_s=args.time_constant_s,
        heartbeat_period_s=args.heartbeat_period_s,
        command_timeout_s=args.command_timeout_s,
    )
    bus = open_bus(args.interface, args.channel)
    device = SimExoskeleton(bus, params)
    device.set_silent(args.silent)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGUSR1, lambda *_: device.set_silent(not device.silent))
    signal.signal(signal.SIGUSR2, lambda *_: device.inject_fault(FaultCode.OVERCURRENT))
    print("exoskeleton sim ready", flush=True)
    try:
        device.run(stop)
    finally:
        bus.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
