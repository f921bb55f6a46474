"""Human models: rotations, hand keypoint FK and poses, glove calibration, arm eq 5–6."""

from __future__ import annotations

import json

import numpy as np
import pytest

from common.human.arm import (
    HAND_FRAME_IN_PALM,
    HAND_FRAME_IN_PALM_QUAT,
    ArmShape,
    HumanArm,
    ImuCalibration,
    body_yaw_from_forward_raise,
    hand_position_m,
)
from common.human.glove import (
    FIBRE_NAMES,
    GloveCalibration,
    GloveCalibrationError,
    GloveSimulator,
    TwoPoseCalibrator,
    calibrate_two_pose,
    fibre_angles_rad,
    q20_from_fibre_angles,
)
from common.human.hand import (
    FINGER_FLEX_DOFS,
    KEYPOINT_NAMES,
    POSE_NAMES,
    ROBOT_JOINT_CORRESPONDENCE,
    TIP_KEYPOINTS,
    HandModel,
    HandShape,
    default_hand,
)
from common.rotations import (
    QUAT_IDENTITY,
    quat_angle_rad,
    quat_conjugate,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_multiply,
    quat_normalize,
    quat_rotate,
    quat_slerp,
    quat_to_axis_angle,
    quat_to_matrix,
)

RNG = np.random.default_rng(7)
DEG = np.pi / 180


# ---------------------------------------------------------------------------- rotations
def test_rotate_equals_sandwich_product_and_matrix():
    q = quat_normalize(RNG.normal(size=(200, 4)))
    v = RNG.normal(size=(200, 3))
    sandwich = quat_multiply(quat_multiply(q, np.c_[np.zeros(200), v]), quat_conjugate(q))
    np.testing.assert_allclose(quat_rotate(q, v), sandwich[:, 1:], atol=1e-12)
    np.testing.assert_allclose(quat_rotate(q, v), np.einsum("nij,nj->ni", quat_to_matrix(q), v),
                               atol=1e-12)  # fmt: skip


def test_matrix_and_axis_angle_round_trip_including_half_turns():
    q = quat_normalize(RNG.normal(size=(200, 4)))
    q[0] = [0.0, 1.0, 0.0, 0.0]  # 180° about x: the trace-based formula alone fails here
    assert np.max(quat_angle_rad(quat_from_matrix(quat_to_matrix(q)), q)) < 1e-6
    axis, angle = quat_to_axis_angle(q)
    assert np.max(quat_angle_rad(quat_from_axis_angle(axis, angle), q)) < 1e-6


def test_angle_ignores_double_cover_and_slerp_halves_it():
    q0 = quat_from_axis_angle([0, 0, 1], 0.2)
    q1 = quat_from_axis_angle([0, 0, 1], 1.0)
    assert quat_angle_rad(q0, -q0) == pytest.approx(0.0, abs=1e-7)
    assert quat_angle_rad(q0, q1) == pytest.approx(0.8)
    assert quat_angle_rad(quat_slerp(q0, -q1, 0.5), quat_from_axis_angle([0, 0, 1], 0.6)) < 1e-7


# ---------------------------------------------------------------------------- hand
def test_keypoint_order_is_mano_mediapipe():
    assert len(KEYPOINT_NAMES) == 21
    assert KEYPOINT_NAMES[0] == "wrist"
    assert [KEYPOINT_NAMES[TIP_KEYPOINTS[f]] for f in TIP_KEYPOINTS] == [
        "thumb_tip", "index_tip", "middle_tip", "ring_tip", "little_tip"]  # fmt: skip
    assert TIP_KEYPOINTS["little"] == 20


def test_open_hand_is_flat_and_fingers_point_along_x():
    kp = default_hand().keypoints_m(np.zeros(20))
    assert kp.shape == (21, 3)
    np.testing.assert_allclose(kp[:, 2], 0.0, atol=1e-12)
    assert kp[12, 0] > 0.17 and abs(kp[9, 1]) < 1e-12  # middle finger on +x
    assert kp[4, 1] > kp[8, 1] > kp[12, 1] > kp[16, 1] > kp[20, 1]  # thumb on +y (radial)


def test_flexion_curls_fingers_toward_the_palm():
    hand = default_hand()
    q = np.zeros(20)
    q[list(FINGER_FLEX_DOFS["index"])] = 0.5
    kp = hand.keypoints_m(q)
    assert kp[8, 2] < -0.03  # palm faces -z
    np.testing.assert_allclose(kp[12], hand.keypoints_m(np.zeros(20))[12])  # middle untouched


def test_bone_lengths_preserved_for_random_poses_batched():
    shape = HandShape().scaled(0.9)
    hand = HandModel(shape)
    q = RNG.uniform(hand.lower_rad, hand.upper_rad, size=(64, 20))
    kp = hand.keypoints_m(q)
    np.testing.assert_allclose(kp[5], hand.keypoints_m(q[5]), atol=1e-15)
    for f in range(5):
        chain = kp[:, 1 + 4 * f : 5 + 4 * f]
        lengths = np.linalg.norm(np.diff(chain, axis=1), axis=-1)
        np.testing.assert_allclose(lengths, np.broadcast_to(shape.bone_len_m[f], (64, 3)),
                                   atol=1e-12)  # fmt: skip


@pytest.mark.parametrize("finger", ["index", "middle", "ring", "little"])
def test_pinch_pose_brings_thumb_tip_to_finger_tip(finger):
    hand = default_hand()
    q = hand.pose(f"pinch_{finger}")
    kp = hand.keypoints_m(q)
    assert np.linalg.norm(kp[4] - kp[TIP_KEYPOINTS[finger]]) <= 0.003
    assert np.all(q >= hand.lower_rad - 1e-12) and np.all(q <= hand.upper_rad + 1e-12)
    others = [f for f in ("index", "middle", "ring", "little") if f != finger]
    assert all(np.linalg.norm(kp[4] - kp[TIP_KEYPOINTS[f]]) > 0.03 for f in others)


def test_pinch_poses_follow_the_operator_bone_lengths():
    small = HandModel(HandShape().scaled(0.8))
    kp = small.keypoints_m(small.pose("pinch_little"))
    assert np.linalg.norm(kp[4] - kp[20]) <= 0.003


def test_tripod_lateral_power_and_fist_poses():
    hand = default_hand()
    kp = hand.keypoints_m(hand.pose("tripod"))
    assert np.linalg.norm(kp[4] - 0.5 * (kp[8] + kp[12])) <= 0.003
    kp = hand.keypoints_m(hand.pose("lateral"))
    assert np.linalg.norm(kp[4] - 0.5 * (kp[6] + kp[7])) < 0.015  # thumb on the index side
    for d_m in (0.03, 0.06):
        kp = hand.keypoints_m(hand.power_grasp(d_m))
        axis_x, axis_z = hand.shape.base_pos_m[2][0] - 0.005, -(d_m / 2 + 0.012)
        r = np.hypot(kp[[8, 12, 16], 0] - axis_x, kp[[8, 12, 16], 2] - axis_z)
        np.testing.assert_allclose(r, d_m / 2 + 0.009, atol=0.006)
    kp = hand.keypoints_m(hand.pose("fist"))
    assert np.all(kp[[8, 12, 16, 20], 0] < kp[[5, 9, 13, 17], 0])  # tips curled back
    assert set(POSE_NAMES) >= {"open", "pinch_index", "tripod", "lateral", "fist"}
    with pytest.raises(KeyError, match="valid"):
        hand.pose("wave")


def test_joint_correspondences_point_at_matching_dofs():
    from common.human.hand import DOF_NAMES

    for robot_joint, i in ROBOT_JOINT_CORRESPONDENCE.items():
        if not robot_joint.startswith("thumb"):
            assert DOF_NAMES[i] == robot_joint
    assert FINGER_FLEX_DOFS["ring"] == (13, 14, 15)


def test_hand_shape_round_trips_through_json():
    shape = HandShape().scaled(1.1)
    assert HandShape.from_dict(json.loads(json.dumps(shape.to_dict()))) == shape
    with pytest.raises(ValueError, match="positive"):
        HandShape(bone_len_m=((0.0, 0.03, 0.02),) * 5)


# ---------------------------------------------------------------------------- glove
def _calibrated(seed: int) -> tuple[GloveSimulator, GloveCalibration]:
    hand = default_hand()
    sim = GloveSimulator(seed=seed)
    flat = sim.read(np.tile(hand.pose("flat"), (30, 1)))
    fist = sim.read(np.tile(hand.pose("fist"), (30, 1)))
    return sim, calibrate_two_pose(flat, fist)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_glove_calibration_recovers_known_angles(seed):
    hand = default_hand()
    sim, calib = _calibrated(seed)
    q = RNG.uniform(hand.lower_rad, hand.upper_rad, size=(300, 20))
    q[:, 8] = 0.0  # middle abduction is the reference the fibres cannot see
    q_hat = calib.q20(sim.read(q))
    err_deg = np.abs(q_hat - q) / DEG
    assert np.max(err_deg) < 3.0  # noise 2 units ≈ 0.15°, nonlinearity ≤ ~1.5°
    assert np.mean(err_deg) < 1.0
    for name in POSE_NAMES:
        q_pose = hand.pose(name)
        q_pose[8] = 0.0
        assert np.max(np.abs(calib.q20(sim.read(q_pose)) - q_pose)) < 3 * DEG


def test_uncalibrated_readings_are_far_from_the_angles():
    # The test above would pass trivially if the simulator's gains were all 1: check not.
    sim = GloveSimulator(seed=0)
    q = default_hand().pose("fist")
    assert np.max(np.abs(q20_from_fibre_angles(sim.read(q)) - q)) > 100.0


def test_abduction_fibres_see_neighbour_differences_with_middle_reference():
    q = np.zeros(20)
    q[[4, 8, 12, 16]] = [0.2, 0.05, -0.1, -0.3]
    a = fibre_angles_rad(q)
    np.testing.assert_allclose(a[16:], [0.15, 0.15, 0.2])
    back = q20_from_fibre_angles(a)
    np.testing.assert_allclose(back[[4, 8, 12, 16]], [0.15, 0.0, -0.15, -0.35])


def test_glove_calibration_serialises_and_names_dead_fibres():
    sim, calib = _calibrated(4)
    again = GloveCalibration.from_dict(json.loads(json.dumps(calib.to_dict())))
    r = sim.read(default_hand().pose("tripod"))
    np.testing.assert_allclose(again.q20(r), calib.q20(r))
    hand = default_hand()
    flat, fist = sim.read(hand.pose("flat")), sim.read(hand.pose("fist"))
    fist[FIBRE_NAMES.index("ring_pip")] = flat[FIBRE_NAMES.index("ring_pip")]
    with pytest.raises(GloveCalibrationError, match="ring_pip"):
        calibrate_two_pose(flat, fist)


def test_two_pose_calibrator_averages_the_newest_readings_of_each_pose():
    hand = default_hand()
    sim = GloveSimulator(seed=5)
    cal = TwoPoseCalibrator(window=20)
    with pytest.raises(GloveCalibrationError, match="no glove reading"):
        cal.record("flat")
    with pytest.raises(GloveCalibrationError, match="pose='flat'"):
        cal.record("thumbs_up")
    for r in sim.read(np.tile(hand.pose("fist"), (50, 1))):  # older: must fall out
        cal.add(r)
    flat = sim.read(np.tile(hand.pose("flat"), (20, 1)))
    for r in flat:
        cal.add(r)
    assert cal.record("flat") is None and cal.missing() == ("fist",)
    fist = sim.read(np.tile(hand.pose("fist"), (20, 1)))
    for r in fist:
        cal.add(r)
    got = cal.record("fist")
    want = calibrate_two_pose(flat, fist)
    np.testing.assert_allclose(got.gain, want.gain)
    np.testing.assert_allclose(got.offset, want.offset)
    assert cal.missing() == ("flat", "fist")  # starts over for the next calibration


def test_two_pose_calibrator_discards_both_poses_after_a_dead_fibre():
    hand = default_hand()
    sim = GloveSimulator(seed=6)
    cal = TwoPoseCalibrator(window=1)
    cal.add(flat := sim.read(hand.pose("flat")))
    cal.record("flat")
    dead = sim.read(hand.pose("fist"))
    dead[FIBRE_NAMES.index("index_mcp")] = flat[FIBRE_NAMES.index("index_mcp")]
    cal.add(dead)
    with pytest.raises(GloveCalibrationError, match="index_mcp"):
        cal.record("fist")
    assert cal.missing() == ("flat", "fist")  # repeat from the start, not half-recorded


# ---------------------------------------------------------------------------- arm
SHAPE = ArmShape(upper_arm_m=0.31, forearm_m=0.27, hand_m=0.09)
L_U, L_F, L_P = 0.31, 0.27, 0.09
ROT_NEG_Y_90 = quat_from_axis_angle([0, -1, 0], np.pi / 2)  # swing a hanging link forward


@pytest.mark.parametrize(
    ("link_quats", "expected_m"),
    [
        ([QUAT_IDENTITY] * 3, [0, 0, -(L_U + L_F + L_P)]),
        ([QUAT_IDENTITY, ROT_NEG_Y_90, ROT_NEG_Y_90], [L_F + L_P, 0, -L_U]),  # elbow 90°
        ([ROT_NEG_Y_90] * 3, [L_U + L_F + L_P, 0, 0]),  # arm raised forward
        ([ROT_NEG_Y_90, ROT_NEG_Y_90, QUAT_IDENTITY], [L_U + L_F, 0, -L_P]),  # hand hangs
    ],
)
def test_eq5_hand_position_for_hand_computed_link_quats(link_quats, expected_m):
    p = hand_position_m(np.array(link_quats), SHAPE, shoulder_pos_m=np.array([0.1, -0.2, 1.4]))
    np.testing.assert_allclose(p, np.array(expected_m) + [0.1, -0.2, 1.4], atol=1e-12)


def test_arm_fk_elbow_90_and_raised_forward():
    arm = HumanArm(SHAPE)
    np.testing.assert_allclose(arm.hand_position_m(np.r_[0, 0, 0, np.pi / 2, 0, 0, 0]),
                               [L_F + L_P, 0, -L_U], atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(arm.hand_position_m(np.r_[np.pi / 2, 0, 0, 0, 0, 0, 0]),
                               [L_U + L_F + L_P, 0, 0], atol=1e-12)  # fmt: skip
    # Abduction raises the right arm to the operator's right (-y).
    np.testing.assert_allclose(arm.hand_position_m(np.r_[0, np.pi / 2, 0, 0, 0, 0, 0]),
                               [0, -(L_U + L_F + L_P), 0], atol=1e-12)  # fmt: skip


def test_imu_calibration_removes_mounting_and_heading():
    arm = HumanArm(SHAPE)
    mounts = quat_normalize(RNG.normal(size=(3, 4)))
    yaw = 0.7
    q_wb = quat_from_axis_angle([0, 0, 1], yaw)
    calib_readings = arm.imu_readings(arm.link_quats(np.zeros(7)), mounts, q_wb)
    calib = ImuCalibration.from_calibration_pose(calib_readings, quat_conjugate(q_wb))
    for q7 in RNG.uniform(-1.0, 1.0, size=(20, 7)):
        links = calib.link_quats(arm.imu_readings(arm.link_quats(q7), mounts, q_wb))
        assert np.max(quat_angle_rad(links, arm.link_quats(q7))) < 1e-7
        np.testing.assert_allclose(hand_position_m(links, SHAPE), arm.hand_position_m(q7),
                                   atol=1e-9)  # fmt: skip
    again = ImuCalibration.from_dict(json.loads(json.dumps(calib.to_dict())))
    np.testing.assert_allclose(again.mount_quats, calib.mount_quats)


def test_heading_from_a_forward_raise():
    arm = HumanArm(SHAPE)
    mounts = quat_normalize(RNG.normal(size=(3, 4)))
    q_wb = quat_from_axis_angle([0, 0, 1], -2.1)
    r0 = arm.imu_readings(arm.link_quats(np.zeros(7)), mounts, q_wb)[0]
    r1 = arm.imu_readings(arm.link_quats(np.r_[np.pi / 2, 0, 0, 0, 0, 0, 0]), mounts, q_wb)[0]
    assert body_yaw_from_forward_raise(r0, r1) == pytest.approx(-2.1, abs=1e-9)


def test_hand_frame_in_palm_matches_calibration_pose():
    # Calibration pose: fingers point down, thumb forward, palm (-z_hand) toward the body (+y).
    np.testing.assert_allclose(HAND_FRAME_IN_PALM @ [1, 0, 0], [0, 0, -1])
    np.testing.assert_allclose(HAND_FRAME_IN_PALM @ [0, 1, 0], [1, 0, 0])
    np.testing.assert_allclose(HAND_FRAME_IN_PALM @ [0, 0, -1], [0, 1, 0])
    np.testing.assert_allclose(quat_to_matrix(HAND_FRAME_IN_PALM_QUAT), HAND_FRAME_IN_PALM,
                               atol=1e-12)  # fmt: skip


def test_calibration_rejects_nan_readings():
    from common.rotations import QuaternionError

    bad = np.tile(QUAT_IDENTITY, (3, 1))
    bad[1, 2] = np.nan
    with pytest.raises(QuaternionError, match="NaN"):
        ImuCalibration.from_calibration_pose(bad)
