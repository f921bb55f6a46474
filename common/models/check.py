"""Consistency checks of the robot models: Pinocchio vs MuJoCo forward kinematics, summaries."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from common.models import robot


class FkAgreement(NamedTuple):
    pos_err_m: float  # max |p_pin - p_mj| over sites and configurations (component-wise)
    rot_err: float  # max |R_pin - R_mj| entry over sites and configurations
    n_configs: int


def fk_agreement(n_configs: int = 200, seed: int = 0, hand_only: bool = False) -> FkAgreement:
    """Compare every named site's pose in Pinocchio and MuJoCo at `n_configs` uniform random
    configurations within the joint limits (DIP joints sampled freely too)."""
    import mujoco
    import pinocchio as pin

    if hand_only:
        pm, mm = robot.load_hand_pinocchio(), robot.load_hand_mujoco()
        names, sites = robot.HAND_JOINT_NAMES, robot.HAND_SITE_NAMES
    else:
        pm, mm = robot.load_robot_pinocchio(), robot.load_robot_mujoco()
        names, sites = robot.ROBOT_JOINT_NAMES, robot.ROBOT_SITE_NAMES
    pd, md = pm.createData(), mujoco.MjData(mm)
    pi, mi = robot.pin_q_index(pm, names), robot.mj_qpos_index(mm, names)
    frame_ids = [pm.getFrameId(s) for s in sites]
    site_ids = [mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, s) for s in sites]
    lo, hi = robot.joint_limits_rad(names)
    rng = np.random.default_rng(seed)
    q_pin = np.zeros(pm.nq)
    pos_err = rot_err = 0.0
    for _ in range(n_configs):
        q = rng.uniform(lo, hi)
        q_pin[pi] = q
        md.qpos[mi] = q
        pin.framesForwardKinematics(pm, pd, q_pin)
        mujoco.mj_kinematics(mm, md)
        for f, s in zip(frame_ids, site_ids, strict=True):
            pos_err = max(pos_err, float(np.abs(pd.oMf[f].translation - md.site_xpos[s]).max()))
            rot_err = max(rot_err, float(np.abs(pd.oMf[f].rotation
                                                - md.site_xmat[s].reshape(3, 3)).max()))
    return FkAgreement(pos_err, rot_err, n_configs)


def model_summary() -> dict:
    """Joints (with limits, rad and rad/s), actuators and sites of the arm and the hand."""
    import mujoco

    mm = robot.load_robot_mujoco()
    lo, hi = robot.joint_limits_rad()
    vel = robot.velocity_limits_rad_s()
    joints = [{"name": n, "lower_rad": float(a), "upper_rad": float(b), "max_vel_rad_s": float(v)}
              for n, a, b, v in zip(robot.ROBOT_JOINT_NAMES, lo, hi, vel, strict=True)]
    actuators = []
    for n in robot.ROBOT_ACTUATOR_NAMES:
        a = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
        actuators.append({"name": n, "joint": mm.joint(mm.actuator_trnid[a, 0]).name,
                          "kp": float(mm.actuator_gainprm[a, 0]),
                          "kv": float(-mm.actuator_biasprm[a, 2]),
                          "force_limit": float(mm.actuator_forcerange[a, 1])})
    return {"joints": joints, "actuators": actuators, "sites": list(robot.ROBOT_SITE_NAMES),
            "couplings": {f: {"leader": l, "ratio": robot.DIP_PIP_COUPLING}
                          for f, l in robot.COUPLED_JOINTS.items()},
            "mass_kg": {"arm": float(sum(mm.body_mass[mm.body(f"iiwa_link_{i}").id]
                                         for i in range(8))),
                        "hand": float(sum(mm.body_subtreemass[[mm.body("hand_mount").id]]))}}
