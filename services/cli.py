"""The ``teleop`` command: run a service, the whole stack, a benchmark, or inspect the fabric."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from collections.abc import Sequence

SERVICES = ("capture", "hand_mapper", "arm_mapper", "exoskeleton_driver", "force_mapper",
            "robot_driver", "router")
BENCHMARKS = ("transport", "hand", "arm", "force", "pipeline", "experiments")


def _run(argv: Sequence[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: teleop run <service> [options]\nservices: " + ", ".join(SERVICES))
        return 0 if argv else 2
    service, rest = argv[0].replace("-", "_"), list(argv[1:])
    if service not in SERVICES:
        print(f"teleop run: unknown service {argv[0]!r}; services: {', '.join(SERVICES)}",
              file=sys.stderr)
        return 2
    module = importlib.import_module(f"services.{service}.__main__")
    return module.main(rest)


def _bench(argv: Sequence[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: teleop bench <name> [--json] [options]\nbenchmarks: " + ", ".join(BENCHMARKS))
        return 0 if argv else 2
    name = argv[0]
    if name not in BENCHMARKS:
        print(f"teleop bench: unknown benchmark {name!r}; benchmarks: {', '.join(BENCHMARKS)}",
              file=sys.stderr)
        return 2
    module = importlib.import_module(f"benchmarks.{name}")
    return module.main(list(argv[1:]))


def _tool_session(args: argparse.Namespace):
    """A session for a tool: from ``--config`` (the ``[cli]`` section + shared settings, e.g.
    a deployment's TLS identity) when given, else from the flags (default: the local mesh)."""
    from common.config import ZenohConfig, load_config
    from common.transport import open_session

    if args.config:
        overrides = list(args.set)
        if args.connect:
            overrides.append("zenoh.connect=[" + ", ".join(f'"{c}"' for c in args.connect) + "]")
        tool_cfg = load_config("cli", args.config, overrides)
        if args.rig_from_config:
            args.rig = tool_cfg.rig
        return open_session(tool_cfg.zenoh, None)
    cfg = ZenohConfig(mode=args.mode, connect=args.connect or [], listen=[],
                      local_base_port=args.base_port)
    return open_session(cfg, None)


def _tool_parser(prog: str, description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--rig", default=None, help="rig name (default sim, or the config's)")
    p.add_argument("--config", "-c", help="TOML config ([cli] section + shared zenoh/TLS)")
    p.add_argument("--set", "-s", action="append", default=[], metavar="PATH=VALUE",
                   help="override a config field (with --config)")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint (default: the local mesh of `teleop up`)")
    p.add_argument("--mode", default="peer", choices=("peer", "client"))
    p.add_argument("--base-port", type=int, default=7450,
                   help="first port of the local mesh of `teleop up` (default 7450)")
    return p


def _parse_tool_args(p: argparse.ArgumentParser, argv: Sequence[str]) -> argparse.Namespace:
    args = p.parse_args(argv)
    args.rig_from_config = args.rig is None and bool(args.config)
    if args.rig is None:
        args.rig = "sim"
    return args


def _control(argv: Sequence[str]) -> int:
    from common.config import parse_literal
    from common.transport import call_control_all

    p = _tool_parser("teleop control", "call a control action (arm, hold, estop, reset, "
                     "clutch, calibrate, scene_reset, …) and print every reply")
    p.add_argument("action", help="the action: control/<action>")
    p.add_argument("args", nargs="*", metavar="KEY=VALUE", help="request arguments")
    p.add_argument("--timeout-s", type=float, default=2.0)
    args = _parse_tool_args(p, argv)
    request_args = {}
    for item in args.args:
        if "=" not in item:
            p.error(f"argument {item!r}: expected KEY=VALUE")
        key, value = item.split("=", 1)
        request_args[key] = parse_literal(value)
    session = _tool_session(args)
    try:
        time.sleep(0.3)  # let the session find its peers before asking
        replies = call_control_all(session, args.rig, args.action, request_args, args.timeout_s)
    finally:
        session.close()
    if not replies:
        print(f"teleop control: nobody serves control/{args.action} on rig {args.rig!r}",
              file=sys.stderr)
        return 1
    for key, reply in replies:
        print(json.dumps({"from": key, "ok": reply.ok, "message": reply.message,
                          "mode": reply.mode}))
    return 0 if all(r.ok for _, r in replies) else 1


def _status(argv: Sequence[str]) -> int:
    from common.transport import alive_services, collect_metrics

    p = _tool_parser("teleop status", "live services (liveliness) and their counters")
    p.add_argument("--json", action="store_true", help="one JSON object")
    p.add_argument("--watch", action="store_true", help="refresh every second until Ctrl-C")
    p.add_argument("--listen-s", type=float, default=1.2,
                   help="how long to listen for metrics [s]")
    args = _parse_tool_args(p, argv)
    session = _tool_session(args)
    try:
        while True:
            alive = alive_services(session, args.rig)
            metrics = collect_metrics(session, args.rig, args.listen_s)
            report = {name: {"alive": True} for name in alive}
            for name, m in metrics.items():
                entry = report.setdefault(name, {"alive": name in alive})
                entry.update(counters=m.counters, latency_ms=m.latency_ms, values=m.values)
            if args.json:
                print(json.dumps({"rig": args.rig, "services": report}), flush=True)
            else:
                print(format_status(args.rig, report), flush=True)
            if not args.watch:
                return 0
            time.sleep(1.0)
    except KeyboardInterrupt:
        return 0
    finally:
        session.close()


def format_status(rig: str, report: dict) -> str:
    """A table a person can read: one line per service."""
    lines = [f"rig {rig}: {sum(1 for r in report.values() if r.get('alive'))} service(s) alive"]
    for name in sorted(report):
        entry = report[name]
        state = "alive" if entry.get("alive") else "gone "
        counters = entry.get("counters", {})
        shown = ", ".join(f"{k}={v}" for k, v in sorted(counters.items())
                          if not k.startswith("metrics."))
        values = entry.get("values", {})
        vals = ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                         for k, v in sorted(values.items()))
        lines.append(f"  {name:<20} {state}  {shown}" + (f"  [{vals}]" if vals else ""))
    return "\n".join(lines)


def _echo(argv: Sequence[str]) -> int:
    import zenoh

    from common.messages import MessageError, decode_any

    p = _tool_parser("teleop echo", "decode and print the messages on a key expression")
    p.add_argument("key_expr", help="relative to teleop/<rig>/, e.g. robot/state or operator/**")
    p.add_argument("--count", "-n", type=int, default=0, help="stop after N messages")
    p.add_argument("--duration", type=float, default=0.0, help="stop after S seconds")
    args = _parse_tool_args(p, argv)
    prefix = f"teleop/{args.rig}/"
    session = _tool_session(args)
    seen = [0]
    done = __import__("threading").Event()

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        rel = key[len(prefix):] if key.startswith(prefix) else key
        try:
            msg = decode_any(sample.payload.to_bytes(), rel)
            text = json.dumps({"key": rel, **msg.to_dict()})
        except MessageError as exc:
            text = json.dumps({"key": rel, "rejected": str(exc)})
        print(text, flush=True)
        seen[0] += 1
        if args.count and seen[0] >= args.count:
            done.set()

    sub = session.declare_subscriber(prefix + args.key_expr, on_sample)
    try:
        done.wait(args.duration or None)
    except KeyboardInterrupt:
        pass
    finally:
        sub.undeclare()
        session.close()
    return 0


def _delegate(module_name: str, argv: Sequence[str]) -> int:
    module = importlib.import_module(module_name)
    return module.main(list(argv))


USAGE = """usage: teleop <command> [args]

commands:
  run <service> …     run one service (capture, hand_mapper, arm_mapper, exoskeleton_driver,
                      force_mapper, robot_driver, router)
  up …                the whole simulated stack on this machine
  bench <name> …      a benchmark (transport, hand, arm, force, pipeline, experiments)
  status              live services and their counters
  echo <key-expr>     decode and print messages
  control <action>    call control/<action> (arm, hold, estop, reset, clutch, calibrate, …)
  record …            record a session to a file (for the replay backend)
  models check|render robot model report and pictures
"""


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command == "run":
        return _run(rest)
    if command == "bench":
        return _bench(rest)
    if command == "status":
        return _status(rest)
    if command == "echo":
        return _echo(rest)
    if command == "control":
        return _control(rest)
    if command == "up":
        return _delegate("services.up", rest)
    if command == "record":
        return _delegate("services.record", rest)
    if command == "models":
        return _delegate("common.models.cli", rest)
    print(f"teleop: unknown command {command!r}\n{USAGE}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
