"""The experiments' results as a Markdown page and as a plain-text table."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


def _pct(rate: float | None) -> str:
    return "n/a" if rate is None else f"{100 * rate:.0f} %"


def _ci(ci: list) -> str:
    if not ci or ci[0] is None:
        return "—"
    return f"{100 * ci[0]:.0f}–{100 * ci[1]:.0f} %"


def _row(report: dict, key: str, label: str, goal: float | None = None) -> str:
    sr, n = report["success_rate"].get(key), report["trials"].get(key, 0)
    s = report["successes"].get(key, 0)
    g = "" if goal is None else f"≥ {100 * goal:.0f} %"
    verdict = "" if goal is None or sr is None else ("met" if sr >= goal else "missed")
    return (f"| {label} | {_pct(sr)} | {s}/{n} | {_ci(report['ci95'].get(key))} | {g} "
            f"| {verdict} |")


def write_markdown(path: Path, report: dict, modes: tuple[str, ...], goals: dict,
                   variant_cells: Sequence[str] = ()) -> Path:
    """Rewrite the results section of ``docs/experiments.md`` (between the markers) or the
    whole file when it has none. ``variant_cells``: report keys of the sensitivity variants
    (``common.sim.grasp_trials.MODE_VARIANTS``) that were run, tabled apart."""
    lines = ["<!-- results:start (written by `teleop bench experiments`) -->", "",
             f"Run: {'quick' if report['quick'] else 'full'}, {report['n_trials']} trials, "
             f"{report['elapsed_s']:.0f} s.", "",
             "### Fig. 6 — grasp success by mapping method (in-process MuJoCo trials)", "",
             "| cell | success | n | 95 % CI (Wilson) | goal | |", "|---|---|---|---|---|---|"]
    for m in modes:
        for g in ("precision", "power"):
            key = f"{m}_{g}"
            lines.append(_row(report, key, f"{m} / {g}", goals.get(key)))
    if variant_cells:
        lines += ["", "Sensitivity (not one of the paper's methods): hybrid with eq 2's S1 "
                  "pinch projection starting at 15 mm instead of the mapping file's value:", "",
                  "| cell | success | n | 95 % CI (Wilson) | | |", "|---|---|---|---|---|---|"]
        lines += [_row(report, k, k) for k in variant_cells]
    lines += ["", "Hybrid minus baseline [percentage points]:", "",
              "| baseline | precision | power |", "|---|---|---|"]
    adv = report["hybrid_advantage_pp"]
    for m in modes[1:]:
        p, w = adv.get(f"{m}_precision"), adv.get(f"{m}_power")
        lines.append(f"| {m} | {'n/a' if p is None else f'{p:+.0f}'} | "
                     f"{'n/a' if w is None else f'{w:+.0f}'} |")
    dg = report.get("diagnostics", {})
    if dg.get("hybrid_power_trials_checked"):
        n_p = dg["hybrid_power_trials_with_pinch_projection"]
        n_all = dg["hybrid_power_trials_checked"]
        lines += ["", f"Hybrid power trials in which eq 2's pinch projection of a thumb→finger "
                  f"vector was active at the end of the closure: {n_p} of {n_all} "
                  f"({dg['successes_with_pinch_projection']} of them succeeded; "
                  f"{dg['successes_without_pinch_projection']} of the other {n_all - n_p})."]
    lines += ["", "Per object (successes / trials):", "",
              "| object | " + " | ".join(modes) + " |", "|---|" + "---|" * len(modes)]
    for obj, d in report["per_object"].items():
        cells = [f"{d[m]['successes']}/{d[m]['trials']}" if m in d else "—" for m in modes]
        lines.append(f"| {obj} | " + " | ".join(cells) + " |")
    lines += ["", "### Fig. 10 — tasks", "",
              "| task | success | n | 95 % CI (Wilson) | goal | |", "|---|---|---|---|---|---|",
              _row(report, "rigid", "rigid objects (services loop)", goals.get("rigid")),
              _row(report, "stack", "stacking (services loop)", goals.get("stack")),
              _row(report, "nonrigid", "non-rigid, force feedback (in-process)"),
              _row(report, "nonrigid_without_feedback",
                   "non-rigid, no feedback (in-process)"), ""]
    dw, dn = report["deformation_with_feedback"], report["deformation_without_feedback"]
    lines.append("Deformation of the non-rigid objects (mean over trials of the largest "
                 "relative shape change):")
    lines += ["", "| object | with feedback | without feedback |", "|---|---|---|"]
    for obj, d in report["deformation_per_object"].items():
        lines.append(f"| {obj} | {_num(d['with_feedback'])} | {_num(d['without_feedback'])} |")
    lines.append(f"| all | {_num(dw)} | {_num(dn)} |")
    loop = report["loop"]
    lines += [""]
    if not loop["ran"]:
        lines.append("The services loop (`teleop up --task`) was not run (`--quick` or "
                     "`--no-loop`).")
    else:
        lines.append(f"Services loop: {len(loop['runs'])} `teleop up` runs, {loop['errors']} "
                     "did not complete (excluded from the rates; reasons below). Objects the "
                     "simulated operator has no script for: "
                     f"{', '.join(loop['objects_without_operator_script']) or 'none'}.")
        lines += ["", "| run | success | lift [m] | hold [s] | e2e latency p99 [ms] |",
                  "|---|---|---|---|---|"]
        for r in loop["runs"]:
            lat = r.get("e2e_latency_p99_ms")
            lines.append(f"| {r['task']} | {'yes' if r['success'] else 'no'} | "
                         f"{r['lift_height_m']:.3f} | {r['hold_s']:.1f} | "
                         f"{'n/a' if lat is None else f'{lat:.0f}'} |")
        errs = sorted({f"{r['task']}: {r['error']}" for r in loop["runs"] if r["error"]})
        if errs:
            lines += [""] + [f"- `{e[:200]}`" for e in errs[:8]]
    lines += ["", "![Fig. 6 success](img/experiments_fig6_grasp_success.png)", "",
              "![Fig. 10 success](img/experiments_fig10_task_success.png)", "",
              "<!-- results:end -->"]
    block = "\n".join(lines) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = path.read_text() if path.exists() else ""
    start, end = "<!-- results:start", "<!-- results:end -->"
    if start in text and end in text:
        head = text[:text.index(start)]
        tail = text[text.index(end) + len(end):].lstrip("\n")
        text = head + block + ("\n" + tail if tail else "")
    else:
        text = (text.rstrip("\n") + "\n\n" if text else "# Experiments\n\n") + block
    path.write_text(text)
    return path


def _num(v: float | None) -> str:
    return "n/a" if v is None else f"{100 * v:.1f} %"


def text_table(report: dict, modes: tuple[str, ...]) -> str:
    """A few lines for a terminal."""
    out = []
    for key in [f"{m}_{g}" for m in modes for g in ("precision", "power")] + [
            "rigid", "stack", "nonrigid", "nonrigid_without_feedback"]:
        sr, n = report["success_rate"].get(key), report["trials"].get(key, 0)
        out.append(f"{key:<28} {_pct(sr):>6}  n={n:<3} CI {_ci(report['ci95'].get(key))}")
    out.append(f"deformation with / without feedback: "
               f"{_num(report['deformation_with_feedback'])} / "
               f"{_num(report['deformation_without_feedback'])}")
    return "\n".join(out)
