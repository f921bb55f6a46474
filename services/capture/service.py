"""The capture service: a device (or the simulated operator, or a replay) → operator/glove, /imu.

Wiring only: read the device at the configured rates, publish what it measured with the
capture time as ``src_t_ns``; for the simulated operator, pass it what it sees
(``robot/state``, ``robot/scene``) and feels (``operator/feedback``), and perform the
control actions it asks for (calibrate, clutch) on a worker thread, since a control call
waits for replies and must not stall the capture loop.
"""

from __future__ import annotations

import importlib
import logging
import queue
import threading
import time

import numpy as np
import zenoh

from common.config import ConfigError
from common.messages import (
    ControlReply,
    ControlRequest,
    FingertipFeedback,
    GloveSample,
    ImuSample,
    Message,
    MessageError,
    RobotState,
    SceneState,
)
from common.runtime import Service
from common.sim.operator import Event
from services.capture.devices import Device, make_device
from services.capture.replay import Replayer

log = logging.getLogger(__name__)


class CaptureService(Service):
    """Publishes the operator's glove and IMU samples."""

    name = "capture"

    def __init__(self, config, node) -> None:
        super().__init__(config, node)
        self.rate_hz = max(config.glove_rate_hz, config.imu_rate_hz)
        self.device: Device | None = None
        self.replayer: Replayer | None = None
        self.phase = ""
        self._next_glove_s = self._next_imu_s = 0.0
        self._seen_state_s = self._seen_scene_s = self._seen_feedback_s = -1.0
        self._events: queue.Queue[Event | None] = queue.Queue()
        self._acks: queue.Queue[tuple[Event, bool]] = queue.Queue()
        self._worker: threading.Thread | None = None
        self.control_log: list[tuple[str, dict, list[ControlReply]]] = []

    # ------------------------------------------------------------------ life cycle
    def setup(self) -> None:
        cfg = self.config
        self.glove_pub = self.node.publisher("operator/glove", GloveSample)
        self.imu_pub = self.node.publisher("operator/imu", ImuSample)
        if cfg.backend == "replay":
            if not cfg.replay_file:
                raise ConfigError("field 'capture.replay_file': the replay backend needs a "
                                  "session file (teleop record --out FILE)")
            self.rate_hz = None  # the replay thread keeps the recorded timing
            pubs = {"operator/glove": self.glove_pub, "operator/imu": self.imu_pub}

            def publish(key: str, msg: Message) -> None:
                pub = pubs.get(key)
                if pub is not None:
                    pub.put(msg)

            def listened() -> bool:
                return self.glove_pub.has_subscribers() or self.imu_pub.has_subscribers()

            self.replayer = Replayer(cfg.replay_file, publish, cfg.replay_speed, cfg.replay_loop,
                                     ready=listened)
            self.replayer.start()
            self.phase = "replay"
            return
        if cfg.device_module:
            try:
                importlib.import_module(cfg.device_module)
            except ImportError as exc:
                raise ConfigError(f"field 'capture.device_module': cannot import "
                                  f"{cfg.device_module!r} ({exc}); is it on PYTHONPATH?") from None
        self.device = make_device(cfg.backend, cfg.device)
        self.device.connect()
        self.state_sub = self.node.subscriber("robot/state", RobotState)
        self.scene_sub = self.node.subscriber("robot/scene", SceneState)
        self.feedback_sub = self.node.subscriber("operator/feedback", FingertipFeedback)
        self._worker = threading.Thread(target=self._control_worker, name="capture-control",
                                        daemon=True)
        self._worker.start()

    def teardown(self) -> None:
        if self.replayer is not None:
            self.replayer.stop()
        if self._worker is not None:
            self._events.put(None)
        if self.device is not None:
            self.device.disconnect()

    # ------------------------------------------------------------------ loop
    def tick(self, now_s: float) -> None:
        dev = self.device
        if dev is None:
            return
        self._observe(dev)
        while not self._acks.empty():
            dev.observe(control_ack=self._acks.get_nowait())
        reading = dev.read(now_s)
        self.phase = reading.status
        if reading.glove_fibres is not None and now_s >= self._next_glove_s:
            self.glove_pub.put(GloveSample(fibres=reading.glove_fibres))
            self._next_glove_s = _next_due(self._next_glove_s, now_s, self.config.glove_rate_hz)
        if reading.imu_quats is not None and now_s >= self._next_imu_s:
            q = reading.imu_quats
            self.imu_pub.put(ImuSample(upper_arm_quat=q[0], forearm_quat=q[1], hand_quat=q[2]))
            self._next_imu_s = _next_due(self._next_imu_s, now_s, self.config.imu_rate_hz)
        for event in reading.events:
            self._events.put(event)

    def _observe(self, dev: Device) -> None:
        """Hand the device what arrived since the last tick (only the newest of each)."""
        state = self.state_sub.latest
        if state is not None and self.state_sub.latest_rx_s != self._seen_state_s:
            self._seen_state_s = self.state_sub.latest_rx_s
            dev.observe(robot_q_rad=state.q_rad, robot_mode=state.mode, robot_reason=state.reason)
        scene = self.scene_sub.latest
        if scene is not None and self.scene_sub.latest_rx_s != self._seen_scene_s:
            self._seen_scene_s = self.scene_sub.latest_rx_s
            poses = np.asarray(scene.poses, float).reshape(-1, 7)
            dev.observe(objects=dict(zip(scene.names, poses, strict=True)))
        fb = self.feedback_sub.latest
        if fb is not None and self.feedback_sub.latest_rx_s != self._seen_feedback_s:
            self._seen_feedback_s = self.feedback_sub.latest_rx_s
            dev.send_feedback(fb.forces_n)

    def metrics_values(self) -> dict[str, float | str]:
        values: dict[str, float | str] = {"backend": self.config.backend, "phase": self.phase}
        if self.replayer is not None:
            values["replay.sent"] = float(self.replayer.sent)
            values["phase"] = "replay done" if self.replayer.finished.is_set() else "replay"
        return values

    # ------------------------------------------------------------------ control calls
    def _control_worker(self) -> None:
        while True:
            event = self._events.get()
            if event is None:
                return
            replies = self.call(event.action, event.args)
            ok = _done(replies)
            self.node.metrics.inc(f"control.{event.action}.{'ok' if ok else 'failed'}")
            text = "; ".join(f"{r.message or 'ok'}" for r in replies) or "no answer"
            (log.info if ok else log.warning)("control/%s %s -> %s", event.action,
                                              event.args, text)
            self.control_log.append((event.action, event.args, replies))
            self._acks.put((event, ok))

    def call(self, action: str, args: dict) -> list[ControlReply]:
        """Ask ``control/<action>`` and collect every service's reply (several may serve it).

        Asks again (for up to ``control_timeout_s``) while no service has done it: the one
        that should may still be starting (its queryable not declared yet).
        """
        request = ControlRequest(action=action, args=args).stamped(0)
        replies: list[ControlReply] = []
        deadline = time.monotonic() + self.config.control_timeout_s
        while not _done(replies) and time.monotonic() < deadline:
            replies = []
            try:
                for reply in self.node.session.get(self.node.key(f"control/{action}"),
                                                   payload=request.encode(),
                                                   timeout=self.config.control_timeout_s,
                                                   # both mappers serve calibrate: keep all
                                                   consolidation=zenoh.ConsolidationMode.NONE):
                    if reply.ok is None:
                        continue
                    try:
                        replies.append(ControlReply.decode(reply.ok.payload.to_bytes()))
                    except MessageError as exc:
                        replies.append(ControlReply(ok=False, message=f"unreadable: {exc}"))
            except Exception as exc:  # zenoh errors while shutting down
                log.debug("control/%s: %s", action, exc)
                return replies
            if not _done(replies):
                time.sleep(0.2)
        return replies


def _done(replies: list[ControlReply]) -> bool:
    """True if some service did the action: an ok reply that is not a "nothing to …" one
    (control/calibrate is served by both mappers; each answers for its own part only)."""
    return any(r.ok and "nothing to" not in r.message for r in replies)


def _next_due(prev_due_s: float, now_s: float, rate_hz: float) -> float:
    period = 1.0 / rate_hz
    nxt = prev_due_s + period
    return nxt if nxt > now_s - period else now_s + period  # fell behind: skip, not burst
