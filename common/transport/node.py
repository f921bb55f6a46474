"""A service's handle on the fabric: its session, declarations, liveliness and metrics."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any, TypeVar

import zenoh

from common.fastpath import compiled
from common.messages import ControlReply, ControlRequest, Message, MessageError, Metrics
from common.transport.metrics import MetricsRegistry
from common.transport.pubsub import Publisher, Subscriber, full_key

log = logging.getLogger(__name__)
M = TypeVar("M", bound=Message)
ControlHandler = Callable[[ControlRequest], ControlReply]


class Node:
    """Declares typed publishers, subscribers and control queryables for one service.

    Keys are relative (``robot/state``); the node prefixes ``teleop/<rig>/``. Every
    callback of the node runs under :attr:`lock` (the service runtime's tick does too), so
    a service's state is touched by one thread at a time.
    """

    def __init__(self, session: zenoh.Session, rig: str, service: str) -> None:
        self.session = session
        self.rig = rig
        self.service = service
        self.metrics = MetricsRegistry()
        # which hot path this process runs, for `teleop status` (an image without the
        # compiled part still works, only slower: this is where one sees it)
        self.metrics.set_value("hot_path", "python" if compiled is None else "compiled")
        self.lock = threading.RLock()
        self._declared: list = []
        self._token = session.liveliness().declare_token(full_key(rig, f"@alive/{service}"))
        self._metrics_pub = Publisher(session, full_key(rig, f"metrics/{service}"), Metrics,
                                      self.metrics, "metrics.published")

    def key(self, relative_key: str) -> str:
        """The full key of ``relative_key``."""
        return full_key(self.rig, relative_key)

    def publisher(self, relative_key: str, msg_type: type[M]) -> Publisher[M]:
        """A publisher of ``msg_type`` on ``relative_key``; counts ``<key>.published``."""
        pub = Publisher(self.session, self.key(relative_key), msg_type, self.metrics,
                        f"{relative_key}.published")
        self._declared.append(pub)
        return pub

    def subscriber(self, relative_key: str, msg_type: type[M],
                   handler: Callable[[M], None] | None = None,
                   conflate: bool = False,
                   every: Callable[[M], None] | None = None) -> Subscriber[M]:
        """A validating subscriber; ``handler(msg)`` runs under :attr:`lock` for valid samples.

        ``conflate=True``: the handler sees only the newest sample (for slow handlers such as
        solvers), ``every(msg)`` for per-sample bookkeeping even then (see
        :class:`~common.transport.pubsub.Subscriber`).
        """
        sub = Subscriber(self.session, self.key(relative_key), msg_type, handler, self.metrics,
                         relative_key, self.lock, conflate, every)
        self._declared.append(sub)
        return sub

    def control(self, action: str, handler: ControlHandler) -> None:
        """Serve ``control/<action>``: the handler gets the request, returns the reply."""
        key = self.key(f"control/{action}")

        def on_query(query: zenoh.Query) -> None:
            try:
                payload = query.payload
                if payload is None or len(payload.to_bytes()) == 0:
                    request = ControlRequest(action=action)
                else:
                    request = ControlRequest.decode(payload.to_bytes())
                with self.lock:
                    for item in self._declared:  # samples that came first are handled first
                        if isinstance(item, Subscriber):
                            item.flush()
                    reply = handler(request)
                self.metrics.inc(f"control.{action}")
            except MessageError as exc:
                reply = ControlReply(ok=False, message=f"bad request: {exc}")
            except Exception as exc:  # the caller must get an answer, not a timeout
                log.exception("control/%s failed", action)
                reply = ControlReply(ok=False, message=f"{type(exc).__name__}: {exc}")
            query.reply(key, reply.stamped(0).encode())

        self._declared.append(self.session.declare_queryable(key, on_query))

    def publish_metrics(self, extra_values: dict[str, float | str] | None = None) -> None:
        """Publish the counters, latency summaries and gauges on ``metrics/<service>``."""
        counters, latency, values = self.metrics.snapshot()
        if extra_values:
            values.update(extra_values)
        self._metrics_pub.put(Metrics(service=self.service, counters=counters,
                                      latency_ms=latency, values=values))

    def close_inputs(self) -> None:
        """Undeclare the subscribers and control queryables, keep the publishers: after this
        no handler starts, so a service can tear down what handlers use and still publish a
        last message. Call it without holding :attr:`lock` (a running handler may need it)."""
        keep = []
        for item in reversed(self._declared):
            if isinstance(item, Publisher):
                keep.append(item)
            else:
                _undeclare_quietly(item)
        self._declared = keep[::-1]

    def close(self) -> None:
        """Undeclare everything (the session itself is closed by the runtime)."""
        self.close_inputs()
        for item in reversed(self._declared):  # the publishers close_inputs kept
            _undeclare_quietly(item)
        self._declared.clear()
        self._metrics_pub.undeclare()
        _undeclare_quietly(self._token)


def _undeclare_quietly(item: Any) -> None:
    """Undeclare a zenoh entity at shutdown; one that is already gone is not an error."""
    try:
        item.undeclare()
    except Exception:
        log.debug("undeclare of %r raised", item, exc_info=True)
