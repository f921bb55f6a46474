"""Hand mapping benchmark: speed and quality of every mode and of two DexPilot peers.

    python -m benchmarks.hand --json            # or: teleop bench hand --json

Same frames (the fixed motion set of ``common.mapping.hand.motion_set``), same hand (a
mapping file; default CASIA), same metrics for all. Timed per frame: the mapper call on
the frame's keypoints (and the glove's human angles), wall clock (``*_p50_ms``) and this
thread's CPU time (``*_cpu_p50_ms``, less sensitive to other processes on the machine).
Peers (dexi-rs, dex-retargeting; ``pip install -e .[peer]``) read a URDF of the same hand;
a peer that cannot run is reported under ``<peer>_error``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from common.mapping.hand.config import HandMappingConfig, load_mapping, resolve_path
from common.mapping.hand.mapper import create_mapper
from common.mapping.hand.metrics import QualityEvaluator
from common.mapping.hand.motion_set import MotionSet, build_motion_set

MODES = ("hybrid", "direct_joint", "direct_cartesian")
PEERS = ("dexi", "dexret")


def _percentiles(prefix: str, wall_s: np.ndarray, cpu_s: np.ndarray) -> dict[str, float]:
    return {
        f"{prefix}_p50_ms": float(np.percentile(wall_s, 50) * 1e3),
        f"{prefix}_p99_ms": float(np.percentile(wall_s, 99) * 1e3),
        f"{prefix}_mean_ms": float(np.mean(wall_s) * 1e3),
        f"{prefix}_cpu_p50_ms": float(np.percentile(cpu_s, 50) * 1e3),
        f"{prefix}_cpu_p99_ms": float(np.percentile(cpu_s, 99) * 1e3),
    }


def _with_prefix(prefix: str, metrics: dict) -> dict:
    return {f"{prefix}_{k}": v for k, v in metrics.items()}


def bench_mode(cfg: HandMappingConfig, mode: str, motion: MotionSet,
               evaluator: QualityEvaluator) -> dict:
    """Speed and quality of one of our modes over the motion set."""
    mapper = create_mapper(cfg, mode)
    n = len(motion)
    q = np.zeros((n, len(mapper.joint_names)))
    wall, cpu = np.zeros(n), np.zeros(n)
    kps, q20 = motion.keypoints_m, motion.q20_rad
    for t in range(n):
        c0, w0 = time.thread_time(), time.perf_counter()
        r = mapper.map(kps[t], q20[t])
        wall[t], cpu[t] = time.perf_counter() - w0, time.thread_time() - c0
        q[t] = r.q_rad
    out = _percentiles(mode, wall, cpu)
    c = mapper.counters
    out[f"{mode}_solver_failures"] = c.solver_failures
    out[f"{mode}_budget_hits"] = c.budget_hits
    frames = max(c.frames, 1)
    out[f"{mode}_evals_mean"] = c.evals / frames
    if c.solver_s:  # optimising modes: how much of a frame is NLopt SLSQP's own work
        out[f"{mode}_slsqp_internal_ms_mean"] = 1e3 * (c.solver_s - c.callbacks_s) / frames
        out[f"{mode}_callbacks_ms_mean"] = 1e3 * c.callbacks_s / frames
    out.update(_with_prefix(mode, evaluator.evaluate(q)))
    return out


def _peer_urdf(cfg: HandMappingConfig, tmp: Path) -> Path:
    if cfg.robot.builtin == "casia":
        from common import models

        return Path(models.export_hand_urdf(tmp / "casia_hand.urdf"))
    base = Path(cfg.source_path).parent if cfg.source_path else None
    return resolve_path(cfg.robot.urdf, base)


def bench_peer(peer: str, cfg: HandMappingConfig, motion: MotionSet,
               evaluator: QualityEvaluator, urdf: Path, joint_names: list[str],
               free_joints: list[str]) -> dict:
    """Speed and quality of a DexPilot peer; ``<peer>_error`` if it cannot run."""
    try:
        from benchmarks.hand_peers import DexPilotPeer

        locked = list(cfg.robot.locked_joints_rad)
        p = DexPilotPeer(peer, cfg, urdf, free_joints, locked, joint_names)
    except Exception as exc:  # ImportError, a peer's own config errors: report, go on
        return {f"{peer}_error": f"{type(exc).__name__}: {exc}"}
    n = len(motion)
    q = np.zeros((n, len(joint_names)))
    wall, cpu = np.zeros(n), np.zeros(n)
    try:
        for t in range(n):
            c0 = time.thread_time()
            q[t], wall[t] = p.map(motion.keypoints_m[t])
            cpu[t] = time.thread_time() - c0
    except Exception as exc:  # a peer failing mid-run: say so, keep the rest of the report
        return {f"{peer}_error": f"frame {t}: {type(exc).__name__}: {exc}"}
    out = _percentiles(peer, wall, cpu)
    out.update(_with_prefix(peer, evaluator.evaluate(q)))
    return out


def run(argv: list[str] | None = None) -> dict:
    """Run the benchmark; returns the flat result dict (what ``--json`` prints)."""
    ap = argparse.ArgumentParser(prog="teleop bench hand", description=__doc__.split("\n")[0])
    ap.add_argument("--mapping", default="casia", help="mapping file or built-in name")
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--peers", default=",".join(PEERS), help="comma list; empty for none")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    cfg = load_mapping(args.mapping)
    motion = build_motion_set()
    evaluator = QualityEvaluator(cfg, motion)
    out: dict = {
        "mapping": cfg.name,
        "frames": len(motion),
        "pinch_frames": int(motion.pinch.sum()),
        "power_frames": int(motion.power.sum()),
        "load_avg_1m": os.getloadavg()[0],
        "cpu_count": os.cpu_count(),
    }
    modes = [m for m in args.modes.split(",") if m]
    for mode in modes:
        out.update(bench_mode(cfg, mode, motion, evaluator))
    peers = [p for p in args.peers.split(",") if p]
    if peers:
        probe = create_mapper(cfg, "direct_joint")
        with tempfile.TemporaryDirectory(prefix="bench_hand_") as tmp:
            try:
                urdf = _peer_urdf(cfg, Path(tmp))
            except Exception as exc:
                for peer in peers:
                    out[f"{peer}_error"] = f"no URDF of the hand: {exc}"
                urdf = None
            for peer in peers if urdf else []:
                out.update(bench_peer(peer, cfg, motion, evaluator, urdf,
                                      probe.joint_names, probe.kin.free_joint_names))
    if "hybrid_p50_ms" in out:
        for peer in peers:
            if f"{peer}_p50_ms" in out:
                out[f"speedup_vs_{peer}_p50"] = out[f"{peer}_p50_ms"] / out["hybrid_p50_ms"]
                out[f"speedup_vs_{peer}_cpu_p50"] = (
                    out[f"{peer}_cpu_p50_ms"] / out["hybrid_cpu_p50_ms"])
    return out


def main(argv: list[str] | None = None) -> int:
    """CLI entry point."""
    argv = sys.argv[1:] if argv is None else argv
    result = run(argv)
    if "--json" in argv:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:40s} {v:.4g}" if isinstance(v, float) else f"{k:40s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
