"""KUKA LBR iiwa 14 R820 from its public kinematics, generated as a `tree.Body`.

All link frames are parallel to the base frame at q = 0 (the arm stands straight up, the
"candle" pose). Joint axes: A1, A3, A5, A7 about +z; A2 and A6 about +y; A4 about -y, so the
usual ready pose (0, 0.6, 0, -1.75, 0, 1.0, 0) leans forward with the elbow up and the flange
pointing down. Link offsets along z [m]: base->A1 0.1575, A1->A2 0.2025, A2->A3 0.2045,
A3->A4 0.2155, A4->A5 0.1845, A5->A6 0.2155, A6->A7 0.081, A7->flange 0.045: the flange is
1.306 m above the base at q = 0.

Link masses are the widely used iiwa_stack values (22.5 kg in total; the real arm weighs about
30 kg, the difference sits in the base); visual/collision geometry is cylinders in KUKA
orange and grey.
"""

from __future__ import annotations

import math

from common.models.tree import (
    CONTYPE_ARM,
    CONTYPE_WORLD,
    Z_TO_Y_QUAT,
    Body,
    Geom,
    Joint,
    Site,
    capsule_z,
)

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"iiwa_joint_{i}" for i in range(1, 8))
ARM_ACTUATOR_NAMES: tuple[str, ...] = ARM_JOINT_NAMES
FLANGE_SITE = "iiwa_flange"
ARM_ROOT_BODY = "iiwa_link_0"

LINK_OFFSETS_M = (0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081)
FLANGE_OFFSET_M = 0.045
FLANGE_HEIGHT_AT_ZERO_M = sum(LINK_OFFSETS_M) + FLANGE_OFFSET_M  # 1.306

ARM_JOINT_LIMITS_DEG = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0)
ARM_VELOCITY_LIMITS_DEG_S = (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0)
ARM_TORQUE_LIMITS_NM = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)
ARM_JOINT_LIMITS_RAD = tuple(math.radians(d) for d in ARM_JOINT_LIMITS_DEG)
ARM_VELOCITY_LIMITS_RAD_S = tuple(math.radians(d) for d in ARM_VELOCITY_LIMITS_DEG_S)
_AXES = ((0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1))

# Link masses [kg], centres of mass in the link frame [m], principal inertias [kg m^2].
_MASS_KG = (5.0, 4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3)
_COM_M = ((-0.1, 0.0, 0.07), (0.0, -0.03, 0.12), (0.0, 0.035, 0.06), (0.0, 0.03, 0.13),
          (0.0, 0.067, 0.034), (0.0, 0.021, 0.076), (0.0, 0.0006, 0.0004), (0.0, 0.0, 0.02))
_INERTIA = ((0.05, 0.06, 0.03), (0.1, 0.09, 0.02), (0.05, 0.018, 0.044), (0.08, 0.075, 0.01),
            (0.03, 0.01, 0.029), (0.02, 0.018, 0.005), (0.005, 0.0036, 0.0047),
            (0.001, 0.001, 0.001))

# Position servos: kp [N m/rad], kv [N m s/rad]; rotor armature [kg m^2] and joint damping.
# Gravity is compensated through MuJoCo's body gravcomp (the real controller does the same),
# so kp only has to fight inertia; kv about critical damping with the armature included.
# Tuned on a 0.3 rad sinusoid at half the speed limit (max tracking error ~13 mrad, 6 %
# overshoot on a step) with MuJoCo's discrete integrator, which treats kp and kv implicitly.
ARM_KP = (48000.0, 48000.0, 24000.0, 24000.0, 9600.0, 6400.0, 4000.0)
ARM_KV = (600.0, 600.0, 250.0, 250.0, 87.5, 55.0, 30.0)
ARM_ARMATURE = (0.6, 0.6, 0.3, 0.3, 0.12, 0.08, 0.05)
ARM_DAMPING = (2.0, 2.0, 1.0, 1.0, 0.5, 0.3, 0.2)

_ORANGE = (0.96, 0.45, 0.05, 1.0)
_GREY = (0.62, 0.63, 0.66, 1.0)
_DARK = (0.22, 0.23, 0.25, 1.0)


def _arm_geom(g: Geom) -> Geom:
    g.contype = CONTYPE_ARM
    g.conaffinity = CONTYPE_WORLD
    return g


def _housing(name: str, z_m: float, radius_m: float, half_m: float, rgba=_GREY) -> Geom:
    """Joint housing across the link (axis y) at height z: a cylinder with rounded (sphere-cap)
    ends, like the iiwa's domed joint covers."""
    return _arm_geom(Geom(name, "capsule", (radius_m, max(half_m - 0.6 * radius_m, 0.01)),
                          pos=(0.0, 0.0, z_m), quat=Z_TO_Y_QUAT, rgba=rgba))


def _ring(name: str, z_m: float, radius_m: float, rgba=_DARK) -> Geom:
    """Thin visual ring marking a roll joint (no collision)."""
    return Geom(name, "cylinder", (radius_m, 0.006), pos=(0.0, 0.0, z_m), rgba=rgba,
                contype=0, conaffinity=0, group=1)


def _link_geoms(i: int) -> list[Geom]:
    """Geometry of link i (0 = base) in its own frame (origin at joint i)."""
    L = LINK_OFFSETS_M
    n = f"iiwa_link_{i}"
    if i == 0:
        return [_arm_geom(capsule_z(f"{n}_geom", 0.0, 0.13, 0.115, kind="cylinder",
                                    rgba=_GREY)),
                _arm_geom(Geom(f"{n}_foot", "box", (0.13, 0.13, 0.012), pos=(-0.02, 0, 0.012),
                               rgba=_DARK)),
                _ring(f"{n}_ring", L[0] - 0.008, 0.1)]
    if i == 1:  # roll link from A1 up to the A2 housing
        return [_arm_geom(capsule_z(f"{n}_geom", 0.02, 0.15, 0.095, kind="cylinder",
                                    rgba=_ORANGE)),
                _housing(f"{n}_housing", L[1], 0.095, 0.085, _ORANGE)]
    if i == 2:  # pitch link: housing at A2, body up to A3
        return [_housing(f"{n}_housing", 0.0, 0.092, 0.07),
                _arm_geom(capsule_z(f"{n}_geom", 0.03, L[2] - 0.02, 0.085, kind="cylinder",
                                    rgba=_GREY)),
                _ring(f"{n}_ring", L[2] - 0.012, 0.08)]
    if i == 3:
        return [_arm_geom(capsule_z(f"{n}_geom", 0.0, 0.14, 0.085, kind="cylinder",
                                    rgba=_ORANGE)),
                _housing(f"{n}_housing", L[3], 0.085, 0.08, _ORANGE)]
    if i == 4:
        return [_housing(f"{n}_housing", 0.0, 0.082, 0.066),
                _arm_geom(capsule_z(f"{n}_geom", 0.03, L[4] - 0.015, 0.075, kind="cylinder",
                                    rgba=_GREY)),
                _ring(f"{n}_ring", L[4] - 0.01, 0.072)]
    if i == 5:
        return [_arm_geom(capsule_z(f"{n}_geom", 0.0, 0.14, 0.075, kind="cylinder",
                                    rgba=_ORANGE)),
                _housing(f"{n}_housing", L[5], 0.072, 0.072, _ORANGE)]
    if i == 6:
        return [_housing(f"{n}_housing", 0.0, 0.07, 0.06),
                _arm_geom(capsule_z(f"{n}_geom", 0.0, L[6] - 0.005, 0.062, kind="cylinder",
                                    rgba=_GREY))]
    return [_arm_geom(capsule_z(f"{n}_geom", 0.0, FLANGE_OFFSET_M, 0.045, kind="cylinder",
                                rgba=_DARK)),
            _ring(f"{n}_ring", 0.004, 0.05, _GREY)]


def build_iiwa(flange_child: Body | None = None, gravcomp: float = 1.0) -> Body:
    """The arm's body tree rooted at `iiwa_link_0` (pose left to the caller).

    `flange_child`, if given, is attached to link 7 (its own pos/quat is relative to the
    link-7 frame; use `FLANGE_OFFSET_M` along z for the flange).
    """
    links = [Body(ARM_ROOT_BODY, mass_kg=_MASS_KG[0], com=_COM_M[0], inertia_diag=_INERTIA[0],
                  geoms=_link_geoms(0))]
    for i in range(1, 8):
        joint = Joint(ARM_JOINT_NAMES[i - 1], _AXES[i - 1],
                      (-ARM_JOINT_LIMITS_RAD[i - 1], ARM_JOINT_LIMITS_RAD[i - 1]),
                      armature=ARM_ARMATURE[i - 1], damping=ARM_DAMPING[i - 1])
        link = Body(f"iiwa_link_{i}", pos=(0.0, 0.0, LINK_OFFSETS_M[i - 1]), joint=joint,
                    mass_kg=_MASS_KG[i], com=_COM_M[i], inertia_diag=_INERTIA[i],
                    geoms=_link_geoms(i), gravcomp=gravcomp)
        links[-1].children.append(link)
        links.append(link)
    links[-1].sites.append(Site(FLANGE_SITE, pos=(0.0, 0.0, FLANGE_OFFSET_M)))
    if flange_child is not None:
        links[-1].children.append(flange_child)
    return links[0]


def contact_excludes() -> list[tuple[str, str]]:
    """Arm geoms use their own collision bit and never collide with each other; the hand's
    mount overlaps link 6's housing at some wrist angles only through link 7 (parent)."""
    return [("iiwa_link_6", "hand_mount")]
