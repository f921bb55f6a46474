"""The paper's simulation experiments: statistics, grasp-trial physics, the benchmark's output."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from benchmarks.experiments.stats import wilson
from common.human.hand import default_hand
from common.sim.grasp_trials import (
    _POWER_BONES,
    FINGER_THICKNESS_M,
    GRASP_SPECS,
    GraspTrialRunner,
    TrialConfig,
    human_grasp_frame,
    human_grasp_motion,
    power_contact_diameter_m,
    power_skin_clearance_m,
    with_config,
)


def test_wilson_interval_matches_textbook_values():
    r = wilson(18, 20)
    assert r.rate == pytest.approx(0.9)
    assert (r.low, r.high) == pytest.approx((0.6990, 0.9721), abs=1e-4)
    zero = wilson(0, 20)
    assert zero.low == 0.0 and zero.high == pytest.approx(0.1611, abs=1e-4)
    assert wilson(0, 0).rate is None
    for n in range(1, 30):  # the interval always holds the observed rate, inside [0, 1]
        for k in range(n + 1):
            r = wilson(k, n)
            assert 0.0 <= r.low <= r.rate <= r.high <= 1.0
    with pytest.raises(ValueError):
        wilson(3, 2)


def test_same_seed_gives_every_mode_the_same_human_motion_and_object_pose():
    runner = GraspTrialRunner()
    a, b = runner.draw(GRASP_SPECS["bottle"], 4), runner.draw(GRASP_SPECS["bottle"], 4)
    np.testing.assert_array_equal(a["motion"].q20_rad, b["motion"].q20_rad)
    np.testing.assert_array_equal(a["obj_xy"], b["obj_xy"])
    c = runner.draw(GRASP_SPECS["bottle"], 5)
    assert not np.allclose(a["obj_xy"], c["obj_xy"])  # the seed does vary the trial


def test_pinch_grasp_point_lies_between_the_thumb_and_finger_pads():
    from common.human.hand import default_hand

    hand = default_hand()
    point, direction = human_grasp_frame(hand, GRASP_SPECS["red_block"])
    assert np.linalg.norm(direction) == pytest.approx(1.0)
    assert point[2] < 0.0  # on the palm side of the hand
    assert 0.05 < point[0] < 0.2  # in front of the palm, within finger reach


@pytest.mark.parametrize("name", ["bottle", "cleanser_bottle", "wine_glass"])
def test_power_motion_closes_on_the_object_not_through_it(name):
    """The operator's power grasp never puts skin more than the squeeze into the object: the
    preshape clears it, the closure ends ``squeeze_m`` (diameter) past skin contact."""
    from common.human.hand import default_hand

    hand, spec, cfg = default_hand(), GRASP_SPECS[name], TrialConfig()
    w_h = spec.width_m / cfg.alpha
    d_c = power_contact_diameter_m(hand, w_h)
    assert 2.0 * power_skin_clearance_m(hand, d_c) == pytest.approx(w_h, abs=2e-4)
    assert d_c > w_h + 0.005  # the bones are chords: the keypoint circle must be wider
    motion = human_grasp_motion(spec, cfg, np.random.default_rng(0), hand)
    assert motion.n_reach > 0
    point, _ = human_grasp_frame(hand, spec, cfg.alpha)
    axis = point[[0, 2]]
    worst = []
    for kp in motion.keypoints_m[:, :, [0, 2]]:
        a = kp[[b[0] for b in _POWER_BONES]]
        ab = kp[[b[1] for b in _POWER_BONES]] - a
        t = np.clip(np.einsum("ij,ij->i", axis - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
        dist = np.linalg.norm(a + t[:, None] * ab - axis, axis=1)
        worst.append(0.5 * w_h + 0.5 * FINGER_THICKNESS_M - dist.min())  # skin depth [m]
    worst = np.array(worst)
    # The preshape clears the object (the frames before it are made away from the object,
    # before the approach: there the thumb swings through where the object will be).
    assert worst[motion.n_reach] < 0.0
    # Closure: never deeper than the squeeze (radius) plus the operator's bias/tremor (a few
    # mm), and it does squeeze.
    assert worst[motion.n_reach:].max() < 0.5 * spec.squeeze_m + 0.006
    assert worst[-1] > 0.0


@pytest.mark.parametrize(("name", "seed"), [("cleanser_bottle", 0), ("wine_glass", 3)])
def test_power_approach_starts_clear_of_the_object_and_lifts_it(name, seed):
    """The robot thumb of the hybrid-mapped preshape reaches 13.5 cm in front of the palm:
    with the pre-grasp straight back along the palm normal it started 12-19 mm inside these
    objects, and the contact solver knocked them over before the hand closed."""
    runner = GraspTrialRunner()
    res = runner.run(name, "hybrid", seed)
    assert res.start_overlap_m < 1e-3, res
    assert res.max_lift_m >= 0.05, res  # standing when the hand closed, so it came up
    straight = with_config(runner, pregrasp_back_m=0.0).run(name, "hybrid", seed)
    assert straight.start_overlap_m > 5e-3  # the check sees the overlap the fix removes


def test_tripod_with_the_thumb_opposed_on_the_reach_lifts_the_block():
    """Closing from the flat hand, the thumb swept in across the palm at right angles to the
    fingers: thumb and index met the block on adjacent faces and squeezed it out sideways."""
    runner = GraspTrialRunner()
    motion = runner.draw(GRASP_SPECS["green_block"], 0)["motion"]
    tripod = default_hand().pose("tripod")
    assert motion.n_reach > 0  # the opposition is formed before the approach
    assert motion.q20_rad[motion.n_reach, 0] == pytest.approx(tripod[0], abs=0.03)
    res = runner.run("green_block", "direct_cartesian", 0)
    assert res.success, res
    flat = with_config(runner, precision_thumb_opposed=False).run("green_block",
                                                                  "direct_cartesian", 0)
    assert not flat.success and flat.tips_in_contact < 3, flat


@pytest.mark.parametrize("seed", [2, 3])
def test_flashlight_is_pinched_below_its_axis_and_held(seed):
    """Pinched at its axis, the hybrid fingertips closed on a chord 5-8 mm above it and the
    body crept out of the pinch after 2.9 s of the 5 s hold (these seeds); pinched 6 mm below
    it, the squeeze pushes it up into the fingers. The placement is the same for every method:
    direct Cartesian holds it too."""
    spec = GRASP_SPECS["flashlight"]
    axis_m = 0.024  # the body's axis at the balance point, lying on the table
    assert spec.grasp_height_m <= axis_m - 0.005
    runner = GraspTrialRunner()
    for mode in ("hybrid", "direct_cartesian"):
        res = runner.run(spec, mode, seed)
        assert res.success and res.tips_in_contact == 2, res
    at_axis = runner.run(replace(spec, grasp_height_m=axis_m), "hybrid", seed)
    # The check sees what the lower pinch fixes: lifted, then dropped before the 5 s.
    assert at_axis.max_lift_m >= 0.05 and not at_axis.success, at_axis


def test_feedback_stops_each_digit_at_its_own_touch_and_the_cup_is_still_lifted():
    """With feedback the operator used to stop the whole hand when the first digit felt
    1.2 N: the other fingers never closed and the cup slid out (this seed among 11 of 20).
    Each digit now stops at its own touch; the grip holds and deforms the cup less than
    closing all the way."""
    runner = GraspTrialRunner()
    felt = runner.run("cup", "hybrid", 1000, feedback=True)
    assert felt.success, felt
    assert felt.felt_force_max_n >= runner.cfg.feedback_threshold_n
    blind = runner.run("cup", "hybrid", 1000)
    assert blind.success, blind
    assert felt.deformation < 0.7 * blind.deformation, (felt.deformation, blind.deformation)


def test_open_hand_lifts_nothing_but_a_closed_grasp_lifts_and_holds():
    runner = GraspTrialRunner()
    open_res = runner.run("red_block", "hybrid", 0, open_hand=True)
    assert not open_res.success
    assert open_res.max_lift_m < 0.01  # the arm rose 10 cm; the object stayed on the table
    closed = runner.run("red_block", "hybrid", 0)
    assert closed.success, closed
    assert closed.hold_s >= 5.0 and closed.max_lift_m >= 0.05


def test_quick_bench_prints_one_json_object_with_the_schema(tmp_path, capsys):
    from benchmarks.experiments import main

    md, raw = tmp_path / "experiments.md", tmp_path / "raw.json"
    rc = main(["--quick", "--figure", "6", "--objects", "red_block", "--no-images",
               "--no-progress", "--jobs", "1", "--markdown", str(md), "--json",
               "--raw", str(raw)])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    for key in ("hybrid_precision", "hybrid_power", "direct_joint_precision",
                "direct_joint_power", "direct_cartesian_precision", "direct_cartesian_power",
                "rigid", "stack", "nonrigid"):
        assert key in report["success_rate"] and key in report["ci95"]
        assert key in report["trials"]
    assert "deformation_with_feedback" in report and "deformation_without_feedback" in report
    assert report["trials"]["hybrid_precision"] == 1
    assert report["trials"]["hybrid_power"] == 0 and report["success_rate"]["hybrid_power"] is None
    assert report["n_trials"] == 3
    lo, hi = report["ci95"]["hybrid_precision"]
    assert 0.0 <= lo <= report["success_rate"]["hybrid_precision"] <= hi <= 1.0
    assert "| hybrid / precision |" in md.read_text()
    assert "Sensitivity" not in md.read_text()

    # The saved trials rebuild the same report, and a sensitivity variant's rows (from
    # MODE_VARIANTS) are tabled apart from the paper's methods.
    saved = json.loads(raw.read_text())
    precision = next(r for r in saved["results"] if r["grasp"] == "precision")
    variant = {**precision, "mode": "hybrid_s1_15mm"}
    raw.write_text(json.dumps({**saved, "results": saved["results"] + [variant]}))
    assert main(["--quick", "--figure", "6", "--objects", "red_block", "--no-images",
                 "--no-progress", "--markdown", str(md), "--json", "--from-raw",
                 str(raw)]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["success_rate"]["hybrid_precision"] == report["success_rate"][
        "hybrid_precision"]
    assert again["trials"]["hybrid_s1_15mm_precision"] == 1
    assert "| hybrid_s1_15mm_precision |" in md.read_text().split("Sensitivity")[1]
