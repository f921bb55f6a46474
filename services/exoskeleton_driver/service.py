"""exoskeleton_driver wiring: operator/feedback -> common.can.exo_driver -> CAN bus."""

from __future__ import annotations

import threading
import time

from common.can.bus import open_bus
from common.can.exo_driver import DriverState, ExoDriver
from common.force import FINGERTIPS
from common.messages import ControlReply, ControlRequest, FingertipFeedback
from common.runtime import Service
from common.sim.exoskeleton import SimExoskeleton


class ExoskeletonDriverService(Service):
    """Commands the exoskeleton on every feedback sample; watchdogs run in a CAN IO thread.

    With ``simulate_device`` the simulated exoskeleton runs in this process on its own bus
    handle (for `teleop up` and tests). ``control/clear_fault`` asks the device to clear a
    latched fault.
    """

    name = "exoskeleton_driver"

    def setup(self) -> None:
        cfg = self.config
        self.device: SimExoskeleton | None = None
        self._buses = []
        self._stop = threading.Event()
        self._io: threading.Thread | None = None
        if cfg.simulate_device:
            device_bus = open_bus(cfg.can_interface, cfg.can_channel, cfg.can_bitrate)
            self._buses.append(device_bus)
            self.device = SimExoskeleton(device_bus, cfg.sim_device)
            self.device.start()
        bus = open_bus(cfg.can_interface, cfg.can_channel, cfg.can_bitrate)
        self._buses.append(bus)
        self.driver = ExoDriver(bus, cfg.driver)
        self.driver.on_state_change = self._on_state_change
        self._io = threading.Thread(target=self.driver.run, args=(self._stop,),
                                    name="exo-can-io", daemon=True)
        self._io.start()
        self.node.subscriber("operator/feedback", FingertipFeedback, self._on_feedback)
        self.node.control("clear_fault", self._clear_fault)

    def _on_feedback(self, msg: FingertipFeedback) -> None:
        t0 = time.perf_counter()
        try:
            self.driver.set_target(msg.forces_n)
        except ValueError:
            self.node.metrics.inc("operator/feedback.rejected.driver")
            return
        self.node.metrics.observe_ms("command", (time.perf_counter() - t0) * 1e3)
        if msg.src_t_ns:
            self.node.metrics.observe_ms("src_to_can", (time.time_ns() - msg.src_t_ns) * 1e-6)

    def _on_state_change(self, old: DriverState, new: DriverState) -> None:
        self.node.metrics.inc(f"state.{new.value}")

    def _clear_fault(self, request: ControlRequest) -> ControlReply:
        self.driver.clear_device_fault()
        return ControlReply(ok=True, message=f"clear requested (driver {self.driver.state.value})")

    def metrics_values(self) -> dict[str, float | str]:
        d = self.driver
        cmd = d.command_n
        values: dict[str, float | str] = {"state": d.state.value, "fault": int(d.state.is_fault)}
        for tip, f in zip(FINGERTIPS, cmd, strict=True):
            values[f"command_{tip}_n"] = float(f)
        c = d.counters
        values.update(commands_sent=c.commands_sent, heartbeats=c.heartbeats,
                      device_faults=c.device_faults, fault_entries=c.fault_entries)
        if self.device is not None:
            for tip, f in zip(FINGERTIPS, self.device.applied_n, strict=True):
                values[f"sim_applied_{tip}_n"] = float(f)
        if d.last_status is not None:
            values["device_state"] = int(d.last_status.state)
            values["device_temperature_c"] = d.last_status.temperature_c
        return values

    def teardown(self) -> None:
        self._stop.set()
        if self._io is not None:
            self._io.join(timeout=1.0)  # run() sends a last zero command on the way out
        if self.device is not None:
            self.device.stop()
        for bus in self._buses:
            bus.shutdown()
