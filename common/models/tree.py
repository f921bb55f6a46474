"""Kinematic tree description shared by the model generators, with MJCF and URDF writers.

The generators (`casia_hand`, `iiwa14`) describe a robot as a tree of `Body` objects. The same
tree is written to MJCF (read by MuJoCo and by Pinocchio's MJCF parser) and to URDF (for peers
that read URDF), so every consumer sees one set of numbers.

Rules the writers rely on, chosen so Pinocchio's MJCF parser and MuJoCo agree exactly:
- at most one hinge joint per body, located at the body origin (no joint `pos`);
- every body carries an explicit inertial (no inertia from geoms);
- the root body carries no pose (Pinocchio ignores it) and no `<include>` is used.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # [w, x, y, z]

IDENTITY_QUAT: Quat = (1.0, 0.0, 0.0, 0.0)
# Rotates a geom's local z axis (MuJoCo's capsule/cylinder axis) onto the body's x axis.
Z_TO_X_QUAT: Quat = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)
# Rotates local z onto the body's y axis.
Z_TO_Y_QUAT: Quat = (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)

# Collision bitmasks: robot bodies of the arm do not collide with each other (their housings
# overlap at every joint), but do collide with the hand, objects and the table.
CONTYPE_WORLD = 1
CONTYPE_ARM = 2
MASK_ALL = CONTYPE_WORLD | CONTYPE_ARM


@dataclass
class Joint:
    """A hinge joint at its body's origin; `axis` in the body frame, `range_rad` inclusive."""

    name: str
    axis: Vec3
    range_rad: tuple[float, float]
    armature: float = 0.0  # [kg m^2] reflected rotor inertia
    damping: float = 0.0  # [N m s / rad]
    frictionloss: float = 0.0  # [N m]


@dataclass
class Geom:
    """A primitive shape. `size` follows MuJoCo: capsule/cylinder (radius, half-length) along
    the geom's local z; box half-extents; sphere (radius,)."""

    name: str
    kind: str
    size: tuple[float, ...]
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = IDENTITY_QUAT
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    contype: int = CONTYPE_WORLD
    conaffinity: int = MASK_ALL
    friction: tuple[float, float, float] | None = None
    condim: int | None = None
    group: int = 0


@dataclass
class Site:
    name: str
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = IDENTITY_QUAT
    size: float = 0.004


@dataclass
class Body:
    """A rigid body: pose relative to its parent, optional joint, inertia about `com`."""

    name: str
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = IDENTITY_QUAT
    joint: Joint | None = None
    mass_kg: float = 0.01
    com: Vec3 = (0.0, 0.0, 0.0)
    inertia_diag: Vec3 = (1e-6, 1e-6, 1e-6)  # [kg m^2] principal moments, body-aligned
    geoms: list[Geom] = field(default_factory=list)
    sites: list[Site] = field(default_factory=list)
    children: list[Body] = field(default_factory=list)
    gravcomp: float = 0.0

    def walk(self):
        """Depth-first iteration over this body and its descendants (MJCF order)."""
        yield self
        for child in self.children:
            yield from child.walk()

    def find(self, name: str) -> Body:
        for body in self.walk():
            if body.name == name:
                return body
        names = [b.name for b in self.walk()]
        raise KeyError(f"no body {name!r}; bodies are {names}")


# ---------------------------------------------------------------------------------------------
# Small geometry helpers used by the generators.


def capsule_x(name: str, x0_m: float, x1_m: float, radius_m: float, **kw) -> Geom:
    """Capsule whose segment runs along the body x axis from x0 to x1 (caps extend by radius)."""
    half = 0.5 * (x1_m - x0_m)
    return Geom(name, "capsule", (radius_m, half), pos=(x0_m + half, 0.0, 0.0),
                quat=Z_TO_X_QUAT, **kw)


def capsule_z(name: str, z0_m: float, z1_m: float, radius_m: float, kind: str = "capsule",
              **kw) -> Geom:
    """Capsule (or cylinder) along the body z axis from z0 to z1."""
    half = 0.5 * (z1_m - z0_m)
    return Geom(name, kind, (radius_m, half), pos=(0.0, 0.0, z0_m + half), **kw)


def cylinder_inertia(mass_kg: float, radius_m: float, length_m: float, axis: int) -> Vec3:
    """Principal moments [kg m^2] of a solid cylinder whose axis is body axis `axis` (0,1,2)."""
    along = 0.5 * mass_kg * radius_m**2
    across = mass_kg * (3.0 * radius_m**2 + length_m**2) / 12.0
    moments = [across, across, across]
    moments[axis] = along
    return (moments[0], moments[1], moments[2])


def box_inertia(mass_kg: float, half_extents_m: Vec3) -> Vec3:
    """Principal moments [kg m^2] of a solid box with the given half-extents."""
    a, b, c = (2.0 * h for h in half_extents_m)
    return (mass_kg * (b * b + c * c) / 12.0, mass_kg * (a * a + c * c) / 12.0,
            mass_kg * (a * a + b * b) / 12.0)


def quat_from_matrix(R: np.ndarray) -> Quat:
    """Unit quaternion [w, x, y, z] of a rotation matrix (Shepperd's method)."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    n = math.sqrt(sum(c * c for c in q))
    sign = 1.0 if q[0] >= 0 else -1.0
    return (sign * q[0] / n, sign * q[1] / n, sign * q[2] / n, sign * q[3] / n)


def quat_axis_angle(axis: Vec3, angle_rad: float) -> Quat:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    s = math.sin(0.5 * angle_rad)
    return (math.cos(0.5 * angle_rad), a[0] * s, a[1] * s, a[2] * s)


def matrix_from_quat(q: Quat) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


# ---------------------------------------------------------------------------------------------
# MJCF writer.


def _fmt(values) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


def body_to_mjcf(body: Body) -> ET.Element:
    """MJCF <body> element for `body` and its subtree."""
    el = ET.Element("body", name=body.name)
    if any(abs(v) > 0 for v in body.pos):
        el.set("pos", _fmt(body.pos))
    if body.quat != IDENTITY_QUAT:
        el.set("quat", _fmt(body.quat))
    if body.gravcomp:
        el.set("gravcomp", f"{body.gravcomp:g}")
    ET.SubElement(el, "inertial", pos=_fmt(body.com), mass=f"{body.mass_kg:.12g}",
                  diaginertia=_fmt(body.inertia_diag))
    if body.joint is not None:
        j = body.joint
        jel = ET.SubElement(el, "joint", name=j.name, type="hinge", axis=_fmt(j.axis),
                            range=_fmt(j.range_rad))
        if j.armature:
            jel.set("armature", f"{j.armature:.12g}")
        if j.damping:
            jel.set("damping", f"{j.damping:.12g}")
        if j.frictionloss:
            jel.set("frictionloss", f"{j.frictionloss:.12g}")
    for g in body.geoms:
        gel = ET.SubElement(el, "geom", name=g.name, type=g.kind, size=_fmt(g.size))
        if any(abs(v) > 0 for v in g.pos):
            gel.set("pos", _fmt(g.pos))
        if g.quat != IDENTITY_QUAT:
            gel.set("quat", _fmt(g.quat))
        gel.set("rgba", _fmt(g.rgba))
        gel.set("contype", str(g.contype))
        gel.set("conaffinity", str(g.conaffinity))
        if g.group:
            gel.set("group", str(g.group))
        if g.friction is not None:
            gel.set("friction", _fmt(g.friction))
        if g.condim is not None:
            gel.set("condim", str(g.condim))
    for s in body.sites:
        sel = ET.SubElement(el, "site", name=s.name, size=f"{s.size:g}", group="4",
                            rgba="1 0.1 0.1 0.8")
        if any(abs(v) > 0 for v in s.pos):
            sel.set("pos", _fmt(s.pos))
        if s.quat != IDENTITY_QUAT:
            sel.set("quat", _fmt(s.quat))
    for child in body.children:
        el.append(body_to_mjcf(child))
    return el


def indent_xml(el: ET.Element) -> str:
    ET.indent(el, space="  ")
    return ET.tostring(el, encoding="unicode") + "\n"


# ---------------------------------------------------------------------------------------------
# URDF writer.


def _rpy(q: Quat) -> Vec3:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a quaternion."""
    R = matrix_from_quat(q)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    return (roll, pitch, yaw)


def _origin(parent: ET.Element, pos: Vec3, quat: Quat) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(pos), rpy=_fmt(_rpy(quat)))


def _urdf_geometry(parent: ET.Element, g: Geom) -> None:
    geo = ET.SubElement(parent, "geometry")
    if g.kind == "box":
        ET.SubElement(geo, "box", size=_fmt([2 * s for s in g.size]))
    elif g.kind == "sphere":
        ET.SubElement(geo, "sphere", radius=f"{g.size[0]:.12g}")
    else:  # URDF has no capsule: a cylinder of the capsule's overall length stands in for it
        extra = 2 * g.size[0] if g.kind == "capsule" else 0.0
        ET.SubElement(geo, "cylinder", radius=f"{g.size[0]:.12g}",
                      length=f"{2 * g.size[1] + extra:.12g}")


def tree_to_urdf(root: Body, robot_name: str,
                 mimic: dict[str, tuple[str, float]] | None = None) -> str:
    """URDF text for the tree under `root` (root becomes the URDF root link, its pose dropped).

    Sites become massless links attached by fixed joints, so URDF readers see them as frames.
    `mimic` maps a joint name to (leader joint, multiplier) for coupled joints.
    """
    mimic = mimic or {}
    robot = ET.Element("robot", name=robot_name)

    def add_link(body: Body) -> None:
        link = ET.SubElement(robot, "link", name=body.name)
        inertial = ET.SubElement(link, "inertial")
        _origin(inertial, body.com, IDENTITY_QUAT)
        ET.SubElement(inertial, "mass", value=f"{body.mass_kg:.12g}")
        ixx, iyy, izz = body.inertia_diag
        ET.SubElement(inertial, "inertia", ixx=f"{ixx:.12g}", iyy=f"{iyy:.12g}",
                      izz=f"{izz:.12g}", ixy="0", ixz="0", iyz="0")
        for g in body.geoms:
            for tag in ("visual", "collision") if g.contype or g.conaffinity else ("visual",):
                el = ET.SubElement(link, tag, name=g.name)
                _origin(el, g.pos, g.quat)
                _urdf_geometry(el, g)
        for s in body.sites:
            ET.SubElement(robot, "link", name=s.name)
            j = ET.SubElement(robot, "joint", name=f"{s.name}_fixed", type="fixed")
            _origin(j, s.pos, s.quat)
            ET.SubElement(j, "parent", link=body.name)
            ET.SubElement(j, "child", link=s.name)
        for child in body.children:
            add_link(child)
            if child.joint is None:
                j = ET.SubElement(robot, "joint", name=f"{child.name}_fixed", type="fixed")
            else:
                j = ET.SubElement(robot, "joint", name=child.joint.name, type="revolute")
            _origin(j, child.pos, child.quat)
            ET.SubElement(j, "parent", link=body.name)
            ET.SubElement(j, "child", link=child.name)
            if child.joint is not None:
                jt = child.joint
                ET.SubElement(j, "axis", xyz=_fmt(jt.axis))
                ET.SubElement(j, "limit", lower=f"{jt.range_rad[0]:.12g}",
                              upper=f"{jt.range_rad[1]:.12g}", effort="10", velocity="5")
                if jt.damping or jt.frictionloss:
                    ET.SubElement(j, "dynamics", damping=f"{jt.damping:.12g}",
                                  friction=f"{jt.frictionloss:.12g}")
                if jt.name in mimic:
                    leader, ratio = mimic[jt.name]
                    ET.SubElement(j, "mimic", joint=leader, multiplier=f"{ratio:.12g}",
                                  offset="0")

    add_link(root)
    return '<?xml version="1.0"?>\n' + indent_xml(robot)
