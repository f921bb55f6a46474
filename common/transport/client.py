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


def call_control_all(session: zenoh.Session, rig: str, action: str, args: dict | None = None,
                     timeout_s: float = 2.0) -> list[tuple[str, ControlReply]]:
    """Ask every service serving ``control/<action>``; ``[(replier key, reply), …]``.

    Several services may serve one action (``calibrate``: both mappers). Zenoh merges
    replies on the same key by default, which would hide all but one: merging is off here.
    """
    request = ControlRequest(action=action, args=args or {}).stamped(0)
    key = full_key(rig, f"control/{action}")
    replies: list[tuple[str, ControlReply]] = []
    for reply in session.get(key, payload=request.encode(), timeout=timeout_s,
                             consolidation=zenoh.ConsolidationMode.NONE):
        if reply.ok is not None:
            try:
                replies.append((str(reply.ok.key_expr),
                                ControlReply.decode(reply.ok.payload.to_bytes())))
            except MessageError as exc:
                replies.append((str(reply.ok.key_expr),
                                ControlReply(ok=False, message=f"unreadable reply: {exc}")))
        else:
            replies.append((key, ControlReply(
                ok=False, message=f"error reply: {reply.err.payload.to_string()}")))
    return replies


def call_control(session: zenoh.Session, rig: str, action: str,
                 args: dict | None = None, timeout_s: float = 2.0) -> ControlReply:
    """Ask for ``control/<action>``; one reply, which is ok only if every server said ok.

    Raises:
        TimeoutError: no service answered within ``timeout_s`` (is it running? same rig?).
    """
    replies = call_control_all(session, rig, action, args, timeout_s)
    if not replies:
        raise TimeoutError(f"no answer on {full_key(rig, 'control/' + action)} within "
                           f"{timeout_s} s: is the service running on rig {rig!r}?")
    if len(replies) == 1:
        return replies[0][1]
    failed = [r for _, r in replies if not r.ok]
    first = failed[0] if failed else replies[0][1]
    message = "; ".join(r.message for _, r in replies if r.message)
    return ControlReply(ok=not failed, message=message, mode=first.mode)
