"""Task scene: the robot on a table and the paper's objects, composed from the robot's MJCF.

World frame = robot base frame: the arm's base stands at the origin on the table top (z = 0),
x points into the workspace, z up. Objects stand on the table in front of the robot, within
the arm's reach; each rigid object is a free body named after the object, each deformable one
a MuJoCo flexcomp under a (joint-less) body of that name. `object_poses_world` reports both.

Choose what is present with `objects`: a list of names (placed on preferred slots, nearest the
centre of the workspace first) or a dict name -> (x [m], y [m], yaw [rad]). A scene with only
the bottle steps about as fast as the robot alone.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from common.models.robot import HAND_MJCF, ROBOT_MJCF

TABLE_TOP_Z_M = 0.0
TABLE_HEIGHT_M = 0.75  # floor at -TABLE_HEIGHT_M
ROBOT_BASE_POS_WORLD_M = (0.0, 0.0, 0.0)

RIGID_OBJECTS: tuple[str, ...] = (
    "bottle", "glasses", "hammer", "teapot", "phone", "wine_glass", "binoculars",
    "cleanser_bottle", "headphones", "flashlight")
BLOCKS: tuple[str, ...] = ("red_block", "green_block", "yellow_block")
DEFORMABLE_OBJECTS: tuple[str, ...] = ("cup", "box", "tissue")
ALL_OBJECTS: tuple[str, ...] = RIGID_OBJECTS + BLOCKS + DEFORMABLE_OBJECTS

_OBJ_CONTYPE = "1"
_OBJ_CONAFFINITY = "3"  # collide with the hand/world (bit 1) and the arm (bit 2)
_FRICTION = "1.0 0.01 0.001"


def _slots() -> list[tuple[float, float, float]]:
    """Table positions (x, y, yaw) in reach, ordered from the workspace centre outwards."""
    slots = []
    for r, angles in ((0.55, (0, 18, -18, 36, -36, 54, -54)), (0.72, (9, -9, 27, -27, 45, -45)),
                      (0.40, (0, 70, -70))):
        for a in angles:
            slots.append((r * math.cos(math.radians(a)), r * math.sin(math.radians(a)), 0.0))
    slots.sort(key=lambda s: math.hypot(s[0] - 0.58, s[1]))
    return slots


PLACEMENT_SLOTS_M = tuple(_slots())
# Headings of objects placed on slots: the headphones turn their band toward the robot so they
# keep clear of their neighbours.
_DEFAULT_YAW_RAD = {"headphones": -math.pi / 2}


# ---------------------------------------------------------------------------------------------
# Object builders: each returns the <body> element at (x, y, yaw) on the table.


def _geom(parent: ET.Element, name: str, kind: str, size, pos=(0, 0, 0), quat=None,
          rgba="0.8 0.8 0.8 1", mass: float | None = None, **extra) -> ET.Element:
    g = ET.SubElement(parent, "geom", name=name, type=kind, size=" ".join(f"{s:g}" for s in size),
                      pos=" ".join(f"{p:g}" for p in pos), rgba=rgba, contype=_OBJ_CONTYPE,
                      conaffinity=_OBJ_CONAFFINITY, friction=_FRICTION, condim="4")
    if quat is not None:
        g.set("quat", " ".join(f"{q:.9g}" for q in quat))
    if mass is not None:
        g.set("mass", f"{mass:g}")
    for k, v in extra.items():
        g.set(k, v)
    return g


_QY = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)  # geom z -> world y (lying along y)
_QX = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)  # geom z -> world x


def _rigid_body(name: str, x: float, y: float, yaw: float, z: float) -> ET.Element:
    b = ET.Element("body", name=name, pos=f"{x:g} {y:g} {z:g}",
                   quat=f"{math.cos(yaw / 2):.9g} 0 0 {math.sin(yaw / 2):.9g}")
    ET.SubElement(b, "freejoint", name=f"{name}_free")
    return b


def _build_rigid(name: str, x: float, y: float, yaw: float) -> ET.Element:
    """Simple-shape stand-ins, sized for a 1.5x hand; masses 0.05-0.3 kg (geom masses)."""
    if name == "bottle":  # 0.07 m diameter, 0.25 m tall
        b = _rigid_body(name, x, y, yaw, 0.1)
        _geom(b, "bottle_body", "cylinder", (0.035, 0.1), rgba="0.2 0.5 0.85 0.9", mass=0.22)
        _geom(b, "bottle_neck", "cylinder", (0.015, 0.025), pos=(0, 0, 0.125),
              rgba="0.2 0.5 0.85 0.9", mass=0.02)
        _geom(b, "bottle_cap", "cylinder", (0.017, 0.008), pos=(0, 0, 0.155),
              rgba="0.9 0.9 0.9 1", mass=0.01)
    elif name == "glasses":  # eyeglasses lying open, lenses flat on the table
        b = _rigid_body(name, x, y, yaw, 0.004)
        for side, yy in (("l", 0.034), ("r", -0.034)):
            _geom(b, f"glasses_lens_{side}", "cylinder", (0.028, 0.004), pos=(0, yy, 0),
                  rgba="0.6 0.8 0.9 0.6", mass=0.015)
            _geom(b, f"glasses_temple_{side}", "box", (0.065, 0.003, 0.004),
                  pos=(-0.07, yy * 1.7, 0), rgba="0.1 0.1 0.1 1", mass=0.008)
        _geom(b, "glasses_bridge", "box", (0.004, 0.01, 0.004), pos=(0.01, 0, 0),
              rgba="0.1 0.1 0.1 1", mass=0.004)
    elif name == "hammer":
        b = _rigid_body(name, x, y, yaw, 0.02)
        _geom(b, "hammer_handle", "capsule", (0.016, 0.13), quat=_QX, rgba="0.6 0.4 0.2 1",
              mass=0.12)
        _geom(b, "hammer_head", "box", (0.022, 0.06, 0.02), pos=(0.14, 0, 0),
              rgba="0.35 0.35 0.38 1", mass=0.18)
    elif name == "teapot":
        b = _rigid_body(name, x, y, yaw, 0.065)
        _geom(b, "teapot_body", "ellipsoid", (0.075, 0.075, 0.06), rgba="0.85 0.85 0.8 1",
              mass=0.2)
        _geom(b, "teapot_foot", "cylinder", (0.05, 0.005), pos=(0, 0, -0.06),
              rgba="0.85 0.85 0.8 1", mass=0.02)
        _geom(b, "teapot_lid", "cylinder", (0.03, 0.008), pos=(0, 0, 0.065),
              rgba="0.85 0.85 0.8 1", mass=0.02)
        _geom(b, "teapot_spout", "capsule", (0.012, 0.045), pos=(0.095, 0, 0.02),
              quat=(math.cos(-0.45), 0, math.sin(-0.45), 0), rgba="0.85 0.85 0.8 1", mass=0.02)
        for i, (px, pz, ang) in enumerate(((-0.085, 0.03, 0.0), (-0.1, 0.0, 1.5708),
                                           (-0.085, -0.03, 0.0))):
            _geom(b, f"teapot_handle_{i}", "capsule", (0.009, 0.018), pos=(px, 0, pz),
                  quat=(math.cos(ang / 2), 0, math.sin(ang / 2), 0) if ang else _QX,
                  rgba="0.85 0.85 0.8 1", mass=0.012)
    elif name == "phone":
        b = _rigid_body(name, x, y, yaw, 0.006)
        _geom(b, "phone_body", "box", (0.08, 0.038, 0.006), rgba="0.1 0.1 0.12 1", mass=0.18)
        _geom(b, "phone_screen", "box", (0.074, 0.034, 0.0005), pos=(0, 0, 0.006),
              rgba="0.1 0.2 0.35 1", mass=0.005, contype="0", conaffinity="0")
    elif name == "wine_glass":
        b = _rigid_body(name, x, y, yaw, 0.004)
        _geom(b, "wine_glass_foot", "cylinder", (0.035, 0.004), rgba="0.8 0.9 0.95 0.5",
              mass=0.04)
        _geom(b, "wine_glass_stem", "cylinder", (0.007, 0.045), pos=(0, 0, 0.049),
              rgba="0.8 0.9 0.95 0.5", mass=0.02)
        _geom(b, "wine_glass_bowl", "cylinder", (0.042, 0.045), pos=(0, 0, 0.139),
              rgba="0.8 0.9 0.95 0.4", mass=0.08)
    elif name == "binoculars":
        b = _rigid_body(name, x, y, yaw, 0.032)
        for s, yy in (("l", 0.036), ("r", -0.036)):
            _geom(b, f"binoculars_tube_{s}", "cylinder", (0.032, 0.065), pos=(0, yy, 0),
                  quat=_QX, rgba="0.15 0.15 0.15 1", mass=0.13)
        _geom(b, "binoculars_bridge", "box", (0.03, 0.02, 0.012), pos=(0.01, 0, 0.012),
              rgba="0.3 0.3 0.3 1", mass=0.04)
    elif name == "cleanser_bottle":
        b = _rigid_body(name, x, y, yaw, 0.11)
        _geom(b, "cleanser_body", "box", (0.045, 0.028, 0.11), rgba="0.95 0.8 0.2 1", mass=0.24)
        _geom(b, "cleanser_cap", "cylinder", (0.016, 0.015), pos=(0.01, 0, 0.125),
              rgba="0.2 0.6 0.2 1", mass=0.02)
    elif name == "headphones":  # lying flat: ear cups down, band in the table plane
        b = _rigid_body(name, x, y, yaw, 0.018)
        for side, yy in (("l", 0.085), ("r", -0.085)):
            _geom(b, f"headphones_cup_{side}", "cylinder", (0.04, 0.018), pos=(0, yy, 0),
                  rgba="0.12 0.12 0.14 1", mass=0.06)
        for i, a in enumerate((-1.1, -0.37, 0.37, 1.1)):
            _geom(b, f"headphones_band_{i}", "box", (0.006, 0.034, 0.012),
                  pos=(-0.09 * math.cos(a), 0.09 * math.sin(a), 0.0),
                  quat=(math.cos(a / 2), 0, 0, math.sin(a / 2)), rgba="0.3 0.3 0.32 1",
                  mass=0.015)
    elif name == "flashlight":
        b = _rigid_body(name, x, y, yaw, 0.026)
        _geom(b, "flashlight_body", "cylinder", (0.02, 0.08), quat=_QX,
              rgba="0.25 0.25 0.28 1", mass=0.11)
        _geom(b, "flashlight_head", "cylinder", (0.026, 0.022), pos=(0.1, 0, 0), quat=_QX,
              rgba="0.8 0.8 0.82 1", mass=0.04)
    elif name in BLOCKS:
        rgba = {"red_block": "0.85 0.15 0.15 1", "green_block": "0.15 0.7 0.2 1",
                "yellow_block": "0.95 0.85 0.1 1"}[name]
        b = _rigid_body(name, x, y, yaw, 0.03)
        _geom(b, f"{name}_geom", "box", (0.03, 0.03, 0.03), rgba=rgba, mass=0.1)
    else:
        raise KeyError(f"unknown object {name!r}; objects are {list(ALL_OBJECTS)}")
    return b


def _build_deformable(name: str, x: float, y: float, yaw: float) -> ET.Element:
    """Small trilinear flexcomps (8 nodes each) so a scene with all three stays cheap."""
    b = ET.Element("body", name=name, pos=f"{x:g} {y:g} 0",
                   quat=f"{math.cos(yaw / 2):.9g} 0 0 {math.sin(yaw / 2):.9g}")
    if name == "cup":  # soft paper cup stand-in: 0.08 m diameter, 0.1 m tall
        fc = ET.SubElement(b, "flexcomp", name="cup_flex", type="cylinder", count="4 4 4",
                           spacing="0.026 0.026 0.033", pos="0 0 0.052", dof="trilinear",
                           mass="0.06", radius="0.002", rgba="0.95 0.95 0.9 1")
        young = "3e4"
    elif name == "box":  # soft box 0.09 m
        fc = ET.SubElement(b, "flexcomp", name="box_flex", type="box", count="4 4 4",
                           spacing="0.03 0.03 0.03", pos="0 0 0.047", dof="trilinear",
                           mass="0.1", radius="0.002", rgba="0.75 0.55 0.35 1")
        young = "2e4"
    elif name == "tissue":  # a 0.15 m square sheet
        fc = ET.SubElement(b, "flexcomp", name="tissue_flex", type="grid", count="6 6 1",
                           spacing="0.03 0.03 0.03", pos="0 0 0.004", dim="2", mass="0.01",
                           radius="0.002", rgba="0.95 0.95 1 1")
        ET.SubElement(fc, "elasticity", young="5e3", poisson="0.2", thickness="0.002",
                      damping="0.002")
        ET.SubElement(fc, "contact", condim="3", selfcollide="none", solref="0.01 1",
                      contype=_OBJ_CONTYPE, conaffinity=_OBJ_CONAFFINITY)
        return b
    else:
        raise KeyError(f"unknown object {name!r}; objects are {list(ALL_OBJECTS)}")
    ET.SubElement(fc, "elasticity", young=young, poisson="0.3", damping="0.002")
    ET.SubElement(fc, "contact", condim="3", selfcollide="none", solref="0.01 1",
                  contype=_OBJ_CONTYPE, conaffinity=_OBJ_CONAFFINITY, friction="1 0.01 0.001")
    return b


def build_object(name: str, x: float, y: float, yaw: float = 0.0) -> ET.Element:
    """MJCF <body> of object `name` standing on the table at (x, y) with heading `yaw`."""
    if name in DEFORMABLE_OBJECTS:
        return _build_deformable(name, x, y, yaw)
    return _build_rigid(name, x, y, yaw)


def _placements(objects) -> dict[str, tuple[float, float, float]]:
    if objects is None:
        objects = ALL_OBJECTS
    if isinstance(objects, Mapping):
        out = {n: tuple(float(v) for v in p) for n, p in objects.items()}
    else:
        names = list(objects)
        if len(names) > len(PLACEMENT_SLOTS_M):
            raise ValueError(f"at most {len(PLACEMENT_SLOTS_M)} objects fit on the table")
        out = {n: (x, y, _DEFAULT_YAW_RAD.get(n, yaw))
               for n, (x, y, yaw) in zip(names, PLACEMENT_SLOTS_M, strict=False)}
    unknown = [n for n in out if n not in ALL_OBJECTS]
    if unknown:
        raise KeyError(f"unknown objects {unknown}; objects are {list(ALL_OBJECTS)}")
    return out


# ---------------------------------------------------------------------------------------------
# Composition.


def _add_environment(doc: ET.Element, table: bool) -> ET.Element:
    visual = ET.SubElement(doc, "visual")
    ET.SubElement(visual, "global", offwidth="1280", offheight="960", azimuth="150",
                  elevation="-25")
    ET.SubElement(visual, "headlight", ambient="0.35 0.35 0.35", diffuse="0.5 0.5 0.5",
                  specular="0.1 0.1 0.1")
    ET.SubElement(visual, "quality", shadowsize="0")
    asset = ET.SubElement(doc, "asset")
    ET.SubElement(asset, "texture", name="sky", type="skybox", builtin="gradient",
                  rgb1="0.75 0.82 0.9", rgb2="0.95 0.95 0.97", width="64", height="64")
    ET.SubElement(asset, "texture", name="floor_tex", type="2d", builtin="checker",
                  rgb1="0.55 0.56 0.58", rgb2="0.45 0.46 0.48", width="256", height="256")
    ET.SubElement(asset, "material", name="floor_mat", texture="floor_tex", texrepeat="8 8")
    ET.SubElement(asset, "texture", name="wood_tex", type="2d", builtin="flat",
                  rgb1="0.72 0.6 0.45", width="16", height="16")
    ET.SubElement(asset, "material", name="table_mat", texture="wood_tex", specular="0.1")
    world = doc.find("worldbody")
    assert world is not None
    lights = [ET.Element("light", name="key_light", pos="0.5 -0.5 2.5", dir="-0.1 0.2 -1",
                         directional="true", diffuse="0.6 0.6 0.6", castshadow="false"),
              ET.Element("light", name="fill_light", pos="-1 1 2", dir="0.5 -0.4 -1",
                         directional="true", diffuse="0.25 0.25 0.25", castshadow="false")]
    for i, el in enumerate(lights):
        world.insert(i, el)
    if table:
        floor_z = TABLE_TOP_Z_M - TABLE_HEIGHT_M
        ET.SubElement(world, "geom", name="floor", type="plane", size="3 3 0.1",
                      pos=f"0 0 {floor_z:g}", material="floor_mat", contype="1",
                      conaffinity="3")
        ET.SubElement(world, "geom", name="table_top", type="box", size="0.68 0.75 0.025",
                      pos=f"0.33 0 {TABLE_TOP_Z_M - 0.025:g}", material="table_mat",
                      contype="1", conaffinity="3", friction=_FRICTION)
        for i, (lx, ly) in enumerate(((-0.3, -0.7), (-0.3, 0.7), (0.96, -0.7), (0.96, 0.7))):
            ET.SubElement(world, "geom", name=f"table_leg_{i}", type="box",
                          size=f"0.03 0.03 {0.5 * TABLE_HEIGHT_M - 0.025:g}",
                          pos=f"{lx:g} {ly:g} {floor_z + 0.5 * TABLE_HEIGHT_M - 0.025:g}",
                          material="table_mat", contype="0", conaffinity="0")
        ET.SubElement(world, "camera", name="overview", pos="1.9 -1.5 1.3",
                      xyaxes="0.62 0.78 0 -0.3 0.24 0.92")
        ET.SubElement(world, "camera", name="workspace", pos="1.55 -0.25 0.95",
                      xyaxes="0.17 0.985 0 -0.52 0.09 0.85")
    return world


def scene_xml(objects: Iterable[str] | Mapping[str, tuple[float, float, float]] | None = None,
              robot: str = "arm_hand") -> str:
    """MJCF text of the scene. `robot` is "arm_hand" (on the table) or "hand" (the hand alone,
    floating at the origin, no table: for pictures and hand-only tests)."""
    if robot not in ("arm_hand", "hand"):
        raise ValueError(f"robot must be 'arm_hand' or 'hand', got {robot!r}")
    src = ROBOT_MJCF if robot == "arm_hand" else HAND_MJCF
    doc = ET.fromstring(Path(src).read_text())
    doc.set("model", f"scene_{doc.get('model')}")
    world = _add_environment(doc, table=(robot == "arm_hand"))
    if robot == "hand":
        # Stand the hand upright for pictures: fingers up (+z), palm toward -y, thumb to +x.
        root = world.find("body")
        assert root is not None
        root.set("pos", "0 0 0")
        root.set("quat", "0.5 -0.5 -0.5 -0.5")
        ET.SubElement(world, "camera", name="palm_view", pos="0.02 -0.47 0.19",
                      xyaxes="1 0 0 0 0 1")
        ET.SubElement(world, "camera", name="three_quarter", pos="0.27 -0.36 0.27",
                      xyaxes="0.8 0.6 0 -0.105 0.14 0.985")
    else:
        for name, (x, y, yaw) in _placements(objects).items():
            world.append(build_object(name, x, y, yaw))
    ET.indent(doc, space="  ")
    return ET.tostring(doc, encoding="unicode")


def load_scene_mujoco(objects: Iterable[str] | Mapping[str, tuple[float, float, float]] | None
                      = None, robot: str = "arm_hand"):
    """MuJoCo model of the scene with `objects` (None: all of ALL_OBJECTS; () for none)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(scene_xml(objects, robot))


def scene_object_names(model) -> list[str]:
    """Names of the task objects present in `model`, in ALL_OBJECTS order."""
    import mujoco

    return [n for n in ALL_OBJECTS if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) >= 0]


class ObjectPoses:
    """Reads every task object's pose from MuJoCo data.

    Rigid objects: their free body's pose. Deformables: the centroid of the flex vertices and
    the best-fit rotation (Kabsch) of the vertices relative to their rest layout.
    """

    def __init__(self, model) -> None:
        import mujoco

        self.names = scene_object_names(model)
        self._rigid: dict[str, int] = {}
        self._flex: dict[str, tuple[int, int, np.ndarray]] = {}
        rest = mujoco.MjData(model)
        mujoco.mj_kinematics(model, rest)
        if model.nflex:
            mujoco.mj_flex(model, rest)
        for n in self.names:
            fid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_FLEX, f"{n}_flex")
            if fid >= 0:
                a, k = int(model.flex_vertadr[fid]), int(model.flex_vertnum[fid])
                v0 = rest.flexvert_xpos[a:a + k].copy()
                self._flex[n] = (a, k, v0 - v0.mean(axis=0))
            else:
                self._rigid[n] = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)

    def read(self, data) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """name -> (position [m] (3,), quaternion [w, x, y, z] (4,)) in the world frame."""
        out = {}
        for n, b in self._rigid.items():
            out[n] = (data.xpos[b].copy(), data.xquat[b].copy())
        for n, (a, k, v0c) in self._flex.items():
            v = data.flexvert_xpos[a:a + k]
            c = v.mean(axis=0)
            H = v0c.T @ (v - c)
            U, _, Vt = np.linalg.svd(H)
            D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
            R = Vt.T @ D @ U.T
            from common.models.tree import quat_from_matrix

            out[n] = (c, np.array(quat_from_matrix(R)))
        return out


def object_poses_world(model, data) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Convenience wrapper around `ObjectPoses(model).read(data)` (builds the reader each call;
    keep an `ObjectPoses` in loops)."""
    return ObjectPoses(model).read(data)
