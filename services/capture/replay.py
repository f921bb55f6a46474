"""The ``replay`` backend: publishes a recorded session's operator messages at recorded timing."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from common.messages import Message, MessageError, message_type_for_key
from common.recording import SessionReader

log = logging.getLogger(__name__)

#: keys a capture service publishes; a replay re-publishes only these
REPLAYED_KEYS = ("operator/glove", "operator/imu", "operator/hand_keypoints")


class Replayer:
    """Plays the operator records of a session file on a thread.

    Each message is decoded (validated) and re-published with ``src_t_ns`` = its replay
    time, so downstream latency figures mean what they do live. ``speed`` scales time
    (2.0: twice as fast); ``loop`` starts over at the end.

    Args:
        path: the session file (``teleop record --out FILE``).
        publish: ``publish(key, message)`` — the capture service's publishers.
        ready: True once someone listens (the replay waits ≤ ``ready_timeout_s`` for it).
    """

    def __init__(self, path: str, publish: Callable[[str, Message], None], speed: float = 1.0,
                 loop: bool = False, ready: Callable[[], bool] | None = None,
                 ready_timeout_s: float = 5.0) -> None:
        self.reader = SessionReader.open(path)
        self.records = [r for r in self.reader if r.key in REPLAYED_KEYS]
        if not self.records:
            raise ValueError(f"{path} holds no operator messages ({', '.join(REPLAYED_KEYS)}); "
                             f"it has {sorted(self.reader.keys())}")
        self.publish = publish
        self.ready = ready
        self.ready_timeout_s = ready_timeout_s
        self.speed = speed
        self.loop = loop
        self.sent = 0
        self.rejected = 0
        self.finished = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="replay", daemon=True)

    def start(self) -> None:
        """Start playing."""
        self._thread.start()

    def stop(self) -> None:
        """Stop playing and wait for the thread (≤ 1 s)."""
        self._stop.set()
        self._thread.join(1.0)

    def _run(self) -> None:
        # Wait (bounded) for a subscriber to be connected: the mesh links up in the
        # background, and the start of a session must not be played to nobody.
        deadline = time.monotonic() + self.ready_timeout_s
        while self.ready is not None and not self.ready() and time.monotonic() < deadline:
            if self._stop.wait(0.05):
                return
        t_first = self.records[0].t_ns
        while not self._stop.is_set():
            start_s = time.monotonic()
            for rec in self.records:
                due_s = start_s + (rec.t_ns - t_first) * 1e-9 / self.speed
                delay = due_s - time.monotonic()
                if delay > 0 and self._stop.wait(delay):
                    return
                cls = message_type_for_key(rec.key)
                try:
                    msg = cls.decode(rec.payload)
                except MessageError as exc:
                    self.rejected += 1
                    log.warning("skipping a recorded %s that fails validation: %s", rec.key, exc)
                    continue
                msg.src_t_ns = 0  # the replay is the capture: stamped again on publish
                self.publish(rec.key, msg)
                self.sent += 1
            if not self.loop:
                break
        self.finished.set()
