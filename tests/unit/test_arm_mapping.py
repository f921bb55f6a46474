"""Arm motion mapping: eq 5–7 hand-computed, eq 8 IK accuracy, clutch, workspace, rejection."""

from __future__ import annotations

import numpy as np
import pytest

from common.human.arm import HAND_FRAME_IN_PALM, ArmShape, HumanArm
from common.mapping.arm import (
    ArmIK,
    ArmInputError,
    ArmMapper,
    ArmMapperParams,
    ClutchError,
    IkParams,
    MotionMap,
    MotionParams,
    Workspace,
    load_slave_arm,
)
from common.rotations import (
    QUAT_IDENTITY,
    quat_angle_rad,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_multiply,
    quat_normalize,
)

SHAPE = ArmShape(upper_arm_m=0.30, forearm_m=0.25, hand_m=0.08)
L_U, L_F, L_P = 0.30, 0.25, 0.08
HUMAN = HumanArm(SHAPE)
ELBOW_90 = np.array([0, 0, 0, np.pi / 2, 0, 0, 0])
ARM_FORWARD = np.array([np.pi / 2, 0, 0, 0, 0, 0, 0])
#: Robot slave-arm pose with joints away from their limits (palm ≈ 0.65 m ahead).
Q_ENGAGE = np.array([0.0, 0.1, 0.0, -1.8, 0.0, np.pi / 2 - 1.9, np.pi / 2, 0.0, 0.0])
# Generous time budget: the tests check correctness, the benchmark checks speed, and the
# test machine is shared.
SLOW_OK = {"max_solve_time_s": 0.05, "max_evals": 200}


@pytest.fixture(scope="module")
def slave_arm():
    return load_slave_arm("palm_center")


@pytest.fixture
def mounts():
    return quat_normalize(np.random.default_rng(3).normal(size=(3, 4)))


def _imu(q7: np.ndarray, mounts: np.ndarray) -> np.ndarray:
    return HUMAN.imu_readings(HUMAN.link_quats(q7), mounts)


def _mapper(slave_arm, **over) -> ArmMapper:
    params = ArmMapperParams(arm_shape=SHAPE, **{**SLOW_OK, **over})
    return ArmMapper(params, ArmIK(slave_arm, params.ik_params()))


# ---------------------------------------------------------------------------- eq 7
def test_eq7_scales_per_robot_axis_after_the_body_to_base_rotation():
    yaw90 = quat_from_axis_angle([0, 0, 1], np.pi / 2)
    m = MotionMap(MotionParams(rho=(2.0, 1.5, 0.5), q_base_from_body=tuple(yaw90)))
    robot0 = np.array([0.6, 0.0, 0.5])
    m.reindex(np.array([0.1, 0.2, -0.3]), QUAT_IDENTITY, robot0, QUAT_IDENTITY)
    pos, _ = m.target(np.array([0.2, 0.2, -0.3]), QUAT_IDENTITY)  # +0.1 forward
    np.testing.assert_allclose(pos, robot0 + [0.0, 1.5 * 0.1, 0.0], atol=1e-12)  # body x → base y
    pos, _ = m.target(np.array([0.1, 0.2, -0.1]), QUAT_IDENTITY)  # +0.2 up
    np.testing.assert_allclose(pos, robot0 + [0.0, 0.0, 0.5 * 0.2], atol=1e-12)


def test_relative_orientation_turns_about_the_mapped_axis():
    yaw90 = quat_from_axis_angle([0, 0, 1], np.pi / 2)
    m = MotionMap(MotionParams(q_base_from_body=tuple(yaw90)))
    q_h0 = quat_from_axis_angle([1, 2, 3], 0.4)  # arbitrary human pose at engagement
    q_r0 = quat_from_axis_angle([0, 1, 0], -0.7)  # robot hand at engagement
    m.reindex(np.zeros(3), q_h0, np.zeros(3), q_r0)
    _, q = m.target(np.zeros(3), q_h0)
    assert quat_angle_rad(q, q_r0) < 1e-9  # no jump at engagement
    turn = quat_from_axis_angle([1, 0, 0], 0.5)  # the operator turns 0.5 rad about body x
    _, q = m.target(np.zeros(3), quat_multiply(turn, q_h0))
    expected = quat_multiply(quat_from_axis_angle([0, 1, 0], 0.5), q_r0)  # base y = body x
    assert quat_angle_rad(q, expected) < 1e-9


def test_absolute_orientation_copies_the_operator_hand_frame():
    m = MotionMap(MotionParams(orientation="absolute"))
    m.reindex(np.zeros(3), QUAT_IDENTITY, np.zeros(3), quat_from_axis_angle([0, 0, 1], 1.0))
    _, q = m.target(np.zeros(3), QUAT_IDENTITY)  # calibration pose: hand hanging, palm in
    assert quat_angle_rad(q, quat_from_matrix(HAND_FRAME_IN_PALM)) < 1e-9


def test_eq5_to_7_through_the_mapper_matches_hand_computed_positions(slave_arm, mounts):
    rho = (0.2, 0.3, 0.4)
    m = _mapper(slave_arm, rho=rho)
    m.calibrate(_imu(np.zeros(7), mounts))
    m.engage(_imu(ELBOW_90, mounts), q_robot_rad=Q_ENGAGE)  # P_h0 = (L_f + L_p, 0, -L_u)
    robot0, _ = m.ik.fk(Q_ENGAGE)
    r = m.step(_imu(ARM_FORWARD, mounts))  # P_h = (L_u + L_f + L_p, 0, 0)
    delta = np.array([L_U, 0.0, L_U])  # hand-computed P_h − P_h0
    np.testing.assert_allclose(r.target_pos_m, robot0 + np.array(rho) * delta, atol=1e-9)
    assert r.status == "ok" and r.pos_err_m < 1e-3


# ---------------------------------------------------------------------------- eq 8 IK
@pytest.mark.parametrize("cost", ["chordal", "paper"])
def test_objective_gradient_matches_finite_differences(slave_arm, cost):
    ik = ArmIK(slave_arm, IkParams(orientation_cost=cost, w_pos=100.0))
    ik._pos_t[:] = [0.5, 0.1, 0.5]
    ik._R_t[:] = np.eye(3)
    ik._R_tT[:] = np.eye(3)
    ik._q_prev[:] = Q_ENGAGE
    x = Q_ENGAGE + 0.3
    g = np.zeros(9)
    ik._objective(x, g)
    h = 1e-6
    fd = [(ik._objective(x + d, np.empty(0)) - ik._objective(x - d, np.empty(0))) / (2 * h)
          for d in np.eye(9) * h]  # fmt: skip
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7)


def test_ik_tracks_reachable_targets_within_1mm_and_1deg(slave_arm):
    ik = ArmIK(slave_arm, ArmMapperParams(**SLOW_OK).ik_params())
    t = np.arange(150)[:, None] / 100.0
    amp = np.array([0.3, 0.25, 0.3, 0.25, 0.4, 0.3, 0.4, 0.3, 0.12])
    q_path = Q_ENGAGE + amp * np.sin(2 * np.pi * np.linspace(0.2, 0.6, 9) * t)
    q = Q_ENGAGE.copy()
    worst_pos = worst_rot = 0.0
    for q_true in q_path:
        p, R = ik.fk(q_true)
        r = ik.solve(p, quat_from_matrix(R), q)
        q = r.q_rad
        worst_pos, worst_rot = max(worst_pos, r.pos_err_m), max(worst_rot, r.rot_err_rad)
        assert np.all(q >= ik.lower_rad) and np.all(q <= ik.upper_rad)
    assert worst_pos < 1e-3
    assert np.degrees(worst_rot) < 1.0


def test_ik_treats_both_quaternion_signs_alike(slave_arm):
    ik = ArmIK(slave_arm, ArmMapperParams(**SLOW_OK).ik_params())
    p, R = ik.fk(Q_ENGAGE + 0.05)
    quat = quat_from_matrix(R)
    a = ik.solve(p, quat, Q_ENGAGE)
    b = ik.solve(p, -quat, Q_ENGAGE)
    np.testing.assert_allclose(a.q_rad, b.q_rad, atol=1e-9)
    assert a.rot_err_rad < np.radians(1.0)


def test_ik_leaves_the_singular_candle_pose_smoothly(slave_arm):
    # q = 0: joints 1, 3, 5, 7 share the vertical axis (a singular configuration).
    ik = ArmIK(slave_arm, ArmMapperParams(**SLOW_OK).ik_params())
    q = np.zeros(9)
    p0, R0 = ik.fk(q)
    quat0 = quat_from_matrix(R0)
    for k in range(1, 31):
        r = ik.solve(p0 + np.array([0.005, 0.0, -0.004]) * k, quat0, q)
        assert np.max(np.abs(r.q_rad - q)) < 0.25  # no joint flips to escape the singularity
        assert r.pos_err_m < 1e-3 and r.rot_err_rad < np.radians(1.0)
        q = r.q_rad


def test_ik_falls_back_to_the_last_solution_when_nlopt_fails(slave_arm, monkeypatch):
    ik = ArmIK(slave_arm)
    p, R = ik.fk(Q_ENGAGE + 0.05)

    def boom(x0):
        raise RuntimeError("nlopt failure")

    monkeypatch.setattr(ik._opt, "optimize", boom)
    r = ik.solve(p, quat_from_matrix(R), Q_ENGAGE)
    assert r.fallback and ik.fallbacks == 1
    np.testing.assert_array_equal(r.q_rad, Q_ENGAGE)


def test_ik_within_a_tiny_time_budget_still_returns_a_valid_pose(slave_arm):
    ik = ArmIK(slave_arm, IkParams(max_time_s=1e-7, predictor_steps=0))
    p, R = ik.fk(Q_ENGAGE + 0.1)
    r = ik.solve(p, quat_from_matrix(R), Q_ENGAGE)
    assert np.all(np.isfinite(r.q_rad)) and not r.fallback
    assert r.evals <= 3


# ---------------------------------------------------------------------------- clutch
def test_reengaging_after_moving_freely_does_not_move_the_target(slave_arm, mounts):
    m = _mapper(slave_arm)
    m.calibrate(_imu(np.zeros(7), mounts))
    q7 = np.array([0.35, 0.15, 0.0, 1.45, 0.0, 0.0, 0.0])
    m.step(_imu(q7, mounts))
    m.engage(q_robot_rad=Q_ENGAGE)
    for k in range(30):  # move the hand ~10 cm while engaged
        last = m.step(_imu(q7 + k / 29 * np.array([0.2, 0.1, 0, -0.3, 0.4, 0.2, 0]), mounts))
    q7_moved = q7 + np.array([0.2, 0.1, 0, -0.3, 0.4, 0.2, 0])
    m.disengage()
    q_held = m.q_rad.copy()
    far = q7_moved + np.array([-0.4, 0.2, 0.3, 0.5, -0.5, -0.3, 0.1])  # move freely
    held = m.step(_imu(far, mounts))
    assert held.status == "disengaged"
    np.testing.assert_array_equal(held.q_rad, q_held)  # the robot holds
    assert m.engage()
    again = m.step(_imu(far, mounts))
    assert np.linalg.norm(again.target_pos_m - last.target_pos_m) < 1e-3
    assert quat_angle_rad(again.target_quat, last.target_quat) < np.radians(0.5)
    assert np.max(np.abs(again.q_rad - q_held)) < 0.01
    # And then it follows relative motion from the new reference.
    after = m.step(_imu(far + np.array([0.1, 0, 0, 0, 0, 0, 0]), mounts))
    assert np.linalg.norm(after.target_pos_m - again.target_pos_m) > 0.02


def test_engage_before_calibration_is_refused(slave_arm):
    m = _mapper(slave_arm)
    with pytest.raises(ClutchError, match="calibrat"):
        m.engage()
    assert m.step(np.tile(QUAT_IDENTITY, (3, 1))).status == "uncalibrated"


def test_calibration_disengages(slave_arm, mounts):
    m = _mapper(slave_arm)
    m.calibrate(_imu(np.zeros(7), mounts))
    m.engage(_imu(ELBOW_90, mounts), q_robot_rad=Q_ENGAGE)
    assert m.clutch.engaged
    m.calibrate(_imu(np.zeros(7), mounts))
    assert not m.clutch.engaged
    assert m.step(_imu(ELBOW_90, mounts)).status == "disengaged"


# ---------------------------------------------------------------------------- bounds
def test_targets_outside_the_workspace_are_clamped_and_flagged(slave_arm, mounts):
    m = _mapper(slave_arm, rho=(3.0, 3.0, 3.0))
    m.calibrate(_imu(np.zeros(7), mounts))
    m.engage(_imu(ELBOW_90, mounts), q_robot_rad=Q_ENGAGE)
    r = m.step(_imu(ARM_FORWARD, mounts))  # 3 × (0.3, 0, 0.3) beyond reach
    assert r.status in ("clamped", "unreachable")
    assert m.workspace.contains(r.target_pos_m, tol_m=1e-6)
    assert m.counters["clamped"] + m.counters["unreachable"] == 1


def test_workspace_clamp_projects_onto_each_bound():
    ws = Workspace()
    p, clamped = ws.clamp(np.array([2.0, 0.0, 0.36]))
    assert clamped and p == pytest.approx([ws.r_max_m, 0.0, 0.36])
    p, clamped = ws.clamp(np.array([0.05, 0.0, 0.9]))  # inside the base column
    assert clamped and np.hypot(p[0], p[1]) == pytest.approx(ws.column_radius_m)
    p, clamped = ws.clamp(np.array([0.5, 0.1, -0.2]))  # below the table
    assert clamped and p[2] >= ws.z_min_m - 1e-9
    p, clamped = ws.clamp(np.array([0.5, 0.1, 0.5]))
    assert not clamped


def test_unreachable_target_gives_best_effort_and_says_so(slave_arm, mounts):
    far_ws = {"r_max_m": 5.0, "r_min_m": 0.0, "column_radius_m": 0.0, "z_min_m": -5.0}
    m = _mapper(slave_arm, rho=(6.0, 6.0, 6.0), workspace=far_ws)
    m.calibrate(_imu(np.zeros(7), mounts))
    m.engage(_imu(ELBOW_90, mounts), q_robot_rad=Q_ENGAGE)
    for _ in range(5):
        r = m.step(_imu(ARM_FORWARD, mounts))
    assert r.status == "unreachable"
    assert np.all(np.isfinite(r.q_rad))
    assert np.all(r.q_rad >= m.ik.lower_rad) and np.all(r.q_rad <= m.ik.upper_rad)
    # Best effort: the palm got closer to the target than where it started.
    start, _ = m.ik.fk(Q_ENGAGE)
    reached, _ = m.ik.fk(r.q_rad)
    assert np.linalg.norm(reached - r.target_pos_m) < np.linalg.norm(start - r.target_pos_m)


# ---------------------------------------------------------------------------- rejection
@pytest.mark.parametrize(
    "corrupt",
    [
        lambda q: q.__setitem__((1, 2), np.nan),
        lambda q: q.__setitem__((2, 0), np.inf),
        lambda q: q.__setitem__(0, q[0] * 1.2),  # non-unit
        lambda q: q.__setitem__(2, 0.0),  # zero quaternion
    ],
)
def test_invalid_imu_samples_are_rejected_before_the_solver(slave_arm, mounts, corrupt):
    m = _mapper(slave_arm)
    m.calibrate(_imu(np.zeros(7), mounts))
    m.engage(_imu(ELBOW_90, mounts), q_robot_rad=Q_ENGAGE)
    good = m.step(_imu(ELBOW_90, mounts))
    solves = m.counters["solves"]
    bad = _imu(ELBOW_90, mounts)
    corrupt(bad)
    with pytest.raises(ArmInputError):
        m.step(bad)
    assert m.counters["rejected"] == 1
    assert m.counters["solves"] == solves  # never reached the IK
    np.testing.assert_array_equal(m.q_rad, good.q_rad)
    with pytest.raises(ArmInputError, match=r"\(3, 4\)"):
        m.step(np.ones((2, 4)) * 0.5)


def test_ik_rejects_nan_targets(slave_arm):
    ik = ArmIK(slave_arm)
    with pytest.raises(ValueError, match="finite"):
        ik.solve(np.array([np.nan, 0, 0.5]), QUAT_IDENTITY, Q_ENGAGE)
    with pytest.raises(ValueError, match="unit"):
        ik.solve(np.array([0.5, 0, 0.5]), np.array([2.0, 0, 0, 0]), Q_ENGAGE)
