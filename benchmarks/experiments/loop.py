"""Fig. 10 tasks through the whole loop of services: one ``teleop up --task`` run per trial."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from typing import NamedTuple

from common.models.scene import RIGID_OBJECTS

STACK_TASK = "stack_blocks"


class LoopTrial(NamedTuple):
    """One ``teleop up --task`` run: its JSON answer, or why there is none."""

    task: str
    success: bool
    lift_height_m: float
    hold_s: float
    e2e_latency_p99_ms: float | None
    error: str | None  # the stack did not run the task (a service exited, no JSON, timeout)


def rigid_tasks() -> dict[str, str | None]:
    """Object -> the simulated operator's task for it (None: the operator has no script)."""
    try:
        from common.sim.operator_tasks import OBJECTS, TASK_NAMES
    except ImportError:  # the operator package is not there yet
        return dict.fromkeys(RIGID_OBJECTS)
    out: dict[str, str | None] = {}
    for name in RIGID_OBJECTS:
        if f"grasp_{name}" in TASK_NAMES:
            out[name] = f"grasp_{name}"
        elif f"pinch_{name}" in TASK_NAMES:
            out[name] = f"pinch_{name}"
        elif name in OBJECTS:
            out[name] = f"grasp_{name}"  # build_task accepts grasp_<object> for known objects
        else:
            out[name] = None
    return out


def run_task(task: str, duration_s: float, base_port: int, timeout_s: float | None = None,
             extra: list[str] | None = None) -> LoopTrial:
    """Run ``teleop up --task`` once in a child process and parse its one JSON object.

    Never raises for a failed stack: the reason is in ``LoopTrial.error``.
    """
    cmd = [sys.executable, "-m", "services.cli", "up", "--task", task, "--duration",
           f"{duration_s:g}", "--json", "--quiet", "--base-port", str(base_port)] + (extra or [])
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True,
                              timeout=timeout_s or duration_s + 60.0,
                              env={**os.environ, "PYTHONUNBUFFERED": "1"})
    except subprocess.TimeoutExpired:
        return LoopTrial(task, False, 0.0, 0.0, None, f"timed out after {timeout_s} s")
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip().startswith("{")]
    if not lines:
        tail = (proc.stderr or "").strip().splitlines()[-3:]
        return LoopTrial(task, False, 0.0, 0.0, None,
                         f"no JSON from teleop up (exit {proc.returncode}): {' | '.join(tail)}")
    try:
        res = json.loads(lines[-1])
    except json.JSONDecodeError as exc:
        return LoopTrial(task, False, 0.0, 0.0, None, f"bad JSON from teleop up: {exc}")
    return LoopTrial(task, bool(res.get("success")), float(res.get("lift_height_m") or 0.0),
                     float(res.get("hold_s") or 0.0), res.get("e2e_latency_p99_ms"),
                     res.get("error"))
