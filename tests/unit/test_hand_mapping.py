"""Hand mapping: configuration, kinematics, solver behaviour, the three modes, two hands."""

from __future__ import annotations

import numpy as np
import pytest

from common.human.hand import HandModel
from common.mapping.hand import MappingConfigError, create_mapper, load_mapping
from common.mapping.hand.config import CONFIG_DIR
from common.mapping.hand.human_angles import angles_from_keypoints
from common.mapping.hand.vectors import S1, VectorTargets, build_vector_group
from common.models import DIP_PIP_COUPLING, HAND_MAPPER_JOINT_NAMES

HAND = HandModel()


@pytest.fixture(scope="module")
def casia():
    return load_mapping("casia")


@pytest.fixture(scope="module")
def hybrid(casia):
    return create_mapper(casia, "hybrid")


def _frame(pose: str):
    q = HAND.pose(pose)
    return HAND.keypoints_m(q), q


def _raw_casia() -> dict:
    import tomllib

    with (CONFIG_DIR / "casia.toml").open("rb") as fh:
        raw = tomllib.load(fh)
    raw["source_path"] = str(CONFIG_DIR / "casia.toml")
    return raw


# ---------------------------------------------------------------- configuration errors
def test_unknown_frame_error_names_the_frame_and_lists_valid_ones():
    raw = _raw_casia()
    raw["fingertips"]["index"] = {"frame": "index_tipp", "keypoint": 8}
    with pytest.raises(MappingConfigError) as err:
        create_mapper(load_mapping(raw), "hybrid")
    assert "index_tipp" in str(err.value) and "index_tip" in str(err.value)
    assert "valid frames" in str(err.value)


def test_unknown_field_error_names_the_field():
    raw = _raw_casia()
    raw["weights"]["mu9"] = 1.0
    with pytest.raises(MappingConfigError, match=r"weights\.mu9"):
        load_mapping(raw)


def test_unknown_robot_joint_in_joint_map_lists_valid_joints():
    raw = _raw_casia()
    raw["joints"][0] = {"robot": "index_abd", "human": "index_mcp_abd"}
    with pytest.raises(MappingConfigError, match=r"joints\[0\]\.robot.*index_mcp_abd"):
        create_mapper(load_mapping(raw), "direct_joint")


def test_unknown_human_joint_is_rejected_with_the_valid_names():
    raw = _raw_casia()
    raw["joints"][0] = {"robot": "index_mcp_abd", "human": "index_spread"}
    with pytest.raises(MappingConfigError, match="thumb_cmc_abd"):
        load_mapping(raw)


def test_unknown_mode_lists_the_modes(casia):
    with pytest.raises(MappingConfigError, match="direct_cartesian"):
        create_mapper(casia, "telepathy")


def test_missing_mapping_file_lists_builtin_mappings():
    with pytest.raises(MappingConfigError, match="casia"):
        load_mapping("no_such_hand")


# ---------------------------------------------------------------- kinematics and gradient
def test_objective_gradient_matches_finite_differences(hybrid):
    kp, q = _frame("pinch_index")
    hybrid.reset()
    hybrid.map(kp, q)  # sets targets, joint targets, projection state
    rng = np.random.default_rng(3)
    kin = hybrid.kin
    u = kin.clamp_free(hybrid._u_prev + rng.normal(0.0, 0.05, kin.nu))
    f0 = hybrid._evaluate(u.copy())
    g = hybrid._cache_g.copy()
    num = np.zeros(kin.nu)
    h = 1e-6
    for i in range(kin.nu):
        e = np.zeros(kin.nu)
        e[i] = h
        num[i] = (hybrid._evaluate(u + e) - hybrid._evaluate(u - e)) / (2 * h)
    assert np.isfinite(f0)
    assert np.allclose(g, num, rtol=1e-4, atol=1e-7 * max(1.0, np.abs(num).max()))


def test_wrist_is_locked_and_output_is_the_23_mapper_joints(hybrid):
    assert set(hybrid.joint_names) == set(HAND_MAPPER_JOINT_NAMES)
    assert "wrist_pitch" not in hybrid.kin.free_joint_names
    assert hybrid.kin.nu == 19  # 23 joints minus the four coupled DIPs


@pytest.mark.parametrize("mode", ["hybrid", "direct_joint", "direct_cartesian"])
def test_every_mode_keeps_dip_coupled_to_pip_and_within_limits(casia, mode):
    mapper = create_mapper(casia, mode)
    names = mapper.joint_names
    for pose in ("fist", "pinch_ring", "tripod"):
        kp, q = _frame(pose)
        r = mapper.map(kp, q)
        for f in ("index", "middle", "ring", "little"):
            pip, dip = r.q_rad[names.index(f"{f}_pip")], r.q_rad[names.index(f"{f}_dip")]
            assert dip == pytest.approx(DIP_PIP_COUPLING * pip, abs=1e-12)
        assert np.all(r.q_rad >= mapper.kin.q_lower_rad - 1e-9)
        assert np.all(r.q_rad <= mapper.kin.q_upper_rad + 1e-9)


def test_direct_joint_copies_the_corresponding_human_joints(casia):
    mapper = create_mapper(casia, "direct_joint")
    kp, q = _frame("pinch_middle")
    r = mapper.map(kp, q)
    names = mapper.joint_names
    assert r.q_rad[names.index("middle_mcp_flex")] == pytest.approx(q[9])
    assert r.q_rad[names.index("middle_pip")] == pytest.approx(q[10])
    assert r.q_rad[names.index("thumb_ip")] == pytest.approx(q[3])
    assert r.n_evals == 0


# ---------------------------------------------------------------- solver behaviour
def test_pinch_projection_has_hysteresis(casia):
    group = build_vector_group(casia)
    targets = VectorTargets(group, casia)
    s1_index = int(np.flatnonzero(group.kind == S1)[0])  # thumb -> index
    kp, _ = _frame("open")

    def with_gap(d_m: float) -> np.ndarray:
        k = kp.copy()
        k[4] = k[8] + np.array([0.0, d_m, 0.0])
        return k

    states = []
    for d in (0.06, 0.02, 0.04, 0.045, 0.035, 0.049, 0.055, 0.04):
        targets.update(with_gap(d))
        states.append(bool(targets.projected[s1_index]))
    # enters below 3 cm, stays projected up to 5 cm, leaves above, re-enters only below 3 cm
    assert states == [False, True, True, True, True, True, False, False]
    assert np.linalg.norm(targets.target_m[s1_index]) > 0.05  # d > eps branch: alpha d


def test_solver_failure_returns_last_good_solution_and_is_counted(casia):
    mapper = create_mapper(casia, "hybrid")
    kp, q = _frame("pinch_index")
    good = mapper.map(kp, q)

    def broken(u, grad):
        raise RuntimeError("solver blew up")

    mapper._opt.set_min_objective(broken)
    kp2, q2 = _frame("fist")
    r = mapper.map(kp2, q2)
    assert not r.ok
    assert np.array_equal(r.q_rad, good.q_rad)
    assert mapper.counters.solver_failures == 1


def test_time_budget_is_respected_and_counted(casia):
    cfg = casia.model_copy(update={"solver": casia.solver.model_copy(
        update={"max_time_s": 1e-6})})
    mapper = create_mapper(cfg, "hybrid")
    kp, q = _frame("fist")
    r = mapper.map(kp, q)
    assert r.ok and np.all(np.isfinite(r.q_rad))
    assert mapper.counters.budget_hits == 1
    assert r.n_evals <= 3


def test_invalid_input_is_rejected_and_repeats_the_last_output(hybrid):
    kp, q = _frame("open")
    last = hybrid.map(kp, q)
    bad = kp.copy()
    bad[3, 1] = np.nan
    before = hybrid.counters.rejected_inputs
    r = hybrid.map(bad, q)
    assert not r.ok and np.array_equal(r.q_rad, last.q_rad)
    assert hybrid.counters.rejected_inputs == before + 1


def test_held_pose_converges_then_costs_few_evaluations(casia):
    cfg = casia.model_copy(update={"solver": casia.solver.model_copy(
        update={"max_time_s": 1.0})})  # count evaluations, not a loaded machine's time
    mapper = create_mapper(cfg, "hybrid")
    kp, q = _frame("tripod")
    evals = [mapper.map(kp, q).n_evals for _ in range(40)]
    assert evals[0] > 3  # from the open hand: a real solve
    # Warm start near the optimum: SLSQP stops within a few evaluations (3-4 while collision
    # constraints bind, as they do in the tripod; 1 where the stopping test suffices).
    assert max(evals[-5:]) <= 4 < evals[0]
    a, b = mapper.map(kp, q), mapper.map(kp, q)
    # Nearly still: while constraints bind, SLSQP (restarted every frame) creeps toward the
    # optimum by a few mrad a frame at most (README, known gaps).
    assert np.abs(a.q_rad - b.q_rad).max() < 5e-3


# ---------------------------------------------------------------- inputs
def test_human_angles_are_recovered_from_keypoints():
    rng = np.random.default_rng(0)
    for q in [HAND.pose("lateral"), HAND.power_grasp(0.05),
              rng.uniform(HAND.lower_rad, HAND.upper_rad)]:
        assert np.allclose(angles_from_keypoints(HAND.keypoints_m(q)), q, atol=1e-9)


def test_keypoint_input_maps_like_glove_input(casia):
    cfg = casia.model_copy(update={"solver": casia.solver.model_copy(
        update={"max_time_s": 1.0})})  # no time budget: both runs take the same steps
    glove, vision = create_mapper(cfg, "hybrid"), create_mapper(cfg, "hybrid")
    for pose in ("open", "pinch_index", "power_grasp"):
        q = HAND.power_grasp(0.045) if pose == "power_grasp" else HAND.pose(pose)
        kp = HAND.keypoints_m(q)
        a, b = glove.map(kp, q), vision.map(kp, None)
        assert np.allclose(a.q_rad, b.q_rad, atol=1e-6)


# ---------------------------------------------------------------- a second hand
def test_leap_hand_is_driven_by_its_mapping_file_alone():
    pytest.importorskip("dexi_rs")
    leap = load_mapping("leap")
    assert set(leap.fingertips) == {"thumb", "index", "middle", "ring"}  # 4 fingers
    leap = leap.model_copy(update={"solver": leap.solver.model_copy(
        update={"max_time_s": 1.0})})  # converge the same way on a loaded machine
    mapper = create_mapper(leap, "hybrid")
    assert len(mapper.joint_names) == 16 and "12" in mapper.joint_names
    tips = mapper.group.tip_point
    for finger in ("index", "middle", "ring"):
        kp, q = _frame(f"pinch_{finger}")
        for _ in range(10):
            r = mapper.map(kp, q)
        pos = mapper.kin.positions(r.q_rad)
        gap_m = np.linalg.norm(pos[tips["thumb"]] - pos[tips[finger]])
        assert gap_m < 0.005, f"{finger} pinch gap {gap_m * 1e3:.1f} mm"
    # an open hand keeps the thumb away from every finger
    kp, q = _frame("open")
    for _ in range(10):
        r = mapper.map(kp, q)
    pos = mapper.kin.positions(r.q_rad)
    assert min(np.linalg.norm(pos[tips["thumb"]] - pos[tips[f]])
               for f in ("index", "middle", "ring")) > 0.05


# ---------------------------------------------------------------- collision constraints
def test_segment_distance_matches_a_brute_force_search():
    from common.mapping.hand.collision import segment_distances

    rng = np.random.default_rng(1)
    X = rng.normal(size=(4, 100, 3))
    X[:, :10, :] = X[:, :1, :]  # and a few parallel / degenerate segments
    X[3, 5] = X[2, 5]
    X[1, 6] = X[0, 6] + 1e-3 * (X[3, 6] - X[2, 6])
    dist, diff, s, t, c1 = segment_distances(X.copy())
    grid = np.linspace(0.0, 1.0, 801)
    for i in range(X.shape[1]):
        p1, q1, p2, q2 = X[:, i]
        a = p1 + grid[:, None] * (q1 - p1)
        b = p2 + grid[:, None] * (q2 - p2)
        brute = np.min(np.linalg.norm(a[:, None] - b[None], axis=-1))
        assert brute - 2e-3 <= dist[i] <= brute + 1e-12
        a1, a2 = p1 + s[i] * (q1 - p1), p2 + t[i] * (q2 - p2)
        assert np.allclose(a1 - a2, diff[i]) and np.allclose(a1, c1[i])
        assert 0.0 <= s[i] <= 1.0 and 0.0 <= t[i] <= 1.0


def test_collision_constraint_gradient_matches_finite_differences(casia):
    mapper = create_mapper(casia, "hybrid")
    kp, q = _frame("fist")
    for _ in range(3):
        mapper.map(kp, q)
    col, kin = mapper.collision, mapper.kin
    u = mapper._u_prev.copy()
    col.evaluate(kin.update(u), kin.data.J)
    col.begin_frame(np.zeros(4, dtype=bool))
    n = col.n_active
    assert n > 0  # the fist packs the fingers: some pairs are close

    def values(uu):
        col.evaluate(kin.update(uu), kin.data.J)
        v, jq = np.zeros(n), np.zeros((n, kin.model.nv))
        assert col.take_active(v, jq) == v.max()
        assert np.array_equal(v, col.value[col.active])
        return col.value.copy(), col.jac_q @ kin.B  # every pair, not only the active ones

    v0, J = values(u)
    # value = r_a + r_b + margin - dist = margin - clearance
    assert np.allclose(v0, casia.collision.margin_m - col.min_clearance_m(kin.update(u)))
    h = 1e-6
    for j in range(kin.nu):
        du = np.zeros(kin.nu)
        du[j] = h
        fd = (values(u + du)[0] - values(u - du)[0]) / (2 * h)
        assert np.allclose(fd, J[:, j], atol=1e-5), kin.free_joint_names[j]


def test_capsule_spanning_a_joint_is_rejected(casia):
    # The clearance gradient treats each capsule as one rigid link; from the MCP to the DIP
    # the index PIP bends in between.
    caps = [c.model_copy(update={"b": c.b.model_copy(update={"frame": "index_dip"})})
            if c.name == "index_proximal" else c for c in casia.collision.capsules]
    cfg = casia.model_copy(update={"collision": casia.collision.model_copy(
        update={"capsules": caps})})
    with pytest.raises(MappingConfigError, match="index_proximal"):
        create_mapper(cfg, "hybrid")


def test_clearances_are_reused_only_at_the_same_q(casia):
    mapper = create_mapper(casia, "hybrid")
    kp, q = _frame("fist")
    for _ in range(3):
        mapper.map(kp, q)
    col = mapper.collision
    assert mapper._n_con > 0
    u = mapper._u_prev.copy()
    mapper._evaluate(u, exact=True)
    n, v = col.evaluations, mapper._con_val.copy()
    mapper._evaluate(u.copy(), exact=True)  # same q: the stored exact values
    assert col.evaluations == n and np.array_equal(mapper._con_val, v)
    mapper._evaluate(u + 1e-3, exact=True)  # another q: evaluated afresh
    assert col.evaluations == n + 1 and not np.array_equal(mapper._con_val, v)
