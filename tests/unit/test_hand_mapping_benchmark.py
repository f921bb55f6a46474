"""benchmarks/hand.py: one flat JSON-able dict, peers on the same frames, errors reported."""

from __future__ import annotations

import json

import pytest

from benchmarks import hand


def test_benchmark_reports_speed_quality_and_peer_speedup():
    pytest.importorskip("dexi_rs")
    out = hand.run(["--modes", "hybrid,direct_joint", "--peers", "dexi"])
    json.dumps(out)  # what --json prints
    assert out["frames"] >= 1000
    for prefix in ("hybrid", "direct_joint", "dexi"):
        for key in ("p50_ms", "p99_ms", "pinch_gap_mm_max", "self_collision_frames",
                    "joint_err_rad_mean", "tip_err_mm_mean", "jitter_rad_mean"):
            assert f"{prefix}_{key}" in out, f"{prefix}_{key}"
    assert out["speedup_vs_dexi_p50"] == pytest.approx(out["dexi_p50_ms"] / out["hybrid_p50_ms"])
    # same frames, same hand, same metric code: DexPilot closes pinches too
    assert out["dexi_pinch_gap_mm_max"] < 10.0
    assert out["hybrid_power_joint_err_rad_mean"] < out["dexi_power_joint_err_rad_mean"]


def test_a_peer_that_cannot_run_is_named_with_the_reason():
    out = hand.run(["--modes", "direct_joint", "--peers", "nosuchpeer"])
    assert "unknown peer" in out["nosuchpeer_error"]
    assert "direct_joint_p50_ms" in out and "speedup_vs_nosuchpeer_p50" not in out
