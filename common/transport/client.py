"""What tools do on the fabric: list live services, read metrics, call control actions."""

from __future__ import annotations

import time

import zenoh

from common.messages import ControlReply, ControlRequest, MessageError, Metrics
from common.transport.pubsub import full_key


def alive_services(session: zenoh.Session, rig: str, timeout_s: float = 1.0) -> list[str]:
    """Names of the services whose liveliness token is declared on ``rig`` now."""
    prefix = full_key(rig, "@alive/")
    names = []
    for reply in session.liveliness().get(prefix + "*", timeout=timeout_s):
        if reply.ok is not None:
            key = str(reply.ok.key_expr)
            names.append(key[len(prefix):])
    return sorted(set(names))


def collect_metrics(session: zenoh.Session, rig: str, duration_s: float) -> dict[str, Metrics]:
    """The newest metrics message of each service seen within ``duration_s``."""
    latest: dict[str, Metrics] = {}

    def on_sample(sample: zenoh.Sample) -> None:
        try:
            m = Metrics.decode(sample.payload.to_bytes())
        except MessageError:
            return
        latest[m.service] = m

    sub = session.declare_subscriber(full_key(rig, "metrics/*"), on_sample)
    time.sleep(duration_s)
    sub.undeclare()
    return latest


def call_control(session: zenoh.Session, rig: str, action: str,
                 args: dict | None = None, timeout_s: float = 2.0) -> ControlReply:
    """Ask for ``control/<action>``; returns the first reply.

    Raises:
        TimeoutError: no service answered within ``timeout_s`` (is it running? same rig?).
    """
    request = ControlRequest(action=action, args=args or {}).stamped(0)
    key = full_key(rig, f"control/{action}")
    for reply in session.get(key, payload=request.encode(), timeout=timeout_s):
        if reply.ok is not None:
            try:
                return ControlReply.decode(reply.ok.payload.to_bytes())
            except MessageError as exc:
                return ControlReply(ok=False, message=f"unreadable reply: {exc}")
        return ControlReply(ok=False, message=f"error reply: {reply.err.payload.to_string()}")
    raise TimeoutError(f"no answer on {key} within {timeout_s} s: is the service running on "
                       f"rig {rig!r}?")
