"""Robot models: counts, names, one source of truth (Pinocchio == MuJoCo), iiwa kinematics,
DIP coupling in simulation, thumb opposition, fingertip force sensing, URDF export."""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from common import models
from common.models import casia_hand, iiwa14, robot
from common.models.check import fk_agreement
from common.models.opposition import pinch_configuration, thumb_to_curled_finger
from common.models.sensing import HandContactSensor, fingertip_forces_world_n, hand_self_contacts

REPO = Path(__file__).resolve().parents[2]


def _contract_hand_joints() -> list[str]:
    text = (REPO / "docs" / "contracts.md").read_text()
    block = text.split("Hand (25), in this order:")[1].split("```")[1]
    return re.findall(r"[a-z_]+(?=,)", block)


def test_joint_and_actuator_counts():
    assert len(models.HAND_JOINT_NAMES) == 25
    assert len(models.HAND_ACTUATOR_NAMES) == 21
    assert len(models.ARM_JOINT_NAMES) == 7
    m = models.load_robot_mujoco()
    assert (m.njnt, m.nu, m.neq) == (32, 28, 4)
    h = models.load_hand_mujoco()
    assert (h.njnt, h.nu) == (25, 21)
    assert models.load_robot_pinocchio().nq == 32
    assert models.load_hand_pinocchio().nq == 25


def test_joint_order_matches_contracts():
    assert list(models.HAND_JOINT_NAMES) == _contract_hand_joints()
    assert list(models.ARM_JOINT_NAMES) == [f"iiwa_joint_{i}" for i in range(1, 8)]
    assert models.SLAVE_ARM_JOINT_NAMES == models.ARM_JOINT_NAMES + ("wrist_pitch", "wrist_yaw")
    assert models.HAND_JOINT_NAMES[2:] == models.HAND_MAPPER_JOINT_NAMES
    assert set(models.HAND_JOINT_NAMES) - set(models.HAND_ACTUATOR_NAMES) == {
        "index_dip", "middle_dip", "ring_dip", "little_dip"}


def test_every_named_site_is_a_frame_in_both_loaders():
    pm = models.load_robot_pinocchio()
    mm = models.load_robot_mujoco()
    for s in models.ROBOT_SITE_NAMES:
        assert pm.existFrame(s), s
        assert mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, s) >= 0, s
    hm = models.load_hand_pinocchio()
    for s in models.HAND_SITE_NAMES:
        assert hm.existFrame(s), s


def test_committed_model_files_match_the_generators():
    assert robot.assets_are_current(), "run `python -m common.models.cli generate`"


def test_kinematic_files_have_no_root_pose_and_no_include():
    for path in (robot.ROBOT_MJCF, robot.HAND_MJCF):
        text = path.read_text()
        assert "<include" not in text
        root = re.search(r"<worldbody>\s*<body ([^>]*)>", text).group(1)
        assert "pos=" not in root and "quat=" not in root, root


def test_pinocchio_and_mujoco_forward_kinematics_agree():
    fk = fk_agreement(n_configs=200, seed=1)
    assert fk.pos_err_m <= 1e-9
    assert fk.rot_err <= 1e-9
    fk_hand = fk_agreement(n_configs=200, seed=2, hand_only=True)
    assert fk_hand.pos_err_m <= 1e-9 and fk_hand.rot_err <= 1e-9


def _flange_pose(q_arm_rad) -> pin.SE3:
    pm = models.load_robot_pinocchio()
    pd = pm.createData()
    q = np.zeros(pm.nq)
    q[models.pin_q_index(pm, models.ARM_JOINT_NAMES)] = q_arm_rad
    pin.framesForwardKinematics(pm, pd, q)
    return pd.oMf[pm.getFrameId("iiwa_flange")]


def test_iiwa_flange_is_1306_mm_above_base_at_zero():
    T = _flange_pose(np.zeros(7))
    np.testing.assert_allclose(T.translation, [0.0, 0.0, 1.306], atol=1e-12)
    np.testing.assert_allclose(T.rotation, np.eye(3), atol=1e-12)
    assert abs(iiwa14.FLANGE_HEIGHT_AT_ZERO_M - 1.306) < 1e-12


@pytest.mark.parametrize(("q_arm", "flange_m"), [
    # A2 = +90 deg tips everything above the shoulder (z = 0.36) forward along +x.
    ((0, math.pi / 2, 0, 0, 0, 0, 0), (0.2045 + 0.2155 + 0.1845 + 0.2155 + 0.081 + 0.045, 0,
                                       0.36)),
    # A4 = +90 deg (axis -y) folds the forearm back along -x at the elbow (z = 0.78).
    ((0, 0, 0, math.pi / 2, 0, 0, 0), (-(0.1845 + 0.2155 + 0.081 + 0.045), 0, 0.78)),
    # A1 = +90 deg then A2 = +90 deg: the arm lies along +y.
    ((math.pi / 2, math.pi / 2, 0, 0, 0, 0, 0), (0, 0.946, 0.36)),
    # A6 = -90 deg (axis +y) turns the last 0.126 m toward -x at z = 1.18.
    ((0, 0, 0, 0, 0, -math.pi / 2, 0), (-0.126, 0, 1.18)),
])
def test_iiwa_flange_at_hand_computed_configurations(q_arm, flange_m):
    np.testing.assert_allclose(_flange_pose(np.array(q_arm)).translation, flange_m, atol=1e-9)


def test_hand_base_is_the_flange_with_fingers_along_flange_z():
    pm = models.load_robot_pinocchio()
    pd = pm.createData()
    pin.framesForwardKinematics(pm, pd, np.zeros(pm.nq))
    flange = pd.oMf[pm.getFrameId("iiwa_flange")]
    base = pd.oMf[pm.getFrameId("hand_base")]
    np.testing.assert_allclose(base.translation, flange.translation, atol=1e-12)
    # hand x (toward the fingers) = flange z; palm normal (-hand z) = flange +x
    np.testing.assert_allclose(base.rotation[:, 0], flange.rotation[:, 2], atol=1e-12)
    np.testing.assert_allclose(-base.rotation[:, 2], flange.rotation[:, 0], atol=1e-12)


def test_limits_and_velocity_limits_come_from_the_datasheet():
    lo, hi = models.joint_limits_rad(models.ARM_JOINT_NAMES)
    np.testing.assert_allclose(np.degrees(hi), [170, 120, 170, 120, 170, 120, 175])
    np.testing.assert_allclose(lo, -hi)
    v = models.velocity_limits_rad_s(models.ARM_JOINT_NAMES)
    np.testing.assert_allclose(np.degrees(v), [85, 85, 100, 75, 130, 135, 135])
    m = models.load_robot_mujoco()
    qi = models.mj_qpos_index(m)
    jlo, jhi = models.joint_limits_rad()
    for k, n in enumerate(models.ROBOT_JOINT_NAMES):
        np.testing.assert_allclose(m.joint(n).range, [jlo[k], jhi[k]])
        assert m.jnt_qposadr[m.joint(n).id] == qi[k]
    with pytest.raises(KeyError, match="valid joints"):
        models.joint_limits_rad(["no_such_joint"])


def test_hand_is_about_one_and_a_half_human_size():
    mh = models.load_hand_mujoco()
    d = mujoco.MjData(mh)
    mujoco.mj_forward(mh, d)
    L = sum(casia_hand.FINGER_LENGTHS_M["middle"])
    assert 0.13 <= L <= 0.15
    # palm width across the index..little knuckles including finger radii
    y = [d.body(f"{f}_base").xpos[1] for f in casia_hand.FINGERS]
    assert 0.11 <= (max(y) - min(y)) + 0.024 <= 0.14
    hand_mass = mh.body_subtreemass[mh.body("hand_mount").id]
    assert 0.8 <= hand_mass <= 2.5


def test_dip_follows_pip_in_simulation():
    m = models.load_hand_mujoco()
    d = mujoco.MjData(m)
    act = models.mj_actuator_index(m, models.HAND_ACTUATOR_NAMES)
    pip_cmd = {"index": 1.2, "middle": 0.8, "ring": 0.4, "little": 1.5}
    ctrl = dict.fromkeys(models.HAND_ACTUATOR_NAMES, 0.0)
    for f, v in pip_cmd.items():
        ctrl[f"{f}_pip"] = v
        ctrl[f"{f}_mcp_flex"] = 0.3
    d.ctrl[act] = [ctrl[n] for n in models.HAND_ACTUATOR_NAMES]
    for _ in range(int(1.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    for f, v in pip_cmd.items():
        pip = d.joint(f"{f}_pip").qpos[0]
        dip = d.joint(f"{f}_dip").qpos[0]
        assert pip == pytest.approx(v, abs=0.02)
        assert dip == pytest.approx(models.DIP_PIP_COUPLING * pip, abs=2e-3)


def test_hand_servos_reach_their_targets():
    m = models.load_hand_mujoco()
    d = mujoco.MjData(m)
    act = models.mj_actuator_index(m, models.HAND_ACTUATOR_NAMES)
    lo, hi = models.joint_limits_rad(models.HAND_ACTUATOR_NAMES)
    target = lo + 0.3 * (hi - lo)
    # fingers side by side (abduction 0) so neighbours do not touch
    target[[models.HAND_ACTUATOR_NAMES.index(f"{f}_mcp_abd") for f in casia_hand.FINGERS]] = 0
    d.ctrl[act] = target
    for _ in range(int(1.5 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    q = d.qpos[models.mj_qpos_index(m, models.HAND_ACTUATOR_NAMES)]
    assert hand_self_contacts(m, d) == 0  # nothing in the way: gravity-compensated servos
    assert np.abs(q - target).max() < 0.01


def test_arm_tracks_a_sinusoid_at_half_speed():
    m = models.load_robot_mujoco()
    d = mujoco.MjData(m)
    arm_q = models.mj_qpos_index(m, models.ARM_JOINT_NAMES)
    act = models.mj_actuator_index(m, models.ARM_ACTUATOR_NAMES)
    hand_act = models.mj_actuator_index(m, models.HAND_ACTUATOR_NAMES)
    d.ctrl[hand_act] = 0.0
    q0 = np.array([0.0, 0.6, 0.0, -1.6, 0.0, 0.9, 0.0])
    d.qpos[arm_q] = q0
    d.ctrl[act] = q0
    amp = 0.3
    w = 0.5 * models.velocity_limits_rad_s(models.ARM_JOINT_NAMES) / amp
    dt = m.opt.timestep
    err = 0.0
    for k in range(int(2.5 / dt)):
        d.ctrl[act] = q0 + amp * np.sin(w * k * dt)
        mujoco.mj_step(m, d)
        if k * dt > 0.5:
            err = max(err, np.abs(d.qpos[arm_q] - (q0 + amp * np.sin(w * (k + 1) * dt))).max())
    assert err < 0.02
    d.ctrl[act] = q0
    for _ in range(int(1.0 / dt)):
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos[arm_q] - q0).max() < 1e-4


@pytest.mark.parametrize("finger", casia_hand.FINGERS)
def test_thumb_reaches_each_fingertip(finger):
    r = pinch_configuration(finger)
    assert r.distance_m < 0.005
    lo, hi = models.joint_limits_rad(models.HAND_JOINT_NAMES)
    assert np.all(r.q_rad >= lo - 1e-12) and np.all(r.q_rad <= hi + 1e-12)
    np.testing.assert_allclose(models.coupled_q(r.q_rad), r.q_rad)
    # the two pads face each other (a pad-to-pad pinch, not a pad touching a knuckle)
    pm = models.load_hand_pinocchio()
    pd = pm.createData()
    q = np.zeros(pm.nq)
    q[models.pin_q_index(pm, models.HAND_JOINT_NAMES)] = r.q_rad
    pin.framesForwardKinematics(pm, pd, q)
    z_t = pd.oMf[pm.getFrameId("thumb_tip")].rotation[:, 2]
    z_f = pd.oMf[pm.getFrameId(f"{finger}_tip")].rotation[:, 2]
    assert -z_t @ z_f > math.cos(math.radians(20))


@pytest.mark.parametrize("finger", ("index", "middle", "ring"))
def test_thumb_reaches_a_curled_finger(finger):
    assert thumb_to_curled_finger(finger).distance_m < 0.005


def _hand_over_box_model(finger: str = "index") -> tuple[mujoco.MjModel, np.ndarray]:
    """The hand (palm down, fingers +x) with a fixed box 2 mm under one fingertip pad."""
    probe = models.load_hand_mujoco()
    d = mujoco.MjData(probe)
    mujoco.mj_forward(probe, d)
    tip = d.site(f"{finger}_tip").xpos.copy()
    xml = robot.HAND_MJCF.read_text().replace(
        "</worldbody>",
        f'<geom name="press_box" type="box" size="0.02 0.008 0.02" '
        f'pos="{tip[0]} {tip[1]} {tip[2] - 0.002 - 0.02}"/></worldbody>')
    return mujoco.MjModel.from_xml_string(xml), tip


def test_fingertip_force_points_up_when_pressing_down_on_a_box():
    m, _ = _hand_over_box_model("index")
    d = mujoco.MjData(m)
    act = models.mj_actuator_index(m, ["index_mcp_flex"])
    d.ctrl[act] = 0.4  # curls the finger toward the palm side (-z): into the box
    for _ in range(int(0.5 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    f = fingertip_forces_world_n(m, d)
    assert f.shape == (5, 3)
    index = casia_hand.DIGITS.index("index")
    assert f[index, 2] > 0.5  # the box pushes the fingertip up
    assert abs(f[index, 2]) > 3 * np.abs(f[index, :2]).max()
    others = np.delete(f, index, axis=0)
    np.testing.assert_allclose(others, 0.0, atol=1e-9)
    # the pressing torque balances the contact: |F| * lever ~ servo torque (a few N m at most)
    assert np.linalg.norm(f[index]) < 30.0


def test_fingertip_forces_are_zero_without_contact():
    m = models.load_hand_mujoco()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    sensor = HandContactSensor(m)
    np.testing.assert_array_equal(sensor.fingertip_forces_world_n(d), np.zeros((5, 3)))


def test_self_collision_between_neighbouring_fingers_is_detected():
    m = models.load_hand_mujoco()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert hand_self_contacts(m, d) == 0  # open hand: nothing touches
    # index swung toward the middle, middle swung toward the index: the proximals cross
    d.qpos[models.mj_qpos_index(m, ["index_mcp_abd", "middle_mcp_abd"])] = [-0.2, 0.3]
    mujoco.mj_forward(m, d)
    assert hand_self_contacts(m, d) > 0
    # thumb folded across the palm onto curled fingers also touches
    d.qpos[:] = 0.0
    from common.models.poses import hand_pose

    d.qpos[models.mj_qpos_index(m, models.HAND_JOINT_NAMES)] = hand_pose("fist")
    mujoco.mj_forward(m, d)
    assert hand_self_contacts(m, d) > 0


def test_hand_urdf_gives_the_same_fingertip_kinematics(tmp_path):
    path = models.export_hand_urdf(tmp_path / "casia_hand.urdf")
    urdf = pin.buildModelFromUrdf(str(path))
    mjcf = models.load_hand_pinocchio()
    assert urdf.nq == 25
    du, dm = urdf.createData(), mjcf.createData()
    iu = models.pin_q_index(urdf, models.HAND_JOINT_NAMES)
    im = models.pin_q_index(mjcf, models.HAND_JOINT_NAMES)
    lo, hi = models.joint_limits_rad(models.HAND_JOINT_NAMES)
    np.testing.assert_allclose(urdf.lowerPositionLimit[iu], lo)
    np.testing.assert_allclose(urdf.upperPositionLimit[iu], hi)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(lo, hi)
        qu, qm = np.zeros(25), np.zeros(25)
        qu[iu], qm[im] = q, q
        pin.framesForwardKinematics(urdf, du, qu)
        pin.framesForwardKinematics(mjcf, dm, qm)
        for s in models.HAND_SITE_NAMES:
            Tu = du.oMf[urdf.getFrameId(s, pin.FrameType.BODY)]
            Tm = dm.oMf[mjcf.getFrameId(s)]
            np.testing.assert_allclose(Tu.translation, Tm.translation, atol=1e-9)
            np.testing.assert_allclose(Tu.rotation, Tm.rotation, atol=1e-9)
    assert "<mimic joint=\"index_pip\"" in path.read_text()


def test_index_maps_reject_unknown_names_with_the_valid_ones():
    pm = models.load_robot_pinocchio()
    with pytest.raises(KeyError, match="iiwa_joint_1"):
        models.pin_q_index(pm, ["nope"])
    mm = models.load_robot_mujoco()
    with pytest.raises(KeyError, match="iiwa_joint_1"):
        models.mj_qpos_index(mm, ["nope"])


def test_power_grasp_holds_a_cylinder_when_its_support_drops_away():
    """Collision geometry fit for grasping: fingers and thumb wrap a 0.25 kg, 0.06 m cylinder
    lying across the palm; the pedestal under it then moves away and the hand holds it."""
    from common.models.poses import hand_pose

    r, x = 0.03, 0.16
    z = -0.021 - 0.003 - r  # just under the palm surface
    xml = robot.HAND_MJCF.read_text().replace("</worldbody>", f"""
      <body name="pedestal" mocap="true" pos="{x} 0 {z - r - 0.01}">
        <geom type="box" size="0.008 0.03 0.01"/></body>
      <body name="bar" pos="{x} 0 {z}"><freejoint/>
        <geom name="bar_geom" type="cylinder" size="{r} 0.09" quat="0.7071068 0.7071068 0 0"
              mass="0.25" condim="4"/></body></worldbody>""")
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    act = models.mj_actuator_index(m, models.HAND_ACTUATOR_NAMES)
    q = hand_pose("power")
    target = np.array([q[models.HAND_JOINT_NAMES.index(n)] for n in models.HAND_ACTUATOR_NAMES])
    n = int(1.0 / m.opt.timestep)
    for k in range(n):  # close over 0.5 s
        d.ctrl[act] = target * min(1.0, 2.0 * k / n)
        mujoco.mj_step(m, d)
    z_closed = d.body("bar").xpos[2]
    for _ in range(n):  # pedestal drops 0.1 m in 1 s, then 1 s more
        d.mocap_pos[0, 2] -= 0.1 / n
        mujoco.mj_step(m, d)
    for _ in range(n):
        mujoco.mj_step(m, d)
    assert z_closed - d.body("bar").xpos[2] < 0.03
    forces = fingertip_forces_world_n(m, d)
    assert np.linalg.norm(forces, axis=1).max() > 1.0  # held by the fingertips (and palm)


def test_hand_urdf_without_wrist_matches_the_palm_relative_kinematics(tmp_path):
    urdf = pin.buildModelFromUrdf(str(models.export_hand_urdf(tmp_path / "f.urdf",
                                                              include_wrist=False)))
    mjcf = models.load_hand_pinocchio()
    names = models.HAND_MAPPER_JOINT_NAMES
    assert urdf.nq == 23
    du, dm = urdf.createData(), mjcf.createData()
    iu, im = models.pin_q_index(urdf, names), models.pin_q_index(mjcf, names)
    lo, hi = models.joint_limits_rad(names)
    rng = np.random.default_rng(4)
    palm = mjcf.getFrameId("palm", pin.FrameType.BODY)
    for _ in range(20):
        q = rng.uniform(lo, hi)
        qu, qm = np.zeros(urdf.nq), np.zeros(mjcf.nq)
        qu[iu], qm[im] = q, q
        pin.framesForwardKinematics(urdf, du, qu)
        pin.framesForwardKinematics(mjcf, dm, qm)
        for s in models.TIP_SITE_NAMES:
            rel = dm.oMf[palm].actInv(dm.oMf[mjcf.getFrameId(s)])
            Tu = du.oMf[urdf.getFrameId(s, pin.FrameType.BODY)]
            np.testing.assert_allclose(Tu.translation, rel.translation, atol=1e-9)
            np.testing.assert_allclose(Tu.rotation, rel.rotation, atol=1e-9)


def test_joint_signs_follow_the_human_hand_conventions():
    """Positive abduction moves every fingertip toward the thumb (+y), positive flexion toward
    the palm (-z), like common.human.hand; positive wrist pitch flexes toward the palm."""
    pm = models.load_hand_pinocchio()
    pd = pm.createData()
    idx = models.pin_q_index(pm, models.HAND_JOINT_NAMES)

    def tip(site: str, **q_named) -> np.ndarray:
        q = np.zeros(len(models.HAND_JOINT_NAMES))
        for n, v in q_named.items():
            q[models.HAND_JOINT_NAMES.index(n)] = v
        qp = np.zeros(pm.nq)
        qp[idx] = q
        pin.framesForwardKinematics(pm, pd, qp)
        return pd.oMf[pm.getFrameId(site)].translation.copy()

    for f in casia_hand.FINGERS:
        rest = tip(f"{f}_tip")
        assert tip(f"{f}_tip", **{f"{f}_mcp_abd": 0.15})[1] > rest[1] + 0.01, f
        assert tip(f"{f}_tip", **{f"{f}_mcp_flex": 0.5})[2] < rest[2] - 0.03, f
    rest = tip("middle_tip")
    assert tip("middle_tip", wrist_pitch=0.5)[2] < rest[2] - 0.05
    assert tip("middle_tip", wrist_yaw=0.3)[1] > rest[1] + 0.03
    # opposition swings the thumb tip in front of the palm (-z)
    assert tip("thumb_tip", thumb_cmc_rot=1.2)[2] < tip("thumb_tip")[2] - 0.05


def test_cli_check_json_prints_one_object_with_the_counts(capsys):
    import json

    from common.models.cli import main

    assert main(["check", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["hand_joints"], out["hand_actuators"], out["arm_joints"]) == (25, 21, 7)
    assert out["fk_max_err_m"] <= 1e-9
    assert out["fk_configs"] >= 200
    assert main(["check"]) == 0
    text = capsys.readouterr().out
    assert "index_dip" in text and "coupled: 0.75 * index_pip" in text


def test_pinocchio_and_mujoco_dynamics_agree():
    """Same inertias, armature and gravity: mass matrix and gravity torques match, and MuJoCo's
    gravcomp cancels exactly the gravity Pinocchio computes."""
    pm, mm = models.load_robot_pinocchio(), models.load_robot_mujoco()
    pd, md = pm.createData(), mujoco.MjData(mm)
    pi, mi, di = models.pin_q_index(pm), models.mj_qpos_index(mm), models.mj_dof_index(mm)
    lo, hi = models.joint_limits_rad()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        q_pin = np.zeros(pm.nq)
        q_pin[pi] = q
        md.qpos[mi] = q
        md.qvel[:] = 0.0
        mujoco.mj_forward(mm, md)
        M_mj = np.zeros((mm.nv, mm.nv))
        mujoco.mj_fullM(mm, md, M_mj)
        M_pin = pin.crba(pm, pd, q_pin)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        np.testing.assert_allclose(M_pin[np.ix_(pi, pi)], M_mj[np.ix_(di, di)], atol=1e-9)
        g = pin.computeGeneralizedGravity(pm, pd, q_pin)[pi]
        np.testing.assert_allclose(g, md.qfrc_bias[di], atol=1e-9)
        np.testing.assert_allclose(md.qfrc_gravcomp[di], g, atol=1e-9)


def test_hand_servos_follow_a_ramp_closely_and_stop_without_drift():
    """Fingers follow a 0.3 rad/s closing ramp within 8 mrad; frozen at the measured angles
    they settle within 4 mrad (what the driver's hold relies on)."""
    m = models.load_hand_mujoco()
    d = mujoco.MjData(m)
    qi = models.mj_qpos_index(m, models.HAND_ACTUATOR_NAMES)
    act = models.mj_actuator_index(m, models.HAND_ACTUATOR_NAMES)
    rate = np.zeros(len(models.HAND_ACTUATOR_NAMES))
    for f in casia_hand.FINGERS:
        for j in ("mcp_flex", "pip"):
            rate[models.HAND_ACTUATOR_NAMES.index(f"{f}_{j}")] = 0.3
    dt = m.opt.timestep
    for k in range(int(0.8 / dt)):
        d.ctrl[act] = rate * k * dt
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos[qi] - d.ctrl[act]).max() < 0.008
    q_hold = d.qpos[qi].copy()
    d.ctrl[act] = q_hold
    drift = 0.0
    for _ in range(int(0.6 / dt)):
        mujoco.mj_step(m, d)
        drift = max(drift, np.abs(d.qpos[qi] - q_hold).max())
    assert drift < 0.004
