"""``teleop bench force``: a fingertip-force publish -> its EXO_FORCE_CMD frame on the CAN bus.

The real multi-process path: this process publishes ``FingertipForce`` on
``robot/fingertip_force`` at 500 Hz; the ``force_mapper`` process (eq 9) publishes
``operator/feedback``; the ``exoskeleton_driver`` process sends EXO_FORCE_CMD on a
python-can ``udp_multicast`` bus where the simulated exoskeleton (its own process)
answers with heartbeats, and where this process listens too. Everything runs inside a
throw-away network namespace (its loopback carries the multicast CAN bus and the Zenoh
loopback mesh), so the run touches no real network.

Latency = kernel receive timestamp of the CAN frame on this process's socket − wall time
just before the publish (one host clock). Each sample's forces are chosen so that the
commanded thumb/index pair is unique over the run and changes by one 0.002 N quantum per
sample (a "snake" over a grid), so the rate limiter never alters it and keep-alive frames
(which repeat the last value) are ignored. ``lost`` counts samples whose value never
appeared on the bus: dropped, or overtaken while a watchdog had the driver at zero (a
process starved for longer than a timeout on a loaded host shows up here, and in the tail).
``raw_hop_p50_ms`` is a one-way raw Zenoh hop
(publish -> Python callback in another process) measured in the same run, interleaved.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from common.can.netns import MulticastNetns, NetnsUnavailableError

RAW_PING_KEY = "teleop/bench_force/raw/ping"
RAW_PONG_KEY = "teleop/bench_force/raw/pong"
RAW_ECHO_PORT_OFFSET = 40  # raw echo listens on local_base_port + this
GRID = 100  # thumb x index codes in the snake: GRID**2 unique samples (grown for long runs)
BASE_FORCE_N = 0.2  # lowest commanded force in the snake [N]
RESOLUTION_N = 0.002  # EXO_FORCE_CMD quantum [N] (checked against the DBC at run time)


# ----------------------------------------------------------------- the chain of processes


class ForceChain:
    """The force-feedback processes on one udp_multicast CAN bus (inside a namespace).

    Args:
        wrap: turns an argv into the command that runs it in the namespace (identity when
            this process is already inside it).
        log_dir: where each process's stderr goes (kept for post-mortems).
        driver_sets / mapper_sets: extra ``--set path=value`` for the two services.
        device_args: extra arguments for ``python -m common.sim.exoskeleton``.
        raw_echo_port: also start a raw Zenoh echo on this loopback port (benchmarks).
        raw_echo_priority: its SCHED_FIFO priority (0: the normal scheduler).
    """

    def __init__(
        self,
        wrap: Callable[[list[str]], list[str]],
        log_dir: Path,
        driver_sets: Sequence[str] = (),
        mapper_sets: Sequence[str] = (),
        device_args: Sequence[str] = (),
        raw_echo_port: int | None = None,
        raw_echo_priority: int = 0,
    ) -> None:
        py = sys.executable
        self.commands: dict[str, list[str]] = {
            "device": [py, "-m", "common.sim.exoskeleton", "--interface", "udp_multicast",
                       *device_args],
            "force_mapper": [py, "-m", "services.force_mapper", "--log-level", "warning",
                             *_sets(mapper_sets)],
            "exoskeleton_driver": [py, "-m", "services.exoskeleton_driver", "--log-level",
                                   "warning", "--set", 'can_interface="udp_multicast"',
                                   "--set", "simulate_device=false", *_sets(driver_sets)],
        }
        if raw_echo_port is not None:
            self.commands["raw_echo"] = [py, "-m", "benchmarks.force", "--role", "raw-echo",
                                         "--port", str(raw_echo_port),
                                         "--realtime-priority", str(raw_echo_priority)]
        self._wrap = wrap
        self.log_dir = Path(log_dir)
        self.procs: dict[str, subprocess.Popen] = {}

    def __enter__(self) -> ForceChain:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        try:
            for name in self.commands:
                self._spawn(name)
        except Exception:
            self.stop()
            raise
        return self

    def _spawn(self, name: str) -> None:
        repo = str(Path(__file__).resolve().parents[1])
        env = dict(os.environ, PYTHONPATH=repo + os.pathsep + os.environ.get("PYTHONPATH", ""))
        with open(self.log_dir / f"{name}.log", "ab") as err:
            self.procs[name] = subprocess.Popen(self._wrap(self.commands[name]),
                                                stdout=subprocess.DEVNULL, stderr=err, env=env,
                                                cwd=repo)

    def restart(self, name: str, sets: Sequence[str] = ()) -> None:
        """Stop one process and start it again with extra ``--set`` overrides (services)."""
        proc = self.procs.pop(name)
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(2)
        self.commands[name] = [*self.commands[name], *_sets(sets)]
        self._spawn(name)

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def signal(self, name: str, sig: int) -> None:
        """Send a signal to one process (`ip netns exec` execs, so the PID is the process)."""
        self.procs[name].send_signal(sig)

    def check_alive(self) -> None:
        """Raise if a process died, with the tail of its log."""
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                tail = (self.log_dir / f"{name}.log").read_text(errors="replace")[-2000:]
                raise RuntimeError(f"{name} exited with {proc.returncode}:\n{tail}")

    def stop(self) -> None:
        """SIGTERM everything, then SIGKILL what is left after 5 s."""
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in self.procs.values():
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(2)
        self.procs.clear()


def _sets(items: Sequence[str]) -> list[str]:
    out: list[str] = []
    for item in items:
        out += ["--set", item]
    return out


# ----------------------------------------------------------------- raw echo (a role)


def _raw_echo(port: int, realtime_priority: int = 0) -> int:
    from common.config import ZenohConfig
    from common.runtime import use_realtime_priority
    from common.transport import open_session

    if realtime_priority:  # scheduled like the services it is compared with
        use_realtime_priority(realtime_priority)

    session = open_session(ZenohConfig(mode="peer", listen=[f"tcp/127.0.0.1:{port}"]), None)
    pub = session.declare_publisher(RAW_PONG_KEY)

    def on_ping(sample) -> None:
        t_rx = time.time_ns()
        pub.put(sample.payload.to_bytes() + struct.pack("<q", t_rx))

    sub = session.declare_subscriber(RAW_PING_KEY, on_ping)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    stop.wait()
    sub.undeclare()
    session.close()
    return 0


# ----------------------------------------------------------------- the measurement


def snake_codes(n: int, grid: int = GRID) -> np.ndarray:
    """(n, 2) integer codes: a boustrophedon walk over a grid x grid square, then back.

    Consecutive rows differ by exactly one unit in one column, so a rate limiter never bites.
    """
    idx = np.arange(n) % (2 * grid * grid)
    forward = np.where(idx < grid * grid, idx, 2 * grid * grid - 1 - idx)
    index_code = forward // grid
    thumb_code = np.where(index_code % 2 == 0, forward % grid, grid - 1 - forward % grid)
    return np.stack([thumb_code, index_code], axis=1)


def _measure(args: argparse.Namespace) -> dict:
    import zenoh  # noqa: F401  (fail early with a clear import error)

    from common.can.bus import open_bus
    from common.can.exoskeleton import ExoCodec, ForceCommand
    from common.config import ZenohConfig
    from common.force import ForceLawParams, inverse_force_law_n
    from common.messages import FingertipForce
    from common.runtime import granted_realtime_priority, use_realtime_priority
    from common.transport import open_session
    from common.transport.local import local_mesh

    codec = ExoCodec()
    if abs(codec.force_resolution_n - RESOLUTION_N) > 1e-12:
        raise RuntimeError("the DBC's force resolution changed; update RESOLUTION_N")
    law = ForceLawParams()
    n = args.samples
    period_s = 1.0 / args.rate_hz
    grid = max(GRID, math.ceil(math.sqrt(args.warmup + n)))  # every sample's pair unique
    base_code = round(BASE_FORCE_N / RESOLUTION_N)
    if (base_code + grid) * RESOLUTION_N >= 0.995 * law.sigma_n * law.xi:
        raise ValueError(f"{args.warmup + n} samples need forces beyond eq 9's range; "
                         "use fewer --samples")
    codes = snake_codes(args.warmup + n, grid)
    f_h = (codes + base_code) * RESOLUTION_N  # commanded thumb, index [N]
    f_r = inverse_force_law_n(f_h, law)  # robot forces that eq 9 maps onto them
    # A lookup from the decoded (thumb, index) raw pair to the sample number.
    key_to_sample = {(int(a) + base_code, int(b) + base_code): i
                     for i, (a, b) in enumerate(codes)}

    raw_port = args.base_port + RAW_ECHO_PORT_OFFSET
    log_dir = Path(args.log_dir or tempfile.mkdtemp(prefix="bench-force-"))
    priority = granted_realtime_priority(args.realtime_priority)
    if priority:  # this process publishes like the robot driver would: same scheduling
        use_realtime_priority(priority)
    service_sets = [f"zenoh.local_base_port={args.base_port}", f"realtime_priority={priority}"]
    with ForceChain(lambda a: a, log_dir, driver_sets=service_sets, mapper_sets=service_sets,
                    raw_echo_port=raw_port, raw_echo_priority=priority) as chain:
        bus = open_bus("udp_multicast")
        _, connect = local_mesh(None, args.base_port)
        session = open_session(ZenohConfig(mode="peer", connect=[*connect,
                                                                  f"tcp/127.0.0.1:{raw_port}"]))
        try:
            frame_t = np.full(len(codes), np.nan)  # first frame per sample: kernel rx time [s]
            stop = threading.Event()
            frames_seen = [0]

            def listen() -> None:
                cmd_id = codec.ids.force_cmd
                while not stop.is_set():
                    msg = bus.recv(0.05)
                    if msg is None or msg.arbitration_id != cmd_id:
                        continue
                    frame = codec.decode(msg)
                    if not isinstance(frame, ForceCommand):
                        continue
                    frames_seen[0] += 1
                    key = (round(frame.force_n[0] / RESOLUTION_N),
                           round(frame.force_n[1] / RESOLUTION_N))
                    i = key_to_sample.get(key)
                    if i is not None and np.isnan(frame_t[i]):
                        frame_t[i] = msg.timestamp

            listener = threading.Thread(target=listen, daemon=True)
            listener.start()
            raw_hops_ms: list[float] = []

            def on_pong(sample) -> None:
                t_tx, t_rx = struct.unpack("<qq", sample.payload.to_bytes())
                raw_hops_ms.append((t_rx - t_tx) * 1e-6)

            raw_sub = session.declare_subscriber(RAW_PONG_KEY, on_pong)
            force_pub = session.declare_publisher("teleop/sim/robot/fingertip_force")
            raw_pub = session.declare_publisher(RAW_PING_KEY)
            msg = FingertipForce(forces_n=np.zeros(15))
            pub_t = np.full(len(codes), np.nan)

            def publish(i: int) -> None:
                msg.forces_n[2] = f_r[i, 0]  # thumb z
                msg.forces_n[5] = f_r[i, 1]  # index z
                msg.seq = i + 1
                msg.t_ns = msg.src_t_ns = time.time_ns()
                payload = msg.encode()
                t = time.time_ns()  # after encoding: the clock starts at the hand-off to Zenoh
                pub_t[i] = t * 1e-9
                force_pub.put(payload)

            # Wait for the chain: the driver answers a sample only once the device is alive.
            deadline = time.monotonic() + args.startup_timeout_s
            i = 0
            while time.monotonic() < deadline:
                chain.check_alive()
                publish(i % args.warmup)
                time.sleep(period_s)
                if not np.all(np.isnan(frame_t[: args.warmup])):
                    break
                i += 1
            else:
                raise RuntimeError(f"no CAN frame for a published force within "
                                   f"{args.startup_timeout_s} s; logs in {log_dir}")
            # Warm-up, then the measured run, on one schedule.
            t_next = time.monotonic()
            for i in range(len(codes)):
                t_next += period_s
                publish(i)
                # the raw hop goes half a period later, in the same run and load
                _sleep_until(t_next - period_s / 2)
                raw_pub.put(struct.pack("<q", time.time_ns()))
                _sleep_until(t_next)
            time.sleep(0.3)
            stop.set()
            listener.join(1.0)
            chain.check_alive()
            raw_sub.undeclare()
            stages = _stage_times(session)
        finally:
            session.close()
            bus.shutdown()
    lat_ms = (frame_t[args.warmup:] - pub_t[args.warmup:]) * 1e3
    if args.dump:
        np.savez(args.dump, lat_ms=lat_ms, raw_ms=np.array(raw_hops_ms), pub_t=pub_t,
                 frame_t=frame_t)
    matched = lat_ms[np.isfinite(lat_ms)]
    raw = np.array(raw_hops_ms[args.warmup:] or raw_hops_ms)
    if not len(matched):
        raise RuntimeError(f"no measured sample reached the bus; logs in {log_dir}")
    return {
        "benchmark": "force",
        "path": "FingertipForce publish -> force_mapper -> exoskeleton_driver -> EXO_FORCE_CMD "
                "on udp_multicast CAN (all separate processes, sim exoskeleton on the bus, "
                "network namespace)",
        "rate_hz": args.rate_hz,
        "samples": n,
        "matched": int(len(matched)),
        "lost": int(n - len(matched)),
        "p50_ms": float(np.percentile(matched, 50)),
        "p90_ms": float(np.percentile(matched, 90)),
        "p99_ms": float(np.percentile(matched, 99)),
        "max_ms": float(matched.max()),
        "raw_hop_p50_ms": float(np.percentile(raw, 50)) if len(raw) else float("nan"),
        "raw_hop_p90_ms": float(np.percentile(raw, 90)) if len(raw) else float("nan"),
        "raw_hop_p99_ms": float(np.percentile(raw, 99)) if len(raw) else float("nan"),
        "can_frames": int(frames_seen[0]),
        "stage_p50_ms": stages,
        "goal_p99_ms": 1.0,
        "scheduler": f"SCHED_FIFO {priority}" if priority else "normal",
        "load_avg_1min": os.getloadavg()[0],
    }


def _stage_times(session, wait_s: float = 1.5) -> dict[str, float]:
    """p50 of each stage from the services' own metrics (windows of their last 4096 samples).

    arrive_force_mapper: publish -> force_mapper handler (one hop + decode);
    map: eq 9 + publish inside force_mapper; arrive_driver: publish -> driver handler;
    command: limiter + frame encode + CAN send inside exoskeleton_driver.
    """
    from common.messages import Metrics

    seen: dict[str, Metrics] = {}

    def on_metrics(sample) -> None:
        m = Metrics.decode(sample.payload.to_bytes())
        seen[m.service] = m

    sub = session.declare_subscriber("teleop/sim/metrics/*", on_metrics)
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline and len(seen) < 2:
        time.sleep(0.05)
    sub.undeclare()
    fm = seen.get("force_mapper")
    dr = seen.get("exoskeleton_driver")
    out: dict[str, float] = {}
    if fm is not None:
        out["arrive_force_mapper"] = fm.latency_ms.get("robot/fingertip_force.age_p50", -1.0)
        out["map"] = fm.latency_ms.get("map_p50", -1.0)
    if dr is not None:
        out["arrive_driver"] = dr.latency_ms.get("operator/feedback.age_p50", -1.0)
        out["command"] = dr.latency_ms.get("command_p50", -1.0)
    return out


def _sleep_until(t_mono: float) -> None:
    # No spinning: on a 2-core machine a spin steals the CPU the chain needs. The sleep's
    # overshoot only jitters the schedule; each latency is timed from its own publish.
    left = t_mono - time.monotonic()
    if left > 0:
        time.sleep(left)


# ----------------------------------------------------------------- entry points


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="teleop bench force", description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument("--samples", type=int, default=5000, help="measured publishes")
    p.add_argument("--warmup", type=int, default=500, help="publishes before measuring")
    p.add_argument("--rate-hz", type=float, default=500.0, help="publish rate [Hz]")
    p.add_argument("--base-port", type=int, default=7450, help="loopback mesh base port")
    p.add_argument("--startup-timeout-s", type=float, default=30.0)
    p.add_argument("--log-dir", help="where the processes' logs go (default: a temp dir)")
    p.add_argument("--dump", help="save the per-sample latencies to this .npz file")
    p.add_argument("--in-place", action="store_true",
                   help="do not create a namespace: this one already routes multicast on lo")
    p.add_argument("--realtime-priority", type=int, default=10, metavar="N",
                   help="SCHED_FIFO priority of every process of the path, the raw echo "
                        "included (default 10, where the OS allows it; 0: normal scheduler)")
    p.add_argument("--role", choices=("bench", "raw-echo"), default="bench",
                   help=argparse.SUPPRESS)
    p.add_argument("--port", type=int, help=argparse.SUPPRESS)
    return p


def run(argv: Sequence[str] = ()) -> dict:
    """Run the benchmark (in a fresh network namespace unless --in-place); returns the result.

    Raises:
        RuntimeError: namespaces are not available here, or the chain did not come up.
    """
    args = _parser().parse_args(list(argv))
    if args.samples < 1 or args.warmup < 1:
        raise ValueError("--samples and --warmup must be >= 1")
    if args.in_place:
        return _measure(args)
    inner = [a for a in argv if a != "--json"] + ["--json", "--in-place"]
    try:
        with MulticastNetns(prefix="bench-force") as ns:
            proc = subprocess.run(ns.wrap([sys.executable, "-m", "benchmarks.force", *inner]),
                                  capture_output=True, text=True,
                                  cwd=str(Path(__file__).resolve().parents[1]))
    except NetnsUnavailableError as exc:
        raise RuntimeError(f"teleop bench force needs a network namespace for its "
                           f"udp_multicast CAN bus: {exc}. Run as root (or with CAP_NET_ADMIN), "
                           f"or inside a namespace whose lo routes 224.0.0.0/4 with --in-place"
                           ) from exc
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark inside the namespace failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def format_table(r: dict) -> str:
    """The result for people."""
    return "\n".join([
        f"force feedback latency at {r['rate_hz']:.0f} Hz, {r['samples']} samples "
        f"({r['matched']} matched, {r['lost']} lost)",
        f"  path: {r['path']}",
        f"  {'':<28}{'p50 [ms]':>10}{'p90 [ms]':>10}{'p99 [ms]':>10}",
        f"  {'publish -> CAN frame':<28}{r['p50_ms']:>10.3f}{r['p90_ms']:>10.3f}"
        f"{r['p99_ms']:>10.3f}   max {r['max_ms']:.3f} ms",
        f"  {'raw zenoh hop (one way)':<28}{r['raw_hop_p50_ms']:>10.3f}"
        f"{r['raw_hop_p90_ms']:>10.3f}{r['raw_hop_p99_ms']:>10.3f}",
        "  stage p50 [ms]: " + ", ".join(f"{k} {v:.3f}" for k, v in r["stage_p50_ms"].items()),
        f"  goal p99 <= {r['goal_p99_ms']} ms: "
        f"{'met' if r['p99_ms'] <= r['goal_p99_ms'] else 'NOT met'}"
        f"   (scheduler {r.get('scheduler', 'normal')}, 1-min load average "
        f"{r['load_avg_1min']:.2f})",
    ])


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    if args.role == "raw-echo":
        return _raw_echo(args.port, args.realtime_priority)
    try:
        result = run(argv)
    except (RuntimeError, ValueError) as exc:
        print(f"teleop bench force: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(result) if args.json else format_table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
