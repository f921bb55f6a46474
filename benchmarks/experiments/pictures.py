"""Pictures of the experiments: Fig. 5 (human poses beside their hybrid mapping), bar charts of
the success rates, and MuJoCo snapshots of the Fig. 6 trials.

Bar charts use matplotlib's Agg backend (no display); 3-D pictures come from MuJoCo's
offscreen renderer (``MUJOCO_GL=egl`` or ``osmesa``; set to egl when unset).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

#: Fig. 5 grasp types: (label, human pose name or "power:<diameter m>").
FIG5_POSES: tuple[tuple[str, str], ...] = (
    ("pinch (index)", "pinch_index"),
    ("pinch (middle)", "pinch_middle"),
    ("pinch (ring)", "pinch_ring"),
    ("pinch (little)", "pinch_little"),
    ("tripod", "tripod"),
    ("lateral", "lateral"),
    ("power (5 cm)", "power:0.05"),
    ("fist", "fist"),
)
_FINGER_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd")
_MODE_COLOURS = {"hybrid": "#1f77b4", "direct_joint": "#ff7f0e", "direct_cartesian": "#2ca02c",
                 "hybrid_s1_15mm": "#9fb7d3"}


def _human_q(hand, spec: str) -> np.ndarray:
    if spec.startswith("power:"):
        return hand.power_grasp(float(spec.split(":", 1)[1]))
    return hand.pose(spec)


def hybrid_robot_poses(specs: Sequence[str], frames: int = 30, mapping: str = "casia"
                       ) -> tuple[list[str], list[np.ndarray]]:
    """Hybrid-mapped robot hand joints for each human pose, reached along a closing motion
    from the open hand (so the warm start and pinch hysteresis behave as in use)."""
    from common.human.hand import default_hand
    from common.mapping.hand.mapper import create_mapper

    hand = default_hand()
    mapper = create_mapper(mapping, "hybrid")
    out = []
    q_open = hand.pose("open")
    for spec in specs:
        mapper.reset()
        q_end = _human_q(hand, spec)
        for s in np.linspace(0.0, 1.0, frames):
            q = q_open + s * (q_end - q_open)
            r = mapper.map(hand.keypoints_m(q), q)
        for _ in range(5):  # the operator holds the pose
            r = mapper.map(hand.keypoints_m(q_end), q_end)
        out.append(r.q_rad.copy())
    return list(mapper.joint_names), out


def figure5(path: str | Path, width_px: int = 260, height_px: int = 260) -> Path:
    """One PNG: for each grasp type, the 21-keypoint human hand (skeleton) above the robot
    hand pose that the hybrid mapping gives, both seen from the same direction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mujoco

    from common.human.hand import default_hand
    from common.models import mj_qpos_index
    from common.models.scene import load_scene_mujoco

    hand = default_hand()
    specs = [s for _, s in FIG5_POSES]
    names, robot_q = hybrid_robot_poses(specs)
    model = load_scene_mujoco(robot="hand")
    data = mujoco.MjData(model)
    qi = mj_qpos_index(model, names)
    wrist = model.body("wrist_link").id
    cam = model.camera("three_quarter").id
    renderer = mujoco.Renderer(model, height_px, width_px)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    n = len(FIG5_POSES)
    fig, axes = plt.subplots(2, n, figsize=(1.9 * n, 4.2), dpi=110)
    for k, ((label, spec), q_robot) in enumerate(zip(FIG5_POSES, robot_q, strict=True)):
        data.qpos[:] = 0.0
        data.qpos[qi] = q_robot
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, "three_quarter")
        img = renderer.render().copy()
        # Human keypoints in the robot wrist's world orientation (both frames: x toward the
        # fingers, y toward the thumb, palm -z), projected on the camera's image axes.
        R_wrist = data.xmat[wrist].reshape(3, 3)
        R_cam = data.cam_xmat[cam].reshape(3, 3)
        kp = hand.keypoints_m(_human_q(hand, spec)) @ R_wrist.T
        uv = kp @ R_cam[:, :2]
        ax = axes[0, k]
        for f in range(5):
            chain = [0] + [1 + 4 * f + j for j in range(4)]
            ax.plot(uv[chain, 0], uv[chain, 1], "-o", color=_FINGER_COLOURS[f], ms=2.5, lw=1.8)
        ax.plot(uv[[1, 5, 9, 13, 17], 0], uv[[1, 5, 9, 13, 17], 1], "-", color="0.5", lw=1)
        ax.set_aspect("equal")
        ax.set_xlim(uv[:, 0].mean() - 0.11, uv[:, 0].mean() + 0.11)
        ax.set_ylim(uv[:, 1].mean() - 0.11, uv[:, 1].mean() + 0.11)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(label, fontsize=9)
        axes[1, k].imshow(img)
        axes[1, k].axis("off")
    axes[0, 0].set_ylabel("human (21 keypoints)", fontsize=9)
    fig.text(0.005, 0.27, "CASIA-like hand\n(hybrid mapping)", fontsize=9, rotation=90,
             va="center")
    fig.suptitle("Fig. 5 — human hand poses and the robot hand poses the hybrid mapping gives",
                 fontsize=10)
    fig.tight_layout(rect=(0.015, 0, 1, 0.95))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    renderer.close()
    return path


def bar_chart(path: str | Path, title: str, groups: Sequence[str],
              series: dict[str, Sequence[tuple[float | None, float | None, float | None, int]]],
              goal: dict[str, float] | None = None) -> Path:
    """Grouped bars of success rates with 95 % Wilson intervals.

    ``series``: name -> per group (rate, low, high, trials); a None rate draws no bar.
    ``goal``: group -> a goal rate drawn as a dashed tick.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(1.4 + 1.6 * len(groups) * max(1, len(series)) / 2, 3.4),
                           dpi=110)
    width = 0.8 / max(1, len(series))
    x0 = np.arange(len(groups))
    for i, (name, vals) in enumerate(series.items()):
        xs = x0 - 0.4 + width * (i + 0.5)
        for x, (rate, lo, hi, n) in zip(xs, vals, strict=True):
            if rate is None:
                ax.text(x, 0.02, "n/a", ha="center", fontsize=7, rotation=90)
                continue
            ax.bar(x, 100 * rate, width * 0.92, color=_MODE_COLOURS.get(name, "#1f77b4"),
                   label=name if x == xs[0] else None)
            # max(0, ...): the interval holds the rate; only rounding can put it outside.
            ax.errorbar(x, 100 * rate, yerr=[[100 * max(0.0, rate - lo)],
                                             [100 * max(0.0, hi - rate)]],
                        color="k", capsize=3, lw=1)
            ax.text(x, 100 * hi + 2, f"{100 * rate:.0f}%\nn={n}", ha="center", fontsize=7)
    if goal:
        for j, g in enumerate(groups):
            if g in goal:
                ax.hlines(100 * goal[g], j - 0.45, j + 0.45, colors="0.3", linestyles="--", lw=1)
    ax.set_xticks(x0, groups)
    ax.set_ylim(0, 125)
    ax.set_yticks(range(0, 101, 20))
    ax.set_ylabel("success rate [%]")
    ax.set_title(title, fontsize=10)
    if len(series) > 1:
        ax.legend(fontsize=8, loc="upper right", ncols=len(series))
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def trial_snapshots(path: str | Path, runner, cells: Sequence[tuple[str, str, int]],
                    cols: int, width_px: int = 300, height_px: int = 240) -> Path:
    """A grid of MuJoCo pictures, one per (spec, mode, seed) trial, taken during the hold."""
    import mujoco
    from PIL import Image, ImageDraw

    from common.sim.grasp_trials import GRASP_SPECS

    tiles = []
    for spec_name, mode, seed in cells:
        frames: list = []
        res = runner.run(spec_name, mode, seed, frames=frames)
        spec = GRASP_SPECS[spec_name]
        sc = runner.scene(spec.obj, runner.draw(spec, seed))
        d = dict(frames)["lift"]
        with mujoco.Renderer(sc.model, height_px, width_px) as r:
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            palm = d.xpos[sc.model.body("palm").id]
            cam.lookat[:] = palm + np.array([0.0, 0.0, -0.06])
            cam.distance, cam.azimuth, cam.elevation = 0.55, 215.0, -20.0
            r.update_scene(d, cam)
            img = Image.fromarray(r.render().copy())
        draw = ImageDraw.Draw(img)
        verdict = "success" if res.success else f"fail (lift {100 * res.max_lift_m:.0f} cm)"
        draw.rectangle((0, 0, width_px, 30), fill=(255, 255, 255))
        draw.text((4, 2), f"{spec_name} / {mode}", fill=(0, 0, 0))
        draw.text((4, 16), verdict, fill=(0, 120, 0) if res.success else (180, 0, 0))
        tiles.append(np.asarray(img))
    rows = [np.concatenate(tiles[i:i + cols], axis=1) for i in range(0, len(tiles), cols)]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(rows, axis=0)).save(path, optimize=True)
    return path
