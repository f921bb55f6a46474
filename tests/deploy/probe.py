"""A Zenoh client the deployment tests run *inside* a container on one of the stack's networks.

    python3 probe.py --connect tls/router-operator:7447 --identity /id <command> [args]

It opens a session the way every service does (``common.transport.open_session`` from a
``ZenohConfig``), so it exercises the project's TLS settings too. ``--identity none``
connects with the CA only (no client certificate). Every command prints one JSON line
on stdout: the tests read the container's log. Exit code 3: could not connect. SIGTERM
ends a listening command early, with its report.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time

import numpy as np

from common.config import TlsConfig, ZenohConfig
from common.messages import ArmTarget, ControlReply, ControlRequest, RobotState
from common.transport import call_control, full_key, open_session

RIG = "sim"
ARM_TARGET_DOF = 9
#: set by SIGTERM (``docker stop``): the listening commands end early and still report
STOP = threading.Event()


def _session(args: argparse.Namespace):
    tls = TlsConfig(root_ca_certificate=args.ca, verify_name_on_connect=True)
    if args.identity != "none":
        tls = TlsConfig(root_ca_certificate=args.ca, enable_mtls=True,
                        connect_certificate=f"{args.identity}/cert.pem",
                        connect_private_key=f"{args.identity}/key.pem")
    cfg = ZenohConfig(mode="client", connect=[args.connect], tls=tls,
                      client_connect_timeout_s=args.connect_timeout_s)
    return open_session(cfg, None)


def _emit(obj: dict) -> None:
    print(json.dumps(obj), flush=True)


def _wait_for_subscriber(pub, timeout_s: float) -> bool:
    """Wait until the fabric has told this client of a matching subscriber: puts before
    that are dropped at the source, which would read as the router's doing."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pub.matching_status.matching:
            return True
        time.sleep(0.05)
    return False


def cmd_listen(session, args) -> dict:
    """Count samples per key under teleop/<rig>/ for ``--seconds``."""
    counts: dict[str, int] = {}
    lock = threading.Lock()

    def on_sample(sample) -> None:
        with lock:
            key = str(sample.key_expr)
            counts[key] = counts.get(key, 0) + 1

    sub = session.declare_subscriber(full_key(RIG, args.key), on_sample)
    _emit({"ready": True})
    STOP.wait(args.seconds)
    sub.undeclare()
    return {"counts": counts}


def cmd_put_arm_target(session, args) -> dict:
    """Publish valid ArmTargets (all joints at ``--q``) at ``--rate-hz`` for ``--seconds``."""
    pub = session.declare_publisher(full_key(RIG, "robot/arm/target"))
    matched = _wait_for_subscriber(pub, args.wait_match_s)
    q_rad = np.full(ARM_TARGET_DOF, args.q, dtype=float)
    period_s = 1.0 / args.rate_hz
    end_s = time.monotonic() + args.seconds
    sent = 0
    while time.monotonic() < end_s:
        now_ns = time.time_ns()
        msg = ArmTarget(q_rad=q_rad).stamped(sent, now_ns)
        msg.src_t_ns = now_ns
        pub.put(msg.encode())
        sent += 1
        time.sleep(period_s)
    return {"sent": sent, "matched": matched}


def cmd_put(session, args) -> dict:
    """Put opaque bytes on ``--key`` at ``--rate-hz`` for ``--seconds`` (routing, not decoding)."""
    pub = session.declare_publisher(full_key(RIG, args.key))
    matched = _wait_for_subscriber(pub, args.wait_match_s)
    end_s = time.monotonic() + args.seconds
    sent = 0
    while time.monotonic() < end_s:
        pub.put(b"probe")
        sent += 1
        time.sleep(1.0 / args.rate_hz)
    return {"sent": sent, "matched": matched}


def cmd_serve_control(session, args) -> dict:
    """Answer ``control/<action>`` queries for ``--seconds``; count the ones that arrived."""
    got = []

    def on_query(query) -> None:
        got.append(time.time())
        query.reply(str(query.key_expr), ControlReply(ok=True, message="probe").stamped(0).encode())

    q = session.declare_queryable(full_key(RIG, f"control/{args.action}"), on_query)
    _emit({"ready": True})
    STOP.wait(args.seconds)
    q.undeclare()
    return {"queries": len(got)}


def cmd_control(session, args) -> dict:
    """Call ``control/<action>`` once; report the reply or the timeout."""
    try:
        reply = call_control(session, RIG, args.action, timeout_s=args.seconds)
    except TimeoutError as exc:
        return {"answered": False, "error": str(exc)}
    return {"answered": True, "ok": reply.ok, "message": reply.message, "mode": reply.mode}


def cmd_watch_state(session, args) -> dict:
    """Record robot/state for ``--seconds``: (time, mode, arm q, reason) at most every 50 ms;
    every mode change is recorded however soon it follows the previous row."""
    rows: list[list] = []
    last = [0.0]

    def on_sample(sample) -> None:
        now_s = time.time()
        try:
            state = RobotState.decode(sample.payload.to_bytes())
        except Exception:  # a malformed sample is the stack's bug, not the probe's
            rows.append([now_s, "undecodable", [], ""])
            return
        changed = not rows or rows[-1][1] != state.mode
        if now_s - last[0] < 0.05 and not changed:
            return
        last[0] = now_s
        rows.append([now_s, state.mode, [float(x) for x in state.q_rad[:ARM_TARGET_DOF]],
                     state.reason])

    sub = session.declare_subscriber(full_key(RIG, "robot/state"), on_sample)
    _emit({"ready": True})
    STOP.wait(args.seconds)
    sub.undeclare()
    return {"states": rows}


COMMANDS = {
    "connect": lambda session, args: {},
    "listen": cmd_listen,
    "put": cmd_put,
    "put-arm-target": cmd_put_arm_target,
    "serve-control": cmd_serve_control,
    "control": cmd_control,
    "watch-state": cmd_watch_state,
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--connect", required=True, help="router endpoint, e.g. tls/router-robot:7447")
    p.add_argument("--identity", default="/etc/dexteleop/certs/identity",
                   help="directory with cert.pem + key.pem, or 'none'")
    p.add_argument("--ca", default="/etc/dexteleop/certs/ca.pem")
    p.add_argument("--connect-timeout-s", type=float, default=5.0)
    p.add_argument("command", choices=sorted(COMMANDS))
    p.add_argument("--key", default="**", help="listen, put: key under teleop/<rig>/")
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--rate-hz", type=float, default=50.0)
    p.add_argument("--q", type=float, default=0.0, help="put-arm-target: every joint [rad]")
    p.add_argument("--action", default="arm")
    p.add_argument("--wait-match-s", type=float, default=5.0,
                   help="put, put-arm-target: wait this long for a subscriber to be known")
    args = p.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: STOP.set())
    try:
        session = _session(args)
    except Exception as exc:  # ConfigError carries Zenoh's reason
        _emit({"connected": False, "error": str(exc)})
        return 3
    try:
        result = COMMANDS[args.command](session, args)
        _emit({"connected": True, **result})
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())


# keep the imported names used (ControlRequest documents the payload call_control sends)
_ = ControlRequest
