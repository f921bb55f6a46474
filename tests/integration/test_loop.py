"""The closed loop of Fig. 1 with every service its own process: `teleop up --task …`."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from services.up import free_base_port

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _children(pid: int) -> list[int]:
    """PIDs whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat[stat.rindex(")") + 2:].split()[1])
        if ppid == pid:
            out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def test_simulated_operator_grasps_and_lifts_the_bottle(tmp_path):
    """The paper's criterion through the whole stack: ≥ 5 cm above the table for ≥ 5 s."""
    cmd = [sys.executable, "-m", "services.cli", "up", "--task", "grasp_bottle",
           "--duration", "110", "--json", "--quiet", "--rig", f"loop{os.getpid()}",
           "--base-port", str(free_base_port()), "--log-dir", str(tmp_path / "logs")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=170)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert len(lines) == 1, proc.stdout + proc.stderr
    result = json.loads(lines[0])
    assert set(result) >= {"task", "success", "lift_height_m", "hold_s", "e2e_latency_p99_ms"}
    assert result["task"] == "grasp_bottle"
    assert result["e2e_latency_p99_ms"] is not None and result["e2e_latency_p99_ms"] > 0.0
    assert result["success"], f"grasp_bottle through the loop did not meet the criterion: {result}"
    assert result["lift_height_m"] >= 0.05 and result["hold_s"] >= 5.0
    assert result["error"] is None
    assert proc.returncode == 0


def test_sigterm_stops_every_service_process(tmp_path):
    cmd = [sys.executable, "-m", "services.cli", "up", "--quiet", "--rig", f"term{os.getpid()}",
           "--base-port", str(free_base_port()), "--log-dir", str(tmp_path / "logs")]
    up = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30.0
        children: list[int] = []
        while time.monotonic() < deadline and len(children) < 6:
            time.sleep(0.5)
            children = _children(up.pid)
        assert len(children) == 6, f"expected 6 service processes, saw {children}"
        time.sleep(3.0)  # let them get going (sessions open, loops running)
        up.send_signal(signal.SIGTERM)
        code = up.wait(15)
    finally:
        if up.poll() is None:
            up.kill()
    assert code == 0
    assert not [pid for pid in children if _alive(pid)]  # no orphans left behind
    logs = {p.name: p.read_text() for p in (tmp_path / "logs").glob("*.log")}
    assert len(logs) == 6
    assert not [n for n, text in logs.items() if "Traceback" in text], logs
