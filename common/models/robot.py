"""The robot's model files (one source of truth) and their Pinocchio / MuJoCo loaders.

`generate_assets()` writes, from the Python generators in `casia_hand` and `iiwa14`:
- `assets/iiwa14_casia.xml`: iiwa 14 + CASIA-like hand (32 joints, 28 actuators);
- `assets/casia_hand.xml`: the hand alone, rooted at `hand_base` (25 joints, 21 actuators);
- `assets/casia_hand.urdf`: the hand for URDF readers (DIP joints as `<mimic>` of PIP);
- `assets/casia_hand_fingers.urdf`: the same without the wrist (root link `palm`, 23 joints).
The MJCF files have no root-body pose and no `<include>` (Pinocchio's MJCF parser ignores the
first and cannot follow the second), so `pin.buildModelFromMJCF` and `mujoco.MjModel` read the
same kinematics; `tests/unit/test_models.py` checks they agree to 1e-9 m.

Joint order. Every `q` array on the wire follows `ROBOT_JOINT_NAMES` (arm, then the hand in
docs/contracts.md order). Pinocchio and MuJoCo order joints depth first through the tree, which
differs for the hand (the little finger hangs under the palm_little metacarpal). Use
`pin_q_index` / `mj_qpos_index` to move between the two orders; never assume they coincide.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from common.models import casia_hand, iiwa14
from common.models.tree import Body, body_to_mjcf, indent_xml, quat_axis_angle, tree_to_urdf

ASSETS_DIR = Path(__file__).resolve().parent / "assets"
ROBOT_MJCF = ASSETS_DIR / "iiwa14_casia.xml"
HAND_MJCF = ASSETS_DIR / "casia_hand.xml"
HAND_URDF = ASSETS_DIR / "casia_hand.urdf"
HAND_FINGERS_URDF = ASSETS_DIR / "casia_hand_fingers.urdf"  # root link `palm`, no wrist

# The hand's x axis (toward the fingers) along the flange z axis, the back of the hand toward
# flange -x: a -90 deg turn about the flange y axis. At the arm's zero pose the fingers point
# up and the palm faces the robot's +x (the workspace side).
HAND_MOUNT_QUAT_FLANGE = quat_axis_angle((0.0, 1.0, 0.0), -math.pi / 2)

ARM_JOINT_NAMES = iiwa14.ARM_JOINT_NAMES
HAND_JOINT_NAMES = casia_hand.HAND_JOINT_NAMES
ROBOT_JOINT_NAMES: tuple[str, ...] = ARM_JOINT_NAMES + HAND_JOINT_NAMES  # 32
SLAVE_ARM_JOINT_NAMES: tuple[str, ...] = ARM_JOINT_NAMES + casia_hand.WRIST_JOINT_NAMES  # 9
HAND_MAPPER_JOINT_NAMES = casia_hand.HAND_MAPPER_JOINT_NAMES  # 23
HAND_ACTUATOR_NAMES = casia_hand.HAND_ACTUATOR_NAMES  # 21
ARM_ACTUATOR_NAMES = iiwa14.ARM_ACTUATOR_NAMES  # 7
ROBOT_ACTUATOR_NAMES: tuple[str, ...] = ARM_ACTUATOR_NAMES + HAND_ACTUATOR_NAMES  # 28
DIP_PIP_COUPLING = casia_hand.DIP_PIP_COUPLING
COUPLED_JOINTS = casia_hand.COUPLED_JOINTS
TIP_SITE_NAMES = casia_hand.TIP_SITE_NAMES
HAND_SITE_NAMES = casia_hand.HAND_SITE_NAMES
ROBOT_SITE_NAMES: tuple[str, ...] = (iiwa14.FLANGE_SITE,) + HAND_SITE_NAMES

# Hand joint speed limits [rad/s] (finger drives of a CASIA-class hand: ~0.5 s full closure).
_HAND_VEL_RAD_S = {"wrist": 2.0, "palm": 2.0}
HAND_VELOCITY_LIMITS_RAD_S: dict[str, float] = {
    j: _HAND_VEL_RAD_S.get(j.split("_")[0], 4.0) for j in HAND_JOINT_NAMES}

_JOINT_LIMITS_RAD: dict[str, tuple[float, float]] = {
    **{n: (-lim, lim) for n, lim in zip(ARM_JOINT_NAMES, iiwa14.ARM_JOINT_LIMITS_RAD,
                                        strict=True)},
    **casia_hand.HAND_JOINT_RANGES_RAD}
_VELOCITY_LIMITS_RAD_S: dict[str, float] = {
    **dict(zip(ARM_JOINT_NAMES, iiwa14.ARM_VELOCITY_LIMITS_RAD_S, strict=True)),
    **HAND_VELOCITY_LIMITS_RAD_S}


def joint_limits_rad(names: tuple[str, ...] | list[str] = ROBOT_JOINT_NAMES
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) position limits [rad] for `names`, in that order."""
    _check_names(names)
    lo = np.array([_JOINT_LIMITS_RAD[n][0] for n in names])
    hi = np.array([_JOINT_LIMITS_RAD[n][1] for n in names])
    return lo, hi


def velocity_limits_rad_s(names: tuple[str, ...] | list[str] = ROBOT_JOINT_NAMES) -> np.ndarray:
    """Maximum joint speeds [rad/s] for `names`, in that order."""
    _check_names(names)
    return np.array([_VELOCITY_LIMITS_RAD_S[n] for n in names])


def _check_names(names) -> None:
    unknown = [n for n in names if n not in _JOINT_LIMITS_RAD]
    if unknown:
        raise KeyError(f"unknown joints {unknown}; valid joints are {list(ROBOT_JOINT_NAMES)}")


# ---------------------------------------------------------------------------------------------
# Generation.


def _mjcf_document(model_name: str, root: Body, excludes: list[tuple[str, str]],
                   actuated: list[tuple[str, float, float, float]]) -> str:
    """MJCF text: options, the body tree, contact excludes, DIP couplings, position servos.

    `actuated` holds (joint, kp, kv, torque limit) per actuator.
    """
    doc = ET.Element("mujoco", model=model_name)
    ET.SubElement(doc, "compiler", angle="radian", autolimits="true")
    # Elliptic cones with a high impratio keep pinch grasps from creeping. The `discrete`
    # integrator (MuJoCo >= 3.13) makes servo gains, constraints and flex elasticity implicit:
    # stiff arm servos and the deformable objects of the scene both stay stable at 2 ms.
    ET.SubElement(doc, "option", timestep="0.002", integrator="discrete", cone="elliptic",
                  impratio="10")
    world = ET.SubElement(doc, "worldbody")
    world.append(body_to_mjcf(root))
    names = {b.name for b in root.walk()}
    contact = ET.SubElement(doc, "contact")
    for b1, b2 in excludes:
        if b1 in names and b2 in names:
            ET.SubElement(contact, "exclude", body1=b1, body2=b2)
    equality = ET.SubElement(doc, "equality")
    for follower, leader in COUPLED_JOINTS.items():
        ET.SubElement(equality, "joint", name=f"{follower}_coupling", joint1=follower,
                      joint2=leader, polycoef=f"0 {DIP_PIP_COUPLING:.12g} 0 0 0",
                      solref="0.005 1")
    actuator = ET.SubElement(doc, "actuator")
    for joint, kp, kv, tau in actuated:
        lo, hi = _JOINT_LIMITS_RAD[joint]
        ET.SubElement(actuator, "position", name=joint, joint=joint, kp=f"{kp:.12g}",
                      kv=f"{kv:.12g}", ctrlrange=f"{lo:.12g} {hi:.12g}",
                      forcerange=f"{-tau:.12g} {tau:.12g}")
    return indent_xml(doc)


def _hand_actuators() -> list[tuple[str, float, float, float]]:
    return [(j, *casia_hand.servo_params(j)) for j in casia_hand.HAND_ACTUATED_JOINT_NAMES]


def _arm_actuators() -> list[tuple[str, float, float, float]]:
    return list(zip(ARM_JOINT_NAMES, iiwa14.ARM_KP, iiwa14.ARM_KV, iiwa14.ARM_TORQUE_LIMITS_NM,
                    strict=True))


def robot_tree(gravcomp: float = 1.0) -> Body:
    """iiwa + hand body tree; the hand's `hand_base` sits on the flange."""
    hand = casia_hand.build_hand(gravcomp)
    hand.pos = (0.0, 0.0, iiwa14.FLANGE_OFFSET_M)
    hand.quat = HAND_MOUNT_QUAT_FLANGE
    hand.gravcomp = gravcomp
    return iiwa14.build_iiwa(flange_child=hand, gravcomp=gravcomp)


def robot_mjcf_text() -> str:
    return _mjcf_document("iiwa14_casia_hand", robot_tree(),
                          iiwa14.contact_excludes() + casia_hand.contact_excludes(),
                          _arm_actuators() + _hand_actuators())


def hand_mjcf_text() -> str:
    # Pinocchio drops the sites of the root body, so the mount body (which carries the
    # `hand_base` site) hangs under an empty fixture body.
    fixture = Body("hand_fixture", mass_kg=0.001, children=[casia_hand.build_hand()])
    return _mjcf_document("casia_hand", fixture, casia_hand.contact_excludes(),
                          _hand_actuators())


def hand_urdf_text(include_wrist: bool = True) -> str:
    """URDF of the hand; without the wrist the root link is `palm` (23 joints)."""
    mimic = {f: (leader, DIP_PIP_COUPLING) for f, leader in COUPLED_JOINTS.items()}
    root = casia_hand.build_hand()
    if include_wrist:
        return tree_to_urdf(root, "casia_hand", mimic=mimic)
    return tree_to_urdf(root.find("palm"), "casia_hand_fingers", mimic=mimic)


def export_hand_urdf(path: str | Path, include_wrist: bool = True) -> Path:
    """Write the hand URDF to `path`: root link `hand_mount` with all 25 joints, or with
    `include_wrist=False` root link `palm` with the 23 finger/palm joints (what retargeting
    libraries expect: the wrist pose is the arm's business). Sites become fixed links; the
    DIPs are `<mimic>` joints of the PIPs (multiplier DIP_PIP_COUPLING)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(hand_urdf_text(include_wrist))
    return path


def generate_assets(out_dir: str | Path = ASSETS_DIR) -> list[Path]:
    """Regenerate the committed model files from the generators; returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {ROBOT_MJCF.name: robot_mjcf_text(), HAND_MJCF.name: hand_mjcf_text(),
             HAND_URDF.name: hand_urdf_text(),
             HAND_FINGERS_URDF.name: hand_urdf_text(include_wrist=False)}
    paths = []
    for name, text in files.items():
        p = out / name
        p.write_text(text)
        paths.append(p)
    return paths


def assets_are_current() -> bool:
    """True when the committed files equal what the generators produce now."""
    return (ROBOT_MJCF.exists() and ROBOT_MJCF.read_text() == robot_mjcf_text()
            and HAND_MJCF.exists() and HAND_MJCF.read_text() == hand_mjcf_text()
            and HAND_URDF.exists() and HAND_URDF.read_text() == hand_urdf_text()
            and HAND_FINGERS_URDF.exists()
            and HAND_FINGERS_URDF.read_text() == hand_urdf_text(include_wrist=False))


def _require(path: Path) -> Path:
    if not path.exists():
        raise FileNotFoundError(
            f"{path} is missing; regenerate it with "
            "`python -c 'from common.models.robot import generate_assets; generate_assets()'`")
    return path


# ---------------------------------------------------------------------------------------------
# Loaders.


def load_robot_pinocchio():
    """Pinocchio model of arm + hand (32 revolute joints, fixed base at the arm's base).

    Sites (`iiwa_flange`, `hand_base`, `palm_center`, `*_tip`) are OP_FRAME frames with unique
    names, so `model.getFrameId(site)` finds them.
    """
    import pinocchio as pin

    return pin.buildModelFromMJCF(str(_require(ROBOT_MJCF)))


def load_hand_pinocchio():
    """Pinocchio model of the hand alone (25 joints), root body `hand_mount` fixed at
    the origin (its `hand_base` site frame is the identity)."""
    import pinocchio as pin

    return pin.buildModelFromMJCF(str(_require(HAND_MJCF)))


def load_robot_mujoco():
    """MuJoCo model of arm + hand alone, base at the world origin (no table, no objects)."""
    import mujoco

    return mujoco.MjModel.from_xml_path(str(_require(ROBOT_MJCF)))


def load_hand_mujoco():
    """MuJoCo model of the hand alone, `hand_base` welded at the world origin."""
    import mujoco

    return mujoco.MjModel.from_xml_path(str(_require(HAND_MJCF)))


def load_scene_mujoco(objects=None, **kwargs):
    """MuJoCo scene: robot on a table plus task objects. See `common.models.scene`."""
    from common.models.scene import load_scene_mujoco as _load

    return _load(objects=objects, **kwargs)


def pin_q_index(model, names: tuple[str, ...] | list[str] = ROBOT_JOINT_NAMES) -> np.ndarray:
    """Indices into Pinocchio's q (and v: all joints are 1-DoF) of the joints `names`.

    `q_pin[pin_q_index(model, names)] = q_wire` scatters a wire-ordered vector.
    """
    out = np.empty(len(names), dtype=np.int64)
    for i, n in enumerate(names):
        if not model.existJointName(n):
            raise KeyError(f"joint {n!r} not in the Pinocchio model; it has "
                           f"{list(model.names)[1:]}")
        out[i] = model.joints[model.getJointId(n)].idx_q
    return out


def mj_qpos_index(model, names: tuple[str, ...] | list[str] = ROBOT_JOINT_NAMES) -> np.ndarray:
    """qpos addresses in the MuJoCo model of the hinge joints `names`.

    `data.qpos[mj_qpos_index(model)] = q_wire`. In the scene the robot's joints come first,
    so its qpos and dof addresses coincide, but use `mj_dof_index` for qvel/qfrc arrays."""
    return np.array([model.jnt_qposadr[_mj_joint_id(model, n)] for n in names], dtype=np.int64)


def mj_dof_index(model, names: tuple[str, ...] | list[str] = ROBOT_JOINT_NAMES) -> np.ndarray:
    """qvel/dof addresses in the MuJoCo model of the joints `names`."""
    return np.array([model.jnt_dofadr[_mj_joint_id(model, n)] for n in names], dtype=np.int64)


def mj_actuator_index(model, names: tuple[str, ...] | list[str] = ROBOT_ACTUATOR_NAMES
                      ) -> np.ndarray:
    """ctrl indices in the MuJoCo model of the actuators `names`."""
    import mujoco

    out = []
    for n in names:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
        if i < 0:
            raise KeyError(f"actuator {n!r} not in the MuJoCo model; actuators are "
                           f"{[model.actuator(k).name for k in range(model.nu)]}")
        out.append(i)
    return np.array(out, dtype=np.int64)


def _mj_joint_id(model, name: str) -> int:
    import mujoco

    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if i < 0:
        raise KeyError(f"joint {name!r} not in the MuJoCo model; joints are "
                       f"{[model.joint(k).name for k in range(model.njnt)]}")
    return i


def coupled_q(q_actuated_or_full: np.ndarray, names: tuple[str, ...] = HAND_JOINT_NAMES
              ) -> np.ndarray:
    """Copy of a wire-ordered q (over `names`) with each `*_dip` set to DIP_PIP_COUPLING * pip."""
    q = np.array(q_actuated_or_full, dtype=float, copy=True)
    index = {n: i for i, n in enumerate(names)}
    for follower, leader in COUPLED_JOINTS.items():
        if follower in index and leader in index:
            q[index[follower]] = DIP_PIP_COUPLING * q[index[leader]]
    return q
