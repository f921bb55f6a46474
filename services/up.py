"""``teleop up``: the whole simulated stack on this machine, one process per service.

Starts robot_driver (MuJoCo, armed at start), force_mapper, exoskeleton_driver (with the
simulated exoskeleton on a virtual CAN bus), hand_mapper, arm_mapper and capture (the
simulated operator) on the peer-to-peer loopback mesh of ``common.transport.local`` —
each service listens on ``base_port + k`` and connects to the others. A status line shows
rates, end-to-end latency and modes; Ctrl-C or SIGTERM stops every child (and a child
whose parent dies gets SIGTERM from the kernel, so nothing is orphaned).

``--task NAME --duration S --json`` runs one scripted task and prints one JSON object:
``task``, ``success`` (the paper's criterion: object ≥ 5 cm above the table, held ≥ 5 s),
``lift_height_m``, ``hold_s``, ``e2e_latency_p99_ms`` (capture sample → driver applying
the target it produced).
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from common.config import MAX_REALTIME_PRIORITY, ZenohConfig
from common.messages import (
    ArmTarget,
    GloveSample,
    HandTarget,
    ImuSample,
    MessageError,
    Metrics,
    RobotState,
    SceneState,
)
from common.transport.local import LOCAL_BASE_PORT, free_loopback_ports
from common.transport.session import close_session, open_session

#: start order: the robot first (loading MuJoCo takes longest), the operator last
STACK_SERVICES: tuple[str, ...] = ("robot_driver", "force_mapper", "exoskeleton_driver",
                                   "hand_mapper", "arm_mapper", "capture")
STOP_BUDGET_S = 5.0
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # runs in the child between fork and exec
    with contextlib.suppress(Exception):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def task_objects(task: str) -> list[str]:
    """Scene objects the robot driver needs for ``task``."""
    from common.sim.tasks import task_spec

    return list(task_spec(task).objects)


def free_base_port(count: int = len(STACK_SERVICES) + 1) -> int:
    """A base port with ``count`` free consecutive loopback ports (for tests and benchmarks)."""
    return free_loopback_ports(count)


class Stack:
    """The service processes of one ``teleop up``: start, watch, kill one, stop all.

    Args:
        rig: rig name (keys under ``teleop/<rig>/``).
        base_port: first port of the loopback mesh.
        extra: service → extra command-line arguments (``--set`` overrides …).
        config: a stack TOML file passed to every service.
        log_dir: where each service's output goes (``<service>.log``).
    """

    def __init__(self, rig: str = "sim", base_port: int = LOCAL_BASE_PORT,
                 extra: dict[str, list[str]] | None = None, config: str | None = None,
                 log_dir: str | None = None, services: Sequence[str] = STACK_SERVICES) -> None:
        self.rig = rig
        self.base_port = base_port
        self.extra = extra or {}
        self.config = config
        self.log_dir = Path(log_dir or tempfile.mkdtemp(prefix="teleop-up-"))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.services = tuple(services)
        self.procs: dict[str, subprocess.Popen] = {}

    def command(self, service: str) -> list[str]:
        """The command line that runs ``service`` in this stack."""
        cmd = [sys.executable, "-m", f"services.{service}", "--rig", self.rig,
               "--set", f"zenoh.local_base_port={self.base_port}"]
        if self.config:
            cmd += ["--config", self.config]
        return cmd + list(self.extra.get(service, []))

    def start(self, service: str | None = None) -> None:
        """Start one service (or all, in :data:`STACK_SERVICES` order)."""
        for name in ([service] if service else self.services):
            log = open(self.log_dir / f"{name}.log", "ab")  # noqa: SIM115 - owned by the child
            env = dict(os.environ, PYTHONUNBUFFERED="1")
            self.procs[name] = subprocess.Popen(
                self.command(name), stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                env=env, start_new_session=True, preexec_fn=_die_with_parent)
            log.close()

    def exited(self) -> dict[str, int]:
        """Services whose process has ended, with their exit codes."""
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def kill(self, service: str, sig: int = signal.SIGKILL) -> None:
        """Send ``sig`` to one service (SIGKILL: a crash, for the safety tests)."""
        proc = self.procs[service]
        if proc.poll() is None:
            proc.send_signal(sig)

    def stop(self, budget_s: float = STOP_BUDGET_S) -> dict[str, int]:
        """SIGTERM every child (the operator first), SIGKILL what is left after ``budget_s``.

        Returns the exit codes.
        """
        for name in reversed(self.services):
            proc = self.procs.get(name)
            if proc is not None and proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    proc.terminate()
        deadline = time.monotonic() + budget_s
        for proc in self.procs.values():
            remaining = deadline - time.monotonic()
            try:
                proc.wait(max(0.05, remaining))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(2.0)
        return {n: p.returncode for n, p in self.procs.items()}

    def log_tail(self, service: str, lines: int = 15) -> str:
        """The last lines a service printed."""
        path = self.log_dir / f"{service}.log"
        if not path.exists():
            return ""
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])


class Rate:
    """Messages per second over a sliding window."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self.times: deque[float] = deque()

    def hit(self, now_s: float) -> None:
        self.times.append(now_s)

    def hz(self, now_s: float) -> float:
        while self.times and self.times[0] < now_s - self.window_s:
            self.times.popleft()
        return len(self.times) / self.window_s


class Monitor:
    """Watches a running stack from a tool session: rates, e2e latency, modes, the task.

    The end-to-end latency of a sample is ``applied_t_ns − src_t_ns`` on ``robot/state``:
    from the capture time of the operator sample to the driver applying the target made
    from it (each distinct ``src_t_ns`` counted once).
    """

    STREAMS = (("glove", "operator/glove", GloveSample), ("imu", "operator/imu", ImuSample),
               ("hand", "robot/hand/target", HandTarget), ("arm", "robot/arm/target", ArmTarget))

    def __init__(self, rig: str, base_port: int, task: str | None = None,
                 rates: bool = True) -> None:
        self.rig = rig
        self.session = open_session(ZenohConfig(mode="peer", local_base_port=base_port), None)
        self.lock = threading.Lock()
        self.rates = {name: Rate() for name, _, _ in self.STREAMS}
        self.rates["state"] = Rate()
        self.e2e_ms: deque[float] = deque(maxlen=200_000)
        self.robot_mode = "?"
        self.robot_reason = ""
        self.arm_status = "?"
        self.hand_mode = "?"
        self.metrics: dict[str, Metrics] = {}
        self.criterion = None
        self.scene_error = ""
        self.last_scene: SceneState | None = None
        self.state_count = 0
        self._last_src_ns = 0
        if task is not None:
            from common.sim.tasks import criterion_for

            self.criterion = criterion_for(task)
        prefix = f"teleop/{rig}/"
        self._subs = [
            self.session.declare_subscriber(prefix + "robot/state", self._on_state),
            self.session.declare_subscriber(prefix + "robot/scene", self._on_scene),
            self.session.declare_subscriber(prefix + "metrics/*", self._on_metrics),
        ]
        if rates:
            for name, key, cls in self.STREAMS:
                self._subs.append(self.session.declare_subscriber(
                    prefix + key, self._counter(name, cls)))

    def _counter(self, name: str, cls):
        rate = self.rates[name]

        def on_sample(sample) -> None:
            now = time.monotonic()
            with self.lock:
                rate.hit(now)
            if cls is ArmTarget or cls is HandTarget:
                try:
                    msg = cls.decode(sample.payload.to_bytes())
                except MessageError:
                    return
                with self.lock:
                    if cls is ArmTarget:
                        self.arm_status = msg.status if msg.engaged else "disengaged"
                    else:
                        self.hand_mode = msg.mode
        return on_sample

    def _on_state(self, sample) -> None:
        try:
            st = RobotState.decode(sample.payload.to_bytes())
        except MessageError:
            return
        with self.lock:
            self.rates["state"].hit(time.monotonic())
            self.state_count += 1
            self.robot_mode, self.robot_reason = st.mode, st.reason
            if st.src_t_ns and st.applied_t_ns and st.src_t_ns != self._last_src_ns:
                self._last_src_ns = st.src_t_ns
                self.e2e_ms.append((st.applied_t_ns - st.src_t_ns) * 1e-6)

    def _on_scene(self, sample) -> None:
        try:
            scene = SceneState.decode(sample.payload.to_bytes())
        except MessageError:
            return
        with self.lock:
            self.last_scene = scene
            if self.criterion is not None and not self.scene_error:
                try:
                    self.criterion.update(scene)
                except KeyError as exc:
                    self.scene_error = str(exc)

    def _on_metrics(self, sample) -> None:
        try:
            m = Metrics.decode(sample.payload.to_bytes())
        except MessageError:
            return
        with self.lock:
            self.metrics[m.service] = m

    def e2e_percentiles_ms(self) -> tuple[float, float]:
        """(p50, p99) end-to-end latency [ms] so far (NaN if none yet)."""
        with self.lock:
            data = np.fromiter(self.e2e_ms, float)
        if not len(data):
            return float("nan"), float("nan")
        p50, p99 = np.percentile(data, (50, 99))
        return float(p50), float(p99)

    def operator_phase(self) -> str:
        m = self.metrics.get("capture")
        return str(m.values.get("phase", "?")) if m else "?"

    def status_line(self, elapsed_s: float, alive: int, total: int) -> str:
        """One line a person can read at a glance."""
        now = time.monotonic()
        with self.lock:
            hz = {k: r.hz(now) for k, r in self.rates.items()}
            mode, reason = self.robot_mode, self.robot_reason
            arm, hand = self.arm_status, self.hand_mode
        p50, p99 = self.e2e_percentiles_ms()
        task = ""
        if self.criterion is not None:
            r = self.criterion.result()
            task = f" | lift {r.lift_height_m * 100:4.1f} cm held {r.hold_s:4.1f} s" + (
                " SUCCESS" if r.success else "")
        why = f" ({reason})" if reason and mode != "running" else ""
        return (f"[{elapsed_s:6.1f}s] {alive}/{total} up | robot {mode}{why} arm {arm} "
                f"hand {hand} | operator {self.operator_phase()} | Hz glove {hz['glove']:.0f} "
                f"imu {hz['imu']:.0f} hand {hz['hand']:.0f} arm {hz['arm']:.0f} "
                f"state {hz['state']:.0f} | e2e p50 {p50:.1f} p99 {p99:.1f} ms{task}")

    def close(self) -> None:
        for sub in self._subs:
            with contextlib.suppress(Exception):
                sub.undeclare()
        close_session(self.session)


def realtime_priority_arg(text: str) -> int:
    """argparse type of ``--realtime-priority``: 0 (normal scheduler) or a SCHED_FIFO priority."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_REALTIME_PRIORITY:
        raise argparse.ArgumentTypeError(f"{text!r}: expected 0 (the normal scheduler) or a "
                                         f"SCHED_FIFO priority 1-{MAX_REALTIME_PRIORITY}")
    return value


def parser() -> argparse.ArgumentParser:
    """``teleop up``'s command line (the pipeline benchmark builds its stacks with it too)."""
    p = argparse.ArgumentParser(prog="teleop up", description=__doc__.splitlines()[0])
    p.add_argument("--task", help="run a scripted task: grasp_bottle, pinch_phone, "
                                  "stack_blocks, grasp_<object>")
    p.add_argument("--duration", type=float, default=0.0,
                   help="stop after S seconds (task default 90 s; otherwise until Ctrl-C)")
    p.add_argument("--json", action="store_true", help="print one JSON result object at the end")
    p.add_argument("--rig", default="sim", help="rig name (default sim)")
    p.add_argument("--base-port", type=int, default=LOCAL_BASE_PORT,
                   help=f"first port of the loopback mesh (default {LOCAL_BASE_PORT})")
    p.add_argument("--config", "-c", help="stack TOML file passed to every service")
    p.add_argument("--set", "-s", action="append", default=[], metavar="SERVICE.PATH=VALUE",
                   help="override a service's field, e.g. capture.glove_rate_hz=500")
    p.add_argument("--rate", type=float, help="glove and IMU rate [Hz] (default 100)")
    p.add_argument("--log-dir", help="where service logs go (default a temporary folder)")
    p.add_argument("--keep-going", action="store_true",
                   help="with --task: run for the whole duration even after success")
    p.add_argument("--quiet", "-q", action="store_true", help="no status line")
    p.add_argument("--without", action="append", default=[], choices=STACK_SERVICES,
                   metavar="SERVICE", help="do not start SERVICE (e.g. run it yourself)")
    p.add_argument("--realtime-priority", type=realtime_priority_arg, default=0, metavar="N",
                   help="run every service under SCHED_FIFO priority N (1-99; needs root or "
                        "CAP_SYS_NICE): the loop's latency tails stop depending on other load "
                        "(default 0: the normal scheduler)")
    return p


def build_extra(args: argparse.Namespace) -> dict[str, list[str]]:
    """Per-service command-line arguments for these ``teleop up`` options."""
    extra: dict[str, list[str]] = {s: [] for s in STACK_SERVICES}
    extra["robot_driver"] += ["--set", "auto_arm=true"]
    extra["exoskeleton_driver"] += ["--set", "simulate_device=true"]
    if args.task:
        objs = ", ".join(f'"{o}"' for o in task_objects(args.task))
        extra["robot_driver"] += ["--set", f"objects=[{objs}]"]
        extra["capture"] += ["--set", f'device.task="{args.task}"']
    if args.rate:
        extra["capture"] += ["--set", f"glove_rate_hz={args.rate}",
                             "--set", f"imu_rate_hz={args.rate}"]
    if args.realtime_priority:
        for service in STACK_SERVICES:
            extra[service] += ["--set", f"realtime_priority={args.realtime_priority}"]
    for item in args.set:
        service, _, rest = item.partition(".")
        if service not in extra or not rest or "=" not in rest:
            raise SystemExit(f"teleop up: --set {item!r}: expected SERVICE.PATH=VALUE with "
                             f"SERVICE one of {', '.join(STACK_SERVICES)}")
        extra[service] += ["--set", rest]
    return extra


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.task:
        try:
            task_objects(args.task)
        except KeyError as exc:
            print(f"teleop up: {exc.args[0]}", file=sys.stderr)
            return 2
    duration_s = args.duration or (90.0 if args.task else 0.0)
    services = [s for s in STACK_SERVICES if s not in args.without]
    stack = Stack(args.rig, args.base_port, build_extra(args), args.config, args.log_dir,
                  services)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    tty = sys.stderr.isatty()
    show = not args.quiet
    if show:
        print(f"teleop up: rig {args.rig}, mesh ports {args.base_port}..; logs in "
              f"{stack.log_dir}", file=sys.stderr)
    stack.start()
    monitor = Monitor(args.rig, args.base_port, args.task)
    start_s = time.monotonic()
    success_at: float | None = None
    failure = ""
    try:
        while not stop.is_set():
            elapsed = time.monotonic() - start_s
            dead = stack.exited()
            if dead:
                failure = "service(s) exited: " + ", ".join(f"{n} ({c})" for n, c in dead.items())
                break
            if show:
                line = monitor.status_line(elapsed, len(stack.procs) - len(dead),
                                           len(stack.procs))
                print(("\r" + line[:200] + "\033[K") if tty else line, end="" if tty else "\n",
                      file=sys.stderr, flush=True)
            if monitor.criterion is not None and monitor.criterion.result().success:
                success_at = success_at or elapsed
                if not args.keep_going and elapsed - success_at > 0.5:
                    break
            if monitor.scene_error:
                failure = monitor.scene_error
                break
            if duration_s and elapsed >= duration_s:
                break
            stop.wait(1.0 if show else 0.2)
    finally:
        if show and tty:
            print(file=sys.stderr)
        elapsed = time.monotonic() - start_s
        phase = monitor.operator_phase()
        p50, p99 = monitor.e2e_percentiles_ms()
        monitor.close()
        codes = stack.stop()
    if failure:
        for name in stack.exited():
            if codes.get(name) not in (0, -signal.SIGTERM):
                print(f"--- {name} log (tail) ---\n{stack.log_tail(name)}", file=sys.stderr)
    if args.task:
        r = monitor.criterion.result()
        result = {"task": args.task, "success": bool(r.success),
                  "lift_height_m": round(float(r.lift_height_m), 4),
                  "hold_s": round(float(r.hold_s), 3),
                  "e2e_latency_p99_ms": None if np.isnan(p99) else round(p99, 3),
                  "e2e_latency_p50_ms": None if np.isnan(p50) else round(p50, 3),
                  "elapsed_s": round(elapsed, 2), "operator_phase": phase,
                  "error": failure or None, "log_dir": str(stack.log_dir)}
        if args.json:
            print(json.dumps(result), flush=True)
        else:
            print(f"{args.task}: {'SUCCESS' if r.success else 'FAILED'} — lifted "
                  f"{r.lift_height_m * 100:.1f} cm, held {r.hold_s:.1f} s, e2e p99 "
                  f"{p99:.2f} ms (operator: {phase})" + (f"; {failure}" if failure else ""))
        return 0 if r.success else 1
    if failure:
        print(f"teleop up: {failure}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
