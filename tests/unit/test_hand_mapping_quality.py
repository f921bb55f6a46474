"""Hand mapping quality on the fixed human motion set: the paper's claims and the goals."""

from __future__ import annotations

import numpy as np
import pytest

from common.human.hand import POSE_NAMES
from common.mapping.hand import create_mapper, load_mapping
from common.mapping.hand.metrics import QualityEvaluator
from common.mapping.hand.motion_set import POWER_DIAMETERS_M, build_motion_set
from common.mapping.hand.self_collision import collision_checker_for

MODES = ("hybrid", "direct_joint", "direct_cartesian")


@pytest.fixture(scope="module")
def casia():
    cfg = load_mapping("casia")
    # No wall-clock budget: the same steps on a loaded machine as on an idle one.
    return cfg.model_copy(update={"solver": cfg.solver.model_copy(update={"max_time_s": 1.0})})


@pytest.fixture(scope="module")
def motion():
    return build_motion_set()


@pytest.fixture(scope="module")
def results(casia, motion):
    evaluator = QualityEvaluator(casia, motion)
    out = {}
    for mode in MODES:
        mapper = create_mapper(casia, mode)
        q = np.array([mapper.map(k, h).q_rad
                      for k, h in zip(motion.keypoints_m, motion.q20_rad, strict=True)])
        out[mode] = evaluator.evaluate(q)
        out[mode]["failures"] = mapper.counters.solver_failures
    return out


def test_motion_set_is_deterministic_and_covers_every_pose(motion):
    again = build_motion_set()
    assert len(motion) >= 1000
    assert np.array_equal(motion.q20_rad, again.q20_rad)
    held = set(np.array(motion.pose)[motion.holding])
    wanted = {p for p in POSE_NAMES if p != "flat"} | {f"power_{d:.3f}" for d in POWER_DIAMETERS_M}
    assert wanted <= held
    assert {f for f in motion.pinch_finger if f} == {"index", "middle", "ring", "little"}
    assert any("->" in p for p in motion.pose)  # transitions between the poses


def test_hybrid_closes_every_pinch_within_5_mm(results):
    assert results["hybrid"]["pinch_gap_mm_max"] <= 5.0
    assert results["hybrid"]["failures"] == 0


def test_hybrid_has_no_self_collision_on_the_motion_set(results):
    # MuJoCo contacts between hand bodies on every frame; the pinch contact (thumb pad on the
    # finger the human pinches) is the only contact allowed, and pinches still close.
    assert results["hybrid"]["self_collision_frames"] == 0
    assert results["hybrid"]["pad_contact_frames"] > 0
    assert results["hybrid"]["pinch_gap_mm_max"] <= 5.0


def test_collision_capsules_match_the_hand_model(casia):
    """The mapping file's capsules are the MuJoCo link capsules (a model edit must follow):
    the radii, and the segments' end points at a random pose."""
    import mujoco

    from common import models

    mj = models.load_hand_mujoco()
    mapper = create_mapper(casia, "hybrid")
    kin = mapper.kin
    u = np.random.default_rng(3).uniform(kin.u_lower_rad, kin.u_upper_rad)
    q, P = kin.expand(u), kin.update(u)
    data = mujoco.MjData(mj)
    for name in kin.joint_names:
        data.qpos[mj.joint(name).qposadr[0]] = q[kin.model.joints[kin.model.getJointId(name)].idx_q]
    mujoco.mj_kinematics(mj, data)
    ends_map, ends_mj = [], []
    for cap, rows in zip(casia.collision.capsules, mapper.collision.capsule_point_rows,
                         strict=True):
        if cap.digit == "palm":
            continue
        geom = mj.geom(f"{cap.name}_geom")
        assert geom.type == mujoco.mjtGeom.mjGEOM_CAPSULE
        pad = 0.001 if cap.name.endswith("_distal") else 0.0  # the pad stands 1 mm proud
        assert cap.radius_m == pytest.approx(geom.size[0] + pad, abs=1e-6), cap.name
        axis = data.geom_xmat[geom.id].reshape(3, 3)[:, 2] * geom.size[1]  # half-segment
        ends_mj += [data.geom_xpos[geom.id] - axis, data.geom_xpos[geom.id] + axis]
        ends_map += [P[rows[0]], P[rows[1]]]
    # The two models' world frames need not agree: compare every distance between end points.
    A, B = np.array(ends_map), np.array(ends_mj)
    dist_map = np.linalg.norm(A[:, None] - A[None], axis=-1)
    dist_mj = np.linalg.norm(B[:, None] - B[None], axis=-1)
    assert np.abs(dist_map - dist_mj).max() < 1e-6


def test_hybrid_beats_direct_joint_on_pinch_closure(results):
    hybrid, joint = results["hybrid"], results["direct_joint"]
    assert hybrid["pinch_gap_mm_max"] < joint["pinch_gap_mm_max"]
    assert hybrid["pinch_gap_mm_mean"] < 0.5 * joint["pinch_gap_mm_mean"]


def test_hybrid_beats_direct_cartesian_on_power_grasp_joint_similarity(results):
    hybrid, cart = results["hybrid"], results["direct_cartesian"]
    assert hybrid["power_joint_err_rad_mean"] < 0.5 * cart["power_joint_err_rad_mean"]


def test_direct_cartesian_tracks_fingertips_best(results):
    # The metric measures what direct_cartesian optimises: it must come out on top there.
    assert results["direct_cartesian"]["tip_err_mm_mean"] < results["hybrid"]["tip_err_mm_mean"]
    assert results["direct_cartesian"]["tip_err_mm_mean"] < (
        results["direct_joint"]["tip_err_mm_mean"])


def test_self_collision_checker_tells_pinch_contact_from_collision(casia):
    mapper = create_mapper(casia, "direct_joint")
    names = mapper.joint_names
    checker = collision_checker_for(casia, names)
    q = np.zeros(len(names))
    assert checker.count(q).self_collisions == 0  # open hand
    # Thumb swung across the palm: its links go through the palm and the fingers.
    q[names.index("thumb_cmc_flex")] = 1.05
    q[names.index("thumb_mcp_flex")] = 1.1
    q[names.index("thumb_mcp_abd")] = 0.35
    crossed = checker.count(q)
    assert crossed.self_collisions > 0 and crossed.pairs
    # A thumb pressed onto the index pad is a pinch when the human pinches the index.
    pinch_mapper = create_mapper(casia, "hybrid")
    from common.human.hand import HandModel

    hand = HandModel()
    qh = hand.pose("pinch_index")
    for _ in range(10):
        r = pinch_mapper.map(hand.keypoints_m(qh), qh)
    as_pinch = checker.count(r.q_rad, ("index",))
    as_other = checker.count(r.q_rad, ())
    assert as_pinch.pad_contacts > 0
    assert as_other.self_collisions == as_pinch.self_collisions + as_pinch.pad_contacts
