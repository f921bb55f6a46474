"""``teleop bench transport``: ping-pong through the project's pub/sub vs raw Zenoh, same run.

Two echo processes run side by side: one is a project :class:`~common.runtime.Service`
(typed subscriber → validated decode → metrics → typed publisher), the other uses raw
zenoh calls only. The project path is the compiled hot path where it is installed
(:mod:`common.fastpath`; the result says which), else the Python one. This process sends
an ``ImuSample`` and times the round trip, in alternating blocks so both see the same
machine load. ``ratio_p50`` = project / raw.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Sequence

import numpy as np
import zenoh

from common.config import ServiceConfig, ZenohConfig, load_config, register
from common.fastpath import compiled
from common.messages import ImuSample
from common.runtime import Service, run_service, setup_logging
from common.transport import Node, open_session
from common.transport.local import free_loopback_port

PING_KEY = "bench/ping"
PONG_KEY = "bench/pong"
RAW_PING_KEY = "bench/raw/ping"
RAW_PONG_KEY = "bench/raw/pong"


@register("bench_echo")
class BenchEchoConfig(ServiceConfig):
    """The echo service of this benchmark (shared fields only)."""


class EchoService(Service):
    """Republishes every valid ``ImuSample`` from ``bench/ping`` on ``bench/pong``."""

    name = "bench_echo"

    def setup(self) -> None:
        pub = self.node.publisher(PONG_KEY, ImuSample)
        self.node.subscriber(PING_KEY, ImuSample, lambda m: pub.put(m, m.src_t_ns))


def _echo_raw(listen: str, rig: str) -> int:
    cfg = ZenohConfig(mode="peer", listen=[listen], connect=[])
    session = open_session(cfg, None)
    pub = session.declare_publisher(f"teleop/{rig}/{RAW_PONG_KEY}")
    session.declare_subscriber(f"teleop/{rig}/{RAW_PING_KEY}",
                               lambda s: pub.put(s.payload.to_bytes()))
    stop = threading.Event()
    import signal

    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    stop.wait()
    session.close()
    return 0


def _echo_project(listen: str | None, rig: str, connect: str | None = None,
                  mode: str = "peer") -> int:
    config = load_config("bench_echo", overrides=[
        f'rig="{rig}"', f'zenoh.mode="{mode}"',
        f'zenoh.listen=["{listen}"]' if listen else "zenoh.listen=[]",
        f'zenoh.connect=["{connect}"]' if connect else "zenoh.connect=[]",
        'log_level="warning"'])
    setup_logging(config.log_level)
    return run_service(EchoService, config)


def _wait_ready(ready: threading.Event, send, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not ready.is_set():
        if time.monotonic() > deadline:
            raise RuntimeError("echo process did not answer within 10 s")
        send()
        ready.wait(0.05)


def run(argv: Sequence[str] = ()) -> dict:
    """Run the benchmark; returns the result object."""
    p = argparse.ArgumentParser(prog="teleop bench transport")
    p.add_argument("--iterations", type=int, default=2000, help="round trips per path")
    p.add_argument("--block", type=int, default=100, help="round trips per alternating block")
    args, _ = p.parse_known_args(argv)
    rig = f"bench{os.getpid()}"
    port_project, port_raw = free_loopback_port(), free_loopback_port()
    ep_project, ep_raw = f"tcp/127.0.0.1:{port_project}", f"tcp/127.0.0.1:{port_raw}"
    me = [sys.executable, "-m", "benchmarks.transport"]
    procs = [
        subprocess.Popen([*me, "--role", "echo-project", "--listen", ep_project, "--rig", rig]),
        subprocess.Popen([*me, "--role", "echo-raw", "--listen", ep_raw, "--rig", rig]),
    ]
    session = open_session(ZenohConfig(mode="peer", connect=[ep_project, ep_raw]), None)
    node = Node(session, rig, "bench_transport")
    try:
        got = threading.Event()
        project_pub = node.publisher(PING_KEY, ImuSample)
        node.subscriber(PONG_KEY, ImuSample, lambda m: got.set())
        raw_pub = session.declare_publisher(f"teleop/{rig}/{RAW_PING_KEY}")
        def raw_received(sample: zenoh.Sample) -> None:
            # what any receiver does, raw or not: take the payload (the echoes do too). Left
            # out, the ratio would charge the project for reading bytes, not for checking them.
            sample.payload.to_bytes()
            got.set()

        raw_sub = session.declare_subscriber(f"teleop/{rig}/{RAW_PONG_KEY}", raw_received)
        sample = ImuSample(hand_quat=np.array([0.7071068, 0.0, 0.7071068, 0.0]))
        raw_payload = sample.stamped(1).encode()

        def project_once() -> None:
            project_pub.put(sample, time.time_ns())

        def raw_once() -> None:
            raw_pub.put(raw_payload)

        _wait_ready(got, project_once)
        got.clear()
        _wait_ready(got, raw_once)
        times = {"project": [], "raw": []}
        sends = {"project": project_once, "raw": raw_once}
        done = 0
        while done < args.iterations:
            n = min(args.block, args.iterations - done)
            for path in ("project", "raw"):
                send = sends[path]
                for _ in range(n):
                    got.clear()
                    t0 = time.perf_counter_ns()
                    send()
                    if not got.wait(1.0):
                        continue  # a lost sample: counted by its absence
                    times[path].append((time.perf_counter_ns() - t0) / 1e3)
            done += n
        raw_sub.undeclare()
    finally:
        node.close()
        session.close()
        for proc in procs:
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
    proj = np.array(times["project"])
    raw = np.array(times["raw"])
    result = {
        "benchmark": "transport",
        "iterations": args.iterations,
        "project_p50_us": float(np.percentile(proj, 50)),
        "project_p99_us": float(np.percentile(proj, 99)),
        "raw_p50_us": float(np.percentile(raw, 50)),
        "raw_p99_us": float(np.percentile(raw, 99)),
        "project_lost": args.iterations - len(proj),
        "raw_lost": args.iterations - len(raw),
        # which project path ran (DEXTELEOP_PURE_PYTHON=1 measures the Python one)
        "compiled_hot_path": compiled is not None,
    }
    result["ratio_p50"] = result["project_p50_us"] / result["raw_p50_us"]
    result["goal_ratio_p50_max"] = 1.2
    return result


def format_table(r: dict) -> str:
    """The result as a table for people."""
    return "\n".join([
        f"transport ping-pong, {r['iterations']} round trips per path (2 processes, loopback)",
        f"{'path':<10}{'p50 [us]':>12}{'p99 [us]':>12}{'lost':>8}",
        f"{'project':<10}{r['project_p50_us']:>12.1f}{r['project_p99_us']:>12.1f}"
        f"{r['project_lost']:>8}",
        f"{'raw zenoh':<10}{r['raw_p50_us']:>12.1f}{r['raw_p99_us']:>12.1f}{r['raw_lost']:>8}",
        f"ratio p50 (project / raw): {r['ratio_p50']:.3f}   goal <= {r['goal_ratio_p50_max']}",
        "project hot path: " + ("compiled (common/_fastpath.c)" if r["compiled_hot_path"]
                                else "Python (DEXTELEOP_PURE_PYTHON=1 or no C compiler)"),
    ])


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog="teleop bench transport")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--role", choices=("bench", "echo-project", "echo-raw"), default="bench",
                   help=argparse.SUPPRESS)
    p.add_argument("--listen", help=argparse.SUPPRESS)
    p.add_argument("--rig", help=argparse.SUPPRESS)
    p.add_argument("--connect", help=argparse.SUPPRESS)
    p.add_argument("--mode", default="peer", help=argparse.SUPPRESS)
    args, rest = p.parse_known_args(argv)
    if args.role == "echo-project":
        return _echo_project(args.listen, args.rig, args.connect, args.mode)
    if args.role == "echo-raw":
        return _echo_raw(args.listen, args.rig)
    result = run(rest)
    print(json.dumps(result) if args.json else format_table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
