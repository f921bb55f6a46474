"""``teleop record --out FILE --duration S``: record a session for the ``replay`` backend.

Subscribes to ``teleop/<rig>/operator/**`` (and ``robot/**`` with ``--robot``) and writes
every sample as it arrived, with its receive time, to a session file
(:mod:`common.recording`): append-only records with length and CRC, an index at the end.
A recorder killed mid-write leaves a file whose complete records still replay.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from collections.abc import Sequence

from common.config import ConfigError, ZenohConfig
from common.recording import RecordingError, SessionWriter
from common.transport.session import close_session, open_session


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="teleop record", description=__doc__.splitlines()[0])
    p.add_argument("--out", "-o", required=True, help="session file to write")
    p.add_argument("--duration", type=float, default=0.0,
                   help="stop after S seconds (default: until Ctrl-C)")
    p.add_argument("--robot", action="store_true", help="also record robot/** messages")
    p.add_argument("--metrics", action="store_true",
                   help="also record metrics/** (service modes and counters, for analysis)")
    p.add_argument("--rig", default="sim", help="rig name (default sim)")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint (default: the local mesh of `teleop up`)")
    p.add_argument("--mode", default="peer", choices=("peer", "client"))
    p.add_argument("--base-port", type=int, default=7450,
                   help="first port of the local mesh of `teleop up` (default 7450)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        writer = SessionWriter(args.out, rig=args.rig,
                               meta={"robot": bool(args.robot), "metrics": bool(args.metrics),
                                     "argv": list(argv or [])})
    except RecordingError as exc:
        print(f"teleop record: {exc}", file=sys.stderr)
        return 2
    try:
        session = open_session(ZenohConfig(mode=args.mode, connect=args.connect, listen=[],
                                           local_base_port=args.base_port), None)
    except ConfigError as exc:
        writer.close()
        print(f"teleop record: {exc}", file=sys.stderr)
        return 2
    prefix = f"teleop/{args.rig}/"
    lock = threading.Lock()
    stop = threading.Event()

    def on_sample(sample) -> None:
        t_ns = time.time_ns()
        key = str(sample.key_expr)
        with lock:
            if not writer.closed:
                writer.write(t_ns, key[len(prefix):], sample.payload.to_bytes())

    subs = [session.declare_subscriber(prefix + "operator/**", on_sample)]
    if args.robot:
        subs.append(session.declare_subscriber(prefix + "robot/**", on_sample))
    if args.metrics:
        subs.append(session.declare_subscriber(prefix + "metrics/**", on_sample))
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    start_s = time.monotonic()
    stop.wait(args.duration or None)
    for sub in subs:
        sub.undeclare()
    with lock:
        writer.close()
    close_session(session)
    summary = {"out": args.out, "messages": writer.count,
               "duration_s": round(time.monotonic() - start_s, 3)}
    print(json.dumps(summary) if args.json else
          f"recorded {writer.count} messages in {summary['duration_s']} s to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
