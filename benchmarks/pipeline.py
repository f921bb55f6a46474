"""``teleop bench pipeline``: end-to-end latency of the whole loop, and each service's CPU.

Runs the stack of ``teleop up`` (every service its own process, loopback mesh) with the
simulated operator performing ``grasp_bottle``, once with glove and IMUs at 100 Hz and once
at 500 Hz. The end-to-end latency of an operator sample is ``applied_t_ns − src_t_ns`` on
``robot/state``: from its capture time to the robot driver applying the target made from
it. CPU is each process's user + system time over the measurement window (from
``/proc/<pid>/stat``), in percent of one core.

The services run under SCHED_FIFO (``realtime_priority``, as a robot's control computer
would run them) where the OS allows it; one more 100 Hz run under the normal scheduler shows
what that buys on a shared 2-core machine.

    teleop bench pipeline            # a table
    teleop bench pipeline --json     # one JSON object: e2e_p50_ms, e2e_p99_ms, ...
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence

import numpy as np

from common.runtime import granted_realtime_priority
from services.up import (
    STACK_SERVICES,
    Monitor,
    Stack,
    build_extra,
    free_base_port,
    parser,
    realtime_priority_arg,
)

GOAL_E2E_P99_MS = 5.0  # issue 7: e2e p99 ≤ 5 ms at 100 Hz on a 2-core machine
_CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of process ``pid`` (all its threads) so far."""
    with open(f"/proc/{pid}/stat", "rb") as f:
        text = f.read().decode()
    fields = text[text.rindex(")") + 2:].split()  # the name may hold spaces: skip past it
    return (int(fields[11]) + int(fields[12])) / _CLK_TCK  # utime, stime (fields 14, 15)


def measure(rate_hz: float, duration_s: float, warmup_timeout_s: float, rig: str,
            log_dir: str | None = None, realtime_priority: int = 0) -> dict:
    """Run the stack at ``rate_hz`` and measure for ``duration_s`` once targets flow;
    ``realtime_priority`` > 0 runs every service under SCHED_FIFO at that priority."""
    base_port = free_base_port(len(STACK_SERVICES) + 1)
    # the stack `teleop up --task grasp_bottle` starts, its operator holding on for the window
    extra = build_extra(parser().parse_args([
        "--task", "grasp_bottle", "--rate", str(rate_hz),
        "--realtime-priority", str(realtime_priority), "--set", "capture.device.hold_s=600"]))
    stack = Stack(rig, base_port, extra, log_dir=log_dir)
    stack.start()
    monitor = Monitor(rig, base_port, rates=False)
    result: dict = {"rate_hz": rate_hz,
                    "scheduler": f"SCHED_FIFO {realtime_priority}" if realtime_priority
                    else "normal"}
    try:
        deadline = time.monotonic() + warmup_timeout_s
        while len(monitor.e2e_ms) < 50:  # targets reach the driver: the loop is closed
            dead = stack.exited()
            if dead:
                raise RuntimeError(f"service(s) exited during start-up: {dead}; logs in "
                                   f"{stack.log_dir}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"no targets applied within {warmup_timeout_s} s; logs in "
                                   f"{stack.log_dir}")
            time.sleep(0.2)
        with monitor.lock:
            monitor.e2e_ms.clear()
        cpu0 = {n: cpu_seconds(p.pid) for n, p in stack.procs.items()}
        t0 = time.monotonic()
        time.sleep(duration_s)
        wall = time.monotonic() - t0
        cpu1 = {n: cpu_seconds(p.pid) for n, p in stack.procs.items()}
        with monitor.lock:
            e2e = np.fromiter(monitor.e2e_ms, float)
            metrics = dict(monitor.metrics)
        if not len(e2e):
            raise RuntimeError("no end-to-end samples in the window")
        result.update(
            e2e_p50_ms=float(np.percentile(e2e, 50)), e2e_p99_ms=float(np.percentile(e2e, 99)),
            e2e_max_ms=float(e2e.max()), samples=int(len(e2e)),
            cpu_percent={n: round(100.0 * (cpu1[n] - cpu0[n]) / wall, 1) for n in cpu0},
            stages_ms={name: {k: round(v, 3) for k, v in m.latency_ms.items()
                              if k.endswith(("_p50", "_p99"))}
                       for name, m in metrics.items()})
    finally:
        monitor.close()
        stack.stop()
    return result


def run(argv: Sequence[str] | None = None) -> dict:
    """Run the benchmark; returns the result dict (see the module docstring)."""
    p = argparse.ArgumentParser(prog="teleop bench pipeline", description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--duration", type=float, default=15.0, help="window per rate [s]")
    p.add_argument("--warmup-timeout", type=float, default=90.0,
                   help="longest wait for the loop to close (calibration, engage) [s]")
    p.add_argument("--rates", default="100,500", help="capture rates to run [Hz]")
    p.add_argument("--rig", default=f"bench{os.getpid()}", help="rig name (default unique)")
    p.add_argument("--log-dir", help="service logs (default a temporary folder)")
    p.add_argument("--realtime-priority", type=realtime_priority_arg, default=10, metavar="N",
                   help="SCHED_FIFO priority of the services (default 10, where the OS allows "
                        "it; 0: the normal scheduler only). A 100 Hz run under the normal "
                        "scheduler is measured too, for comparison")
    args = p.parse_args(argv)
    rates = [float(r) for r in args.rates.split(",") if r]
    priority = granted_realtime_priority(args.realtime_priority)
    runs = [measure(r, args.duration, args.warmup_timeout, f"{args.rig}r{int(r)}", args.log_dir,
                    priority) for r in rates]
    normal = None
    if priority:
        normal = measure(rates[0], args.duration, args.warmup_timeout,
                         f"{args.rig}n{int(rates[0])}", args.log_dir, 0)
    out: dict = {"runs": runs + ([normal] if normal else []),
                 "goal_e2e_p99_ms": GOAL_E2E_P99_MS, "scheduler": runs[0]["scheduler"]}
    if args.realtime_priority and not priority:
        out["scheduler_note"] = "SCHED_FIFO refused (no CAP_SYS_NICE): normal scheduler only"
    first = runs[0]
    out.update(e2e_p50_ms=round(first["e2e_p50_ms"], 3), e2e_p99_ms=round(first["e2e_p99_ms"], 3),
               rate_hz=first["rate_hz"], cpu_percent=first["cpu_percent"])
    for r in runs[1:]:
        tag = f"{int(r['rate_hz'])}hz"
        out[f"e2e_p50_ms_{tag}"] = round(r["e2e_p50_ms"], 3)
        out[f"e2e_p99_ms_{tag}"] = round(r["e2e_p99_ms"], 3)
        out[f"cpu_percent_{tag}"] = r["cpu_percent"]
    if normal:
        out["e2e_p50_ms_normal_scheduler"] = round(normal["e2e_p50_ms"], 3)
        out["e2e_p99_ms_normal_scheduler"] = round(normal["e2e_p99_ms"], 3)
    out["meets_goal"] = bool(first["e2e_p99_ms"] <= GOAL_E2E_P99_MS)
    out["json"] = args.json
    return out


def _table(out: dict) -> str:
    lines = ["pipeline: capture sample -> robot driver applying its target (e2e)",
             f"{'rate':>7} {'scheduler':>14} {'samples':>8} {'p50 ms':>8} {'p99 ms':>8} "
             f"{'max ms':>8}"]
    for r in out["runs"]:
        lines.append(f"{r['rate_hz']:>5.0f}Hz {r['scheduler']:>14} {r['samples']:>8} "
                     f"{r['e2e_p50_ms']:>8.2f} {r['e2e_p99_ms']:>8.2f} {r['e2e_max_ms']:>8.2f}")
    if "scheduler_note" in out:
        lines.append(out["scheduler_note"])
    lines.append(f"goal p99 <= {GOAL_E2E_P99_MS} ms at 100 Hz: "
                 f"{'met' if out['meets_goal'] else 'NOT met'}")
    names = list(out["runs"][0]["cpu_percent"])
    lines.append(f"{'cpu % of one core':<22}" + "".join(
        f"{int(r['rate_hz']):>7}Hz{'*' if r['scheduler'] == 'normal' else ' '}"
        for r in out["runs"]))
    for n in names:
        lines.append(f"  {n:<20}" + "".join(f"{r['cpu_percent'].get(n, 0.0):>10.1f}"
                                            for r in out["runs"]))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    try:
        out = run(argv)
    except RuntimeError as exc:
        print(f"teleop bench pipeline: {exc}", file=sys.stderr)
        return 1
    as_json = out.pop("json")
    print(json.dumps(out) if as_json else _table(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
