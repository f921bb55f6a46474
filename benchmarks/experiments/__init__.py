"""``teleop bench experiments``: the paper's simulation experiments (Fig. 5, 6 and 10).

- Fig. 6 (in-process MuJoCo trials, ``common.sim.grasp_trials``): precision and power grasps,
  each over three objects, the SAME human motion per seed mapped by ``hybrid``,
  ``direct_joint`` and ``direct_cartesian``; success = lifted ≥ 5 cm, held ≥ 5 s.
- Non-rigid objects (Fig. 10, in-process): hybrid mapping, the operator closing with and
  without eq 9 force feedback; success and the objects' shape change.
- Rigid objects and block stacking (Fig. 10) through the whole loop of services, one
  ``teleop up --task`` per trial (``--loop``; the objects the simulated operator has a script for).
- ``--figure 5``: human hand poses beside the hybrid-mapped robot hand, one PNG.

``--json`` prints ONE JSON object; pictures go to ``docs/img/experiments_*.png`` and the table
to ``docs/experiments.md``. A progress bar goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time

# MuJoCo picks its GL backend when it is first imported: before anything imports it.
os.environ.setdefault("MUJOCO_GL", "egl")
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from benchmarks.experiments.stats import wilson

REPO = Path(__file__).resolve().parents[2]
PRECISION_SPECS = ("red_block", "green_block", "flashlight")
POWER_SPECS = ("bottle", "cleanser_bottle", "wine_glass")
NONRIGID_SPECS = ("box", "cup")
GOALS = {"hybrid_precision": 0.9, "hybrid_power": 0.9, "rigid": 0.8, "stack": 0.6}


class Progress:
    """A one-line text progress bar on stderr."""

    def __init__(self, total: int, enabled: bool = True, width: int = 30) -> None:
        self.total, self.done, self.width = max(1, total), 0, width
        self.enabled = enabled
        self.t0 = time.monotonic()

    def step(self, label: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        frac = self.done / self.total
        fill = int(round(self.width * frac))
        el = time.monotonic() - self.t0
        eta = el / frac - el if frac > 0 else 0.0
        sys.stderr.write(f"\r[{'#' * fill}{'-' * (self.width - fill)}] {self.done}/{self.total}"
                         f" {el:5.0f}s eta {eta:4.0f}s  {label[:40]:<40}")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


# ---------------------------------------------------------------------------------------------
# Work items, run in worker processes (each keeps one runner: mappers and scenes are reused).

_RUNNER = None


def _trial(item: tuple[str, str, int, bool]) -> dict:
    global _RUNNER
    from common.sim.grasp_trials import GraspTrialRunner

    if _RUNNER is None:
        _RUNNER = GraspTrialRunner()
    spec, mode, seed, feedback = item
    res = _RUNNER.run(spec, mode, seed, feedback=feedback)
    return {**res._asdict(), "feedback": feedback}


def _run_items(items: list[tuple[str, str, int, bool]], jobs: int, progress: Progress
               ) -> list[dict]:
    out = []
    if jobs <= 1:
        for it in items:
            out.append(_trial(it))
            progress.step(f"{it[0]} {it[1]}{' fb' if it[3] else ''}")
        return out
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for it, res in zip(items, pool.map(_trial, items, chunksize=1), strict=True):
            out.append(res)
            progress.step(f"{it[0]} {it[1]}{' fb' if it[3] else ''}")
    return out


# ---------------------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="teleop bench experiments",
                                description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--quick", action="store_true",
                   help="CI size: 1 seed per object, no service loop, box only")
    p.add_argument("--trials", type=int, default=21,
                   help="Fig. 6 trials per method and grasp type (split over 3 objects)")
    p.add_argument("--nonrigid-trials", type=int, default=20,
                   help="non-rigid trials per condition (with / without feedback)")
    p.add_argument("--objects", default="",
                   help="comma-separated Fig. 6 / non-rigid specs to run (default all)")
    p.add_argument("--figure", choices=("5", "6", "10", "all"), default="all",
                   help="5: only the Fig. 5 picture; 6: only the grasp comparison; "
                        "10: only the Fig. 10 tasks; all (default)")
    p.add_argument("--loop", dest="loop", action="store_true", default=None,
                   help="run the Fig. 10 rigid and stacking tasks through `teleop up` "
                        "(default on, off with --quick)")
    p.add_argument("--no-loop", dest="loop", action="store_false")
    p.add_argument("--loop-trials", type=int, default=2,
                   help="`teleop up` runs per rigid object (default 2: 20 for the ten objects)")
    p.add_argument("--stack-trials", type=int, default=20,
                   help="`teleop up` runs of the stacking task (default 20)")
    p.add_argument("--loop-duration", type=float, default=75.0,
                   help="`teleop up --duration` per run [s]")
    p.add_argument("--base-port", type=int, default=7700, help="first port for `teleop up`")
    p.add_argument("--jobs", type=int, default=2, help="worker processes for the trials")
    p.add_argument("--no-sensitivity", dest="sensitivity", action="store_false",
                   help="skip the hybrid variant with a 15 mm S1 pinch threshold")
    p.add_argument("--out-dir", default=str(REPO / "docs" / "img"), help="where PNGs go")
    p.add_argument("--markdown", default=str(REPO / "docs" / "experiments.md"),
                   help="Markdown table path ('' to skip)")
    p.add_argument("--no-images", action="store_true", help="no PNGs (tests)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--raw", default=str(Path(tempfile.gettempdir())
                                        / "teleop_experiments_raw.json"),
                   help="where every trial's result is saved before the pictures are made")
    p.add_argument("--from-raw", metavar="FILE",
                   help="no trials: rebuild the report and pictures from a --raw file")
    return p


def _rate_entry(results: list[dict]) -> dict:
    r = wilson(sum(1 for x in results if x["success"]), len(results))
    return {"rate": r.rate, "ci95": [r.low, r.high], "trials": r.trials,
            "successes": r.successes}


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(list(argv) if argv is not None else None)
    t0 = time.monotonic()
    out_dir = Path(args.out_dir)
    images: list[str] = []
    if args.figure == "5":
        path = None if args.no_images else _fig5(out_dir)
        if args.json:
            print(json.dumps({"figure5": str(path) if path else None}))
        return 0

    from common.sim.grasp_trials import MODE_VARIANTS, MODES

    wanted = set(filter(None, args.objects.split(",")))

    def pick(specs: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(s for s in specs if not wanted or s in wanted)

    do6 = args.figure in ("6", "all")
    do10 = args.figure in ("10", "all")
    loop = (not args.quick) if args.loop is None else args.loop
    groups = {"precision": pick(PRECISION_SPECS), "power": pick(POWER_SPECS)}
    items: list[tuple[str, str, int, bool]] = []
    if do6:
        for specs in groups.values():
            if not specs:
                continue
            seeds = 1 if args.quick else math.ceil(args.trials / len(specs))
            modes = MODES + (tuple(MODE_VARIANTS) if args.sensitivity and not args.quick else ())
            items += [(s, m, seed, False) for m in modes for s in specs for seed in range(seeds)]
    nonrigid = pick(NONRIGID_SPECS[:1] if args.quick else NONRIGID_SPECS) if do10 else ()
    if nonrigid:
        per = 1 if args.quick else math.ceil(args.nonrigid_trials / len(nonrigid))
        items += [(s, "hybrid", 1000 + seed, fb) for fb in (True, False) for s in nonrigid
                  for seed in range(per)]
    loop_plan = _loop_plan(args) if (do10 and loop) else []
    if args.from_raw:
        raw = json.loads(Path(args.from_raw).read_text())
        results, loop_results = raw["results"], raw["loop_results"]
        loop_plan = loop_plan if loop_results else []
        elapsed_trials_s = raw.get("elapsed_s", 0.0)
    else:
        progress = Progress(len(items) + len(loop_plan), enabled=not args.no_progress)
        results = _run_items(items, args.jobs, progress)
        loop_results = _run_loop(loop_plan, args, progress)
        progress.close()
        elapsed_trials_s = time.monotonic() - t0
        if args.raw:
            Path(args.raw).write_text(json.dumps({"results": results,
                                                  "loop_results": loop_results,
                                                  "elapsed_s": elapsed_trials_s}))

    report: dict = {"success_rate": {}, "ci95": {}, "trials": {}, "successes": {}}

    def put(key: str, res: list[dict]) -> None:
        e = _rate_entry(res)
        report["success_rate"][key] = e["rate"]
        report["ci95"][key] = e["ci95"]
        report["trials"][key] = e["trials"]
        report["successes"][key] = e["successes"]

    fig6 = [r for r in results if r["grasp"] in ("precision", "power")]
    for mode in MODES:
        for grasp in ("precision", "power"):
            put(f"{mode}_{grasp}", [r for r in fig6 if r["mode"] == mode and r["grasp"] == grasp])
    variant_cells = []  # sensitivity rows, apart from the paper's three methods
    for mode in MODE_VARIANTS:
        for grasp in ("precision", "power"):
            cell = [r for r in fig6 if r["mode"] == mode and r["grasp"] == grasp]
            if cell:
                put(f"{mode}_{grasp}", cell)
                variant_cells.append(f"{mode}_{grasp}")
    per_object: dict = {}
    for r in fig6:
        e = per_object.setdefault(r["spec"], {}).setdefault(r["mode"], [0, 0])
        e[0] += int(r["success"])
        e[1] += 1
    report["per_object"] = {k: {m: {"successes": v[0], "trials": v[1]} for m, v in d.items()}
                            for k, d in per_object.items()}
    # Hybrid minus each baseline, per grasp type [percentage points].
    sr = report["success_rate"]
    report["hybrid_advantage_pp"] = {
        f"{base}_{g}": (None if sr[f"hybrid_{g}"] is None or sr[f"{base}_{g}"] is None
                        else round(100 * (sr[f"hybrid_{g}"] - sr[f"{base}_{g}"]), 1))
        for base in MODES[1:] for g in ("precision", "power")}

    # Why hybrid power grasps fail or hold: eq 2's pinch projection of the S1 vectors.
    hp = [r for r in fig6 if r["mode"] == "hybrid" and r["grasp"] == "power"
          and r.get("pinch_vectors", -1) >= 0]
    pinched = [r for r in hp if r["pinch_vectors"] > 0]
    report["diagnostics"] = {
        "hybrid_power_trials_with_pinch_projection": len(pinched),
        "hybrid_power_trials_checked": len(hp),
        "successes_with_pinch_projection": sum(1 for r in pinched if r["success"]),
        "successes_without_pinch_projection": sum(1 for r in hp if r["success"])
        - sum(1 for r in pinched if r["success"]),
    }
    nr = [r for r in results if r["grasp"] == "nonrigid"]
    with_fb = [r for r in nr if r["feedback"]]
    without_fb = [r for r in nr if not r["feedback"]]
    put("nonrigid", with_fb)
    put("nonrigid_without_feedback", without_fb)
    report["deformation_with_feedback"] = _mean([r["deformation"] for r in with_fb])
    report["deformation_without_feedback"] = _mean([r["deformation"] for r in without_fb])
    report["deformation_per_object"] = {
        s: {"with_feedback": _mean([r["deformation"] for r in with_fb if r["spec"] == s]),
            "without_feedback": _mean([r["deformation"] for r in without_fb if r["spec"] == s])}
        for s in nonrigid}
    rigid = [x for x in loop_results if x["kind"] == "rigid" and x["error"] is None]
    stack = [x for x in loop_results if x["kind"] == "stack" and x["error"] is None]
    put("rigid", rigid)
    put("stack", stack)
    report["loop"] = {
        "ran": bool(loop_plan),
        "runs": loop_results,
        "errors": sum(1 for x in loop_results if x["error"] is not None),
        "objects_without_operator_script": [o for o, t in _rigid_tasks().items() if t is None]
        if loop_plan else [],
    }
    report["n_trials"] = len(results) + len(loop_results)
    report["quick"] = bool(args.quick)
    report["map_ms_mean"] = {m: _mean([r["map_ms"] for r in fig6 if r["mode"] == m])
                             for m in MODES}
    report["elapsed_s"] = round(elapsed_trials_s, 1)

    image_errors = []
    if not args.no_images:
        chart_modes = MODES + tuple(m for m in MODE_VARIANTS if f"{m}_power" in variant_cells)
        makers = [lambda: _charts(out_dir, report, chart_modes)]
        if args.figure == "all":
            makers += [lambda: [str(_fig5(out_dir))], lambda: [str(_snapshots(out_dir, groups))]]
        for make in makers:
            try:
                images += make()
            except Exception as exc:  # a picture must not lose the measured numbers
                image_errors.append(f"{type(exc).__name__}: {exc}")
    report["images"] = images
    report["image_errors"] = image_errors
    if args.markdown:
        from benchmarks.experiments.report import write_markdown

        write_markdown(Path(args.markdown), report, MODES, GOALS, variant_cells)
    if args.json:
        print(json.dumps(report))
    else:
        from benchmarks.experiments.report import text_table

        print(text_table(report, MODES))
    return 0


def _mean(values: list[float]) -> float | None:
    return round(sum(values) / len(values), 5) if values else None


def _rigid_tasks() -> dict:
    from benchmarks.experiments.loop import rigid_tasks

    return rigid_tasks()


def _loop_plan(args) -> list[tuple[str, str, int]]:
    from benchmarks.experiments.loop import STACK_TASK

    plan = [("rigid", t, k) for t in _rigid_tasks().values() if t for k in range(args.loop_trials)]
    plan += [("stack", STACK_TASK, k) for k in range(args.stack_trials)]
    return plan


def _run_loop(plan: list[tuple[str, str, int]], args, progress: Progress) -> list[dict]:
    from benchmarks.experiments.loop import run_task

    out = []
    for i, (kind, task, k) in enumerate(plan):
        # Fresh ports per run: a port left in TIME_WAIT never blocks the next stack.
        res = run_task(task, args.loop_duration, args.base_port + 10 * (i % 20))
        out.append({"kind": kind, "trial": k, **res._asdict()})
        progress.step(f"teleop up {task}")
    return out


def _fig5(out_dir: Path) -> Path:
    from benchmarks.experiments.pictures import figure5

    return figure5(out_dir / "experiments_fig5_hand_poses.png")


def _charts(out_dir: Path, report: dict, modes: tuple[str, ...]) -> list[str]:
    from benchmarks.experiments.pictures import bar_chart

    def cell(key: str):
        r = report["success_rate"].get(key)
        lo, hi = report["ci95"].get(key, [None, None])
        return (r, lo, hi, report["trials"].get(key, 0))

    paths = [bar_chart(out_dir / "experiments_fig6_grasp_success.png",
                       "Fig. 6 — grasp success by mapping method (95% Wilson CI)",
                       ["precision", "power"],
                       {m: [cell(f"{m}_precision"), cell(f"{m}_power")] for m in modes},
                       goal={"precision": 0.9, "power": 0.9})]
    keys = ["rigid", "stack", "nonrigid", "nonrigid_without_feedback"]
    labels = ["rigid (loop)", "stack (loop)", "non-rigid\n(feedback)", "non-rigid\n(no feedback)"]
    paths.append(bar_chart(out_dir / "experiments_fig10_task_success.png",
                           "Fig. 10 — task success (95% Wilson CI)", labels,
                           {"hybrid": [cell(k) for k in keys]},
                           goal={"rigid (loop)": 0.8, "stack (loop)": 0.6}))
    return [str(p) for p in paths]


def _snapshots(out_dir: Path, groups: dict[str, tuple[str, ...]]) -> Path:
    from benchmarks.experiments.pictures import trial_snapshots
    from common.sim.grasp_trials import MODES, GraspTrialRunner

    specs = [s for s in (groups["precision"][:1] + groups["power"][:1])]
    cells = [(s, m, 0) for s in specs for m in MODES]
    return trial_snapshots(out_dir / "experiments_fig6_trials.png", GraspTrialRunner(), cells,
                           cols=len(MODES))


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    sys.exit(main())
