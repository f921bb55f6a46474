"""Typed publishers and subscribers: encode on put; decode, validate, count and drop on receive."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from time import monotonic, time_ns
from typing import Generic, TypeVar

import zenoh

from common.fastpath import compiled
from common.messages import Message, MessageError, decoder_for, encoder_for
from common.transport.metrics import Counter, MetricsRegistry

log = logging.getLogger(__name__)
M = TypeVar("M", bound=Message)


def full_key(rig: str, relative_key: str) -> str:
    """``teleop/<rig>/<relative_key>``."""
    return f"teleop/{rig}/{relative_key}"


# the header slots a compiled Sender stamps (the dataclass's own member descriptors)
_HEADER_SLOTS = tuple(vars(Message)[name] for name in ("seq", "t_ns", "src_t_ns"))


class Publisher(Generic[M]):
    """Publishes messages of one type on one key, stamping ``seq`` and ``t_ns``.

    ``put`` is the compiled ``Sender.put`` where :mod:`common.fastpath` has it (an instance
    attribute over the method below, which is the reference and the fallback).
    """

    def __init__(self, session: zenoh.Session, key: str, msg_type: type[M],
                 metrics: MetricsRegistry, counter: str) -> None:
        self.key = key
        self.msg_type = msg_type
        self._pub = session.declare_publisher(key)
        self._seq = 0
        self._lock = threading.Lock()
        self._encode = encoder_for(msg_type)  # exactly msg_type; a subclass uses its own
        self._published = metrics.counter(counter)  # written under self._lock only
        if compiled is not None:  # it counts itself, into the same name
            sender = compiled.Sender(key, msg_type, self._encode, self._pub.put, *_HEADER_SLOTS)
            metrics.counter(counter, handle=sender)
            self.put = sender.put  # type: ignore[method-assign]

    def put(self, msg: M, src_t_ns: int | None = None) -> None:
        """Send ``msg``; ``src_t_ns`` (capture time it derives from) is carried if given."""
        # one Python frame, the stamping inline (Message.stamped does the same)
        encode = self._encode
        if type(msg) is not self.msg_type:
            encode = self._encoder_of(msg)
        with self._lock:
            self._seq = seq = self._seq + 1
            msg.seq = seq
            msg.t_ns = t_ns = time_ns()
            if src_t_ns is not None:
                msg.src_t_ns = src_t_ns
            elif not msg.src_t_ns:
                msg.src_t_ns = t_ns  # a source sample: it is its own origin
            payload = encode(msg)
            self._published.value += 1
        self._pub.put(payload)

    def _encoder_of(self, msg: M) -> Callable[[M], bytes]:
        if not isinstance(msg, self.msg_type):
            raise TypeError(f"{self.key} carries {self.msg_type.__name__}, "
                            f"not {type(msg).__name__}")
        return type(msg).encode  # a subclass: its own fields

    def has_subscribers(self) -> bool:
        """True once some subscriber on the fabric matches this key (Zenoh matching status).

        Samples put before then are not delivered to anybody: a source that must not lose its
        first samples (a calibration pose, a test) waits for this.
        """
        try:
            return bool(self._pub.matching_status.matching)
        except Exception:  # a zenoh without matching status: cannot tell, do not wait
            return True

    def undeclare(self) -> None:
        try:
            self._pub.undeclare()
        except Exception:
            log.debug("publisher undeclare raised", exc_info=True)


class Subscriber(Generic[M]):
    """Receives one message type; bad samples are counted per reason, logged once, dropped.

    The handler runs on a Zenoh thread (one per subscriber). With a ``lock`` every handler
    of a node runs under it, so service state needs no further locking. A handler may
    publish; it must not call ``session.get``, declare or close (that can deadlock Zenoh).
    ``latest`` and ``latest_rx_s`` (monotonic) always hold the newest valid message.

    With ``conflate=True`` the handler runs on a worker thread of its own and only ever sees
    the newest sample: when it is slower than the input rate (a solver under load), samples
    that arrived meanwhile are skipped (counted as ``<name>.conflated``) instead of queueing
    up inside Zenoh, so the output never lags behind the operator by a growing backlog.
    ``every(msg)``, if given, still sees every valid sample, on the receive thread without the
    lock: for cheap, thread-safe bookkeeping such as collecting calibration readings.

    The Zenoh callback is the compiled ``Receiver`` where :mod:`common.fastpath` has it;
    :meth:`_on_sample` is the same in Python, the reference and the fallback.
    """

    def __init__(self, session: zenoh.Session, key: str, msg_type: type[M],
                 handler: Callable[[M], None] | None, metrics: MetricsRegistry,
                 name: str, lock: threading.RLock | None, conflate: bool = False,
                 every: Callable[[M], None] | None = None) -> None:
        self.key = key
        self.msg_type = msg_type
        self.latest: M | None = None
        self.latest_rx_s: float = 0.0
        self._handler = handler
        self._every = every
        self._metrics = metrics
        self._name = name
        self._lock = lock
        self._logged: set[str] = set()
        # hot-path handles: only this subscriber's receive thread writes them
        self._received: Counter = metrics.counter(f"{name}.received")
        self._decode = decoder_for(msg_type)
        self._age_ms = metrics.window(f"{name}.age")
        self._pending: tuple[M, float] | None = None
        self._wake = threading.Condition()
        self._closed = False
        self._worker: threading.Thread | None = None
        if conflate and handler is not None:
            self._conflated: Counter = metrics.counter(f"{name}.conflated")
            self._worker = threading.Thread(target=self._work, name=f"conflate:{key}",
                                            daemon=True)
            self._worker.start()
        callback: Callable[[zenoh.Sample], None] = self._on_sample
        if compiled is not None:  # _on_sample compiled; hooks and conflation stay in Python
            dispatch = self._dispatch if every is not None or self._worker is not None else None
            callback = compiled.Receiver(self, self._decode, self._age_ms, lock, handler,
                                         dispatch, MessageError)
            metrics.counter(f"{name}.received", handle=callback)  # it counts itself
        self._sub = session.declare_subscriber(key, callback)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        """The Zenoh callback (``compiled.Receiver`` is this, in C)."""
        try:
            msg = self._decode(sample.payload.to_bytes())
        except MessageError as exc:
            self._rejected(exc, sample)
            return
        now_s = monotonic()
        self._received.value += 1
        src_t_ns = msg.src_t_ns
        if src_t_ns:
            self._age_ms.record((time_ns() - src_t_ns) * 1e-6)
        self._dispatch(msg, now_s)

    def _dispatch(self, msg: M, now_s: float) -> None:
        """After the bookkeeping: the per-sample hook, then the handler or its worker."""
        if self._every is not None:
            try:
                self._every(msg)
            except Exception:
                self._metrics.inc(f"{self._name}.handler_errors")
                log.exception("per-sample hook for %s failed", self.key)
        if self._worker is not None:
            with self._wake:
                if self._pending is not None:
                    self._conflated.value += 1
                self._pending = (msg, now_s)
                self._wake.notify()
            return
        lock = self._lock
        if lock is None:
            self._deliver(msg, now_s)
            return
        with lock:
            self._deliver(msg, now_s)

    def _rejected(self, exc: MessageError, sample: zenoh.Sample) -> None:
        metrics = self._metrics
        metrics.inc(f"{self._name}.rejected")
        metrics.inc(f"{self._name}.rejected.{exc.field}")
        if exc.kind not in self._logged:  # once per kind: a flood must not flood the log
            self._logged.add(exc.kind)
            log.warning("dropped a bad sample on %s: %s (counted from now on)",
                        sample.key_expr, exc)

    def _work(self) -> None:
        while True:
            with self._wake:
                while self._pending is None and not self._closed:
                    self._wake.wait()
                if self._closed:
                    return
            if self._lock is None:
                self.flush()
            else:
                with self._lock:  # take the sample only once we hold the node's lock: see flush
                    self.flush()

    def flush(self) -> None:
        """Handle the pending sample now, in this thread (conflating subscribers only).

        The node calls it, under its lock, before a control handler runs: a control action
        (calibrate) then sees every sample that arrived before it, as without conflation.
        """
        with self._wake:
            pending, self._pending = self._pending, None
        if pending is not None:
            self._deliver(*pending)

    def _deliver(self, msg: M, now_s: float) -> None:
        self.latest = msg
        self.latest_rx_s = now_s
        if self._handler is not None:
            try:
                self._handler(msg)
            except Exception as exc:  # never let a handler bug kill the zenoh thread
                self._handler_failed(exc)

    def _handler_failed(self, exc: BaseException) -> None:
        self._metrics.inc(f"{self._name}.handler_errors")
        log.error("handler for %s failed", self.key, exc_info=exc)

    def undeclare(self) -> None:
        try:
            self._sub.undeclare()
        except Exception:
            log.debug("subscriber undeclare raised", exc_info=True)
        if self._worker is not None:
            with self._wake:
                self._closed = True
                self._wake.notify()
            if self._worker is not threading.current_thread():
                self._worker.join(timeout=1.0)
