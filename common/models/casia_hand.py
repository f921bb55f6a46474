"""CASIA-like right hand (25 joints, 21 actuators), generated as a `tree.Body`.

Hand frame (`hand_base`, and the palm at zero wrist angles): x toward the middle finger,
y toward the thumb, z out of the back of the hand (the palm faces -z). The wrist joints sit
`WRIST_OFFSET_M` in front of `hand_base` (the mount frame at the arm's flange).

Joint sign conventions (all hinge, rad):
- flexion joints (`*_mcp_flex`, `*_pip`, `*_dip`, thumb flexions): positive curls toward the palm;
- `*_mcp_abd`: rotation about the palm normal, positive toward the thumb (radial) for every
  finger, as in `common.human.hand` (so index spreads with +, ring and little with -);
- `palm_ring`, `palm_little`: positive cups the palm (ring/little metacarpals fold toward -z);
- `thumb_cmc_rot`: positive swings the thumb from the palm plane in front of the palm (opposition);
- `wrist_pitch`: positive flexes the hand toward the palm; `wrist_yaw`: positive toward the thumb.

The four DIP joints have no actuator; MuJoCo couples them to their PIP with an equality
constraint `dip = DIP_PIP_COUPLING * pip`. Mappers use the same constant.

Sizes are about 1.5x an adult hand: palm 0.126 m wide, middle finger 0.141 m.
"""

from __future__ import annotations

import math

import numpy as np

from common.models.tree import (
    Body,
    Geom,
    Joint,
    Site,
    box_inertia,
    capsule_x,
    cylinder_inertia,
    quat_axis_angle,
    quat_from_matrix,
)

DIP_PIP_COUPLING = 0.75  # dip = DIP_PIP_COUPLING * pip on the four fingers (equality constraint)

FINGERS = ("index", "middle", "ring", "little")
DIGITS = ("thumb",) + FINGERS

HAND_JOINT_NAMES: tuple[str, ...] = (
    "wrist_pitch", "wrist_yaw",
    "palm_ring", "palm_little",
    "thumb_cmc_rot", "thumb_cmc_flex", "thumb_mcp_abd", "thumb_mcp_flex", "thumb_ip",
    "index_mcp_abd", "index_mcp_flex", "index_pip", "index_dip",
    "middle_mcp_abd", "middle_mcp_flex", "middle_pip", "middle_dip",
    "ring_mcp_abd", "ring_mcp_flex", "ring_pip", "ring_dip",
    "little_mcp_abd", "little_mcp_flex", "little_pip", "little_dip",
)
WRIST_JOINT_NAMES: tuple[str, ...] = HAND_JOINT_NAMES[:2]
# The 23 joints the hand mapper owns (HandTarget.q_rad order).
HAND_MAPPER_JOINT_NAMES: tuple[str, ...] = HAND_JOINT_NAMES[2:]
COUPLED_JOINTS: dict[str, str] = {f"{f}_dip": f"{f}_pip" for f in FINGERS}  # follower: leader
HAND_ACTUATED_JOINT_NAMES: tuple[str, ...] = tuple(
    j for j in HAND_JOINT_NAMES if j not in COUPLED_JOINTS)
# Actuators are named after the joint they drive (MuJoCo keeps separate name spaces).
HAND_ACTUATOR_NAMES: tuple[str, ...] = HAND_ACTUATED_JOINT_NAMES

TIP_SITE_NAMES: tuple[str, ...] = tuple(f"{d}_tip" for d in DIGITS)
HAND_SITE_NAMES: tuple[str, ...] = TIP_SITE_NAMES + ("palm_center", "hand_base")
#: The ``palm_center`` site in the palm body (= the mapping's robot wrist) frame [m]: the centre
#: of the palm's inner face, what an operator watching the robot hand aims with.
PALM_CENTER_POS_M: tuple[float, float, float] = (0.085, 0.0, -0.021)
DISTAL_BODY_NAMES: tuple[str, ...] = tuple(f"{d}_distal" for d in DIGITS)
HAND_ROOT_BODY = "hand_mount"  # body; the site on its origin is `hand_base`

WRIST_OFFSET_M = 0.045  # hand_base -> wrist joint centre along hand x

# Joint limits [rad], anthropomorphic (Hume et al. style active ranges, a little narrowed).
_RANGES: dict[str, tuple[float, float]] = {
    "wrist_pitch": (-1.05, 1.05),
    "wrist_yaw": (-0.52, 0.35),
    "palm_ring": (0.0, 0.30),
    "palm_little": (0.0, 0.45),
    "thumb_cmc_rot": (0.0, 1.75),
    "thumb_cmc_flex": (-0.30, 1.05),
    "thumb_mcp_abd": (-0.35, 0.35),
    "thumb_mcp_flex": (-0.20, 1.10),
    "thumb_ip": (-0.30, 1.40),
}
_ABD_RANGES = {"index": (-0.20, 0.35), "middle": (-0.30, 0.30), "ring": (-0.30, 0.20),
               "little": (-0.40, 0.20)}
for _f in FINGERS:
    _RANGES[f"{_f}_mcp_abd"] = _ABD_RANGES[_f]
    _RANGES[f"{_f}_mcp_flex"] = (-0.35, 1.60)
    _RANGES[f"{_f}_pip"] = (0.0, 1.75)
    # Slightly wider than DIP_PIP_COUPLING * pip so the limit never fights the coupling.
    _RANGES[f"{_f}_dip"] = (-0.05, 1.40)
HAND_JOINT_RANGES_RAD: dict[str, tuple[float, float]] = dict(_RANGES)

# Finger geometry in the palm frame: MCP position [m], base yaw [rad], phalanx lengths [m],
# radius [m]. Human values (Buchholz et al. proportions) scaled by 1.5.
_FINGER_MCP_M = {
    "index": (0.142, 0.048, 0.0),
    "middle": (0.147, 0.016, 0.0),
    "ring": (0.141, -0.016, 0.0),
    "little": (0.128, -0.047, 0.0),
}
_FINGER_YAW_RAD = {"index": 0.06, "middle": 0.0, "ring": -0.05, "little": -0.12}
FINGER_LENGTHS_M = {
    "index": (0.060, 0.036, 0.030),
    "middle": (0.067, 0.042, 0.032),
    "ring": (0.063, 0.040, 0.031),
    "little": (0.050, 0.030, 0.027),
    "thumb": (0.079, 0.056, 0.043),  # metacarpal, proximal, distal
}
_FINGER_RADIUS_M = {"index": 0.0125, "middle": 0.0128, "ring": 0.0122, "little": 0.011,
                    "thumb": 0.0135}
# Thumb CMC in the palm frame, rest direction of the metacarpal in the palm plane, and the
# axis of the opposition rotation (palm frame). Chosen by a small search over CMC position
# and thumb length for pad-to-pad pinches with every finger (see `opposition`).
_THUMB_CMC_M = (0.055, 0.052, -0.010)
_THUMB_REST_ANGLE_RAD = math.radians(50.0)
_THUMB_ROT_AXIS_PALM = (-1.0, 0.2, 0.0)

# Servo parameters per joint group: kp [N m/rad], kv [N m s/rad], torque limit [N m],
# armature [kg m^2], damping [N m s/rad]. Stiff enough that a 0.3 rad/s ramp lags by < 5 mrad
# (a geared finger drive tracks tightly); grip force is bounded by the torque limit.
_SERVO = {
    "wrist": (150.0, 3.0, 15.0, 0.02, 0.5),
    "palm": (20.0, 0.3, 3.0, 0.004, 0.05),
    "thumb_cmc": (20.0, 0.3, 3.0, 0.003, 0.05),
    "abd": (15.0, 0.2, 2.0, 0.002, 0.05),
    "flex": (20.0, 0.25, 2.5, 0.002, 0.05),
    "pip": (15.0, 0.18, 1.5, 0.0015, 0.05),
    "dip": (0.0, 0.0, 0.0, 0.001, 0.02),
}

_PALM_RGBA = (0.72, 0.73, 0.76, 1.0)
_LINK_RGBA = (0.30, 0.31, 0.34, 1.0)
_PAD_RGBA = (0.08, 0.08, 0.09, 1.0)
_JOINT_RGBA = (0.55, 0.56, 0.60, 1.0)
_PAD_FRICTION = (1.5, 0.02, 0.002)
_SKIN_FRICTION = (1.0, 0.01, 0.001)


def _servo_group(joint: str) -> str:
    if joint.startswith("wrist"):
        return "wrist"
    if joint.startswith("palm"):
        return "palm"
    if joint.startswith("thumb_cmc"):
        return "thumb_cmc"
    if joint.endswith("_abd"):
        return "abd"
    if joint.endswith("_dip"):
        return "dip"
    if joint.endswith("_pip") or joint == "thumb_ip":
        return "pip"
    return "flex"


def servo_params(joint: str) -> tuple[float, float, float]:
    """(kp [N m/rad], kv [N m s/rad], torque limit [N m]) of the position servo on `joint`."""
    kp, kv, tau, _, _ = _SERVO[_servo_group(joint)]
    return kp, kv, tau


def _joint(name: str, axis) -> Joint:
    _, _, _, armature, damping = _SERVO[_servo_group(name)]
    return Joint(name, tuple(float(a) for a in axis), _RANGES[name], armature=armature,
                 damping=damping)


def _phalanx(name: str, joint: Joint, pos, length_m: float, radius_m: float, mass_kg: float,
             tip: str | None, gravcomp: float) -> Body:
    """A phalanx along its body x axis; the distal one gets a pad and the tip site."""
    if tip is None:
        geoms = [capsule_x(f"{name}_geom", 0.0, length_m, radius_m, rgba=_LINK_RGBA,
                           friction=_SKIN_FRICTION)]
        sites = []
    else:
        # Round end of the distal capsule at the fingertip.
        geoms = [capsule_x(f"{name}_geom", 0.0, length_m - radius_m, radius_m, rgba=_LINK_RGBA,
                           friction=_SKIN_FRICTION)]
        # The pad: a capsule along the phalanx whose palmar line stands 1 mm proud of the
        # link and which stays inside the link's capsule grown by 1 mm (a flat box pad's
        # corners stuck out 3-4 mm sideways into the neighbouring finger).
        pad_r = 0.6 * radius_m
        pad_surface_z = -radius_m - 0.001
        pad = capsule_x(f"{tip}_pad", 0.28 * length_m, length_m - radius_m, pad_r,
                        rgba=_PAD_RGBA, friction=_PAD_FRICTION, condim=4)
        pad.pos = (pad.pos[0], 0.0, pad_surface_z + pad_r)
        geoms.append(pad)
        sites = [Site(tip, pos=(0.58 * length_m, 0.0, pad_surface_z))]
    return Body(name, pos=pos, joint=joint, mass_kg=mass_kg, com=(0.5 * length_m, 0.0, 0.0),
                inertia_diag=cylinder_inertia(mass_kg, radius_m, length_m, 0), geoms=geoms,
                sites=sites, gravcomp=gravcomp)


def _finger(f: str, mcp_pos, gravcomp: float) -> Body:
    L1, L2, L3 = FINGER_LENGTHS_M[f]
    r = _FINGER_RADIUS_M[f]
    distal = _phalanx(f"{f}_distal", _joint(f"{f}_dip", (0, 1, 0)), (L2, 0.0, 0.0), L3,
                      0.96 * r, 0.022, f"{f}_tip", gravcomp)
    middle = _phalanx(f"{f}_middle", _joint(f"{f}_pip", (0, 1, 0)), (L1, 0.0, 0.0), L2,
                      0.98 * r, 0.03, None, gravcomp)
    proximal = _phalanx(f"{f}_proximal", _joint(f"{f}_mcp_flex", (0, 1, 0)), (0.0, 0.0, 0.0),
                        L1, r, 0.05, None, gravcomp)
    middle.children.append(distal)
    proximal.children.append(middle)
    # Zero-length abduction link; its knuckle cylinder (axis z) is visual only.
    knuckle = Geom(f"{f}_knuckle", "cylinder", (0.6 * r, 1.05 * r), rgba=_JOINT_RGBA,
                   contype=0, conaffinity=0, group=1)
    return Body(f"{f}_base", pos=mcp_pos, quat=quat_axis_angle((0, 0, 1), _FINGER_YAW_RAD[f]),
                joint=_joint(f"{f}_mcp_abd", (0, 0, 1)), mass_kg=0.012,
                inertia_diag=(2e-6, 2e-6, 2e-6), geoms=[knuckle], children=[proximal],
                gravcomp=gravcomp)


def _thumb(cmc_pos, gravcomp: float) -> Body:
    Lm, Lp, Ld = FINGER_LENGTHS_M["thumb"]
    r = _FINGER_RADIUS_M["thumb"]
    a = _THUMB_REST_ANGLE_RAD
    # Thumb link frames: x along the thumb, y = flexion axis, -z = pad side. At zero angles the
    # thumb lies in the palm plane with its pad facing the index finger.
    x_l = np.array([math.cos(a), math.sin(a), 0.0])
    y_l = np.array([0.0, 0.0, -1.0])
    z_l = np.cross(x_l, y_l)
    R_palm_thumb = np.column_stack([x_l, y_l, z_l])
    rot_axis_local = R_palm_thumb.T @ np.asarray(_THUMB_ROT_AXIS_PALM, dtype=float)
    rot_axis_local /= np.linalg.norm(rot_axis_local)

    distal = _phalanx("thumb_distal", _joint("thumb_ip", (0, 1, 0)), (Lp, 0.0, 0.0), Ld,
                      0.97 * r, 0.025, "thumb_tip", gravcomp)
    proximal = _phalanx("thumb_proximal", _joint("thumb_mcp_flex", (0, 1, 0)), (0.0, 0.0, 0.0),
                        Lp, r, 0.04, None, gravcomp)
    proximal.children.append(distal)
    mcp = Body("thumb_mcp_link", pos=(Lm, 0.0, 0.0), joint=_joint("thumb_mcp_abd", (0, 0, 1)),
               mass_kg=0.01, inertia_diag=(2e-6, 2e-6, 2e-6), children=[proximal],
               geoms=[Geom("thumb_mcp_knuckle", "cylinder", (0.6 * r, 1.05 * r),
                           rgba=_JOINT_RGBA, contype=0, conaffinity=0, group=1)],
               gravcomp=gravcomp)
    metacarpal = _phalanx("thumb_metacarpal", _joint("thumb_cmc_flex", (0, 1, 0)),
                          (0.0, 0.0, 0.0), Lm, 1.12 * r, 0.08, None, gravcomp)
    metacarpal.children.append(mcp)
    return Body("thumb_base", pos=cmc_pos, quat=quat_from_matrix(R_palm_thumb),
                joint=_joint("thumb_cmc_rot", rot_axis_local), mass_kg=0.015,
                inertia_diag=(3e-6, 3e-6, 3e-6), children=[metacarpal], gravcomp=gravcomp)


def _palm_box(name: str, x0, x1, y0, y1, origin, z_half=0.021) -> Geom:
    """Box spanning palm-frame x0..x1, y0..y1, placed in a body whose origin is `origin`."""
    return Geom(name, "box", (0.5 * (x1 - x0), 0.5 * (y1 - y0), z_half),
                pos=(0.5 * (x0 + x1) - origin[0], 0.5 * (y0 + y1) - origin[1], -origin[2]),
                rgba=_PALM_RGBA, friction=_SKIN_FRICTION)


def build_hand(gravcomp: float = 1.0) -> Body:
    """The hand's body tree, rooted at the fixed mount body `hand_mount` (whose origin carries
    the `hand_base` site; pose left to the caller).

    `gravcomp` is MuJoCo's per-body gravity compensation (1 = the servos never fight gravity,
    as on the real hand whose finger drives are back-drive free).
    """
    fingers = {f: _finger(f, _FINGER_MCP_M[f], gravcomp) for f in FINGERS}

    ring_hinge = (0.02, -0.002, 0.0)
    little_hinge = (0.02, -0.033, 0.0)
    little_met = Body(
        "little_metacarpal", pos=tuple(lh - rh for lh, rh in zip(little_hinge, ring_hinge,
                                                                  strict=True)),
        joint=_joint("palm_little", (1, 0, 0)), mass_kg=0.05,
        com=(0.05, -0.014, 0.0), inertia_diag=box_inertia(0.05, (0.05, 0.014, 0.021)),
        geoms=[_palm_box("little_metacarpal_geom", 0.02, 0.118, -0.0625, -0.034, little_hinge)],
        gravcomp=gravcomp)
    lf = fingers["little"]
    lf.pos = tuple(p - h for p, h in zip(_FINGER_MCP_M["little"], little_hinge, strict=True))
    little_met.children.append(lf)

    ring_met = Body(
        "ring_metacarpal", pos=ring_hinge, joint=_joint("palm_ring", (1, 0, 0)), mass_kg=0.06,
        com=(0.055, -0.015, 0.0), inertia_diag=box_inertia(0.06, (0.055, 0.015, 0.021)),
        geoms=[_palm_box("ring_metacarpal_geom", 0.017, 0.131, -0.032, -0.003, ring_hinge)],
        children=[], gravcomp=gravcomp)
    rf = fingers["ring"]
    rf.pos = tuple(p - h for p, h in zip(_FINGER_MCP_M["ring"], ring_hinge, strict=True))
    ring_met.children += [rf, little_met]

    palm = Body(
        "palm", joint=_joint("wrist_yaw", (0, 0, 1)), mass_kg=0.45, com=(0.075, 0.02, 0.0),
        inertia_diag=box_inertia(0.45, (0.06, 0.04, 0.021)),
        geoms=[_palm_box("palm_geom", 0.012, 0.136, -0.0015, 0.064, (0, 0, 0)),
               Geom("palm_heel", "capsule", (0.02, 0.045), pos=(0.022, 0.0, -0.002),
                    quat=(math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0), rgba=_PALM_RGBA,
                    friction=_SKIN_FRICTION),
               # thenar eminence: the padded base of the thumb on the palm side
               Geom("palm_thenar", "ellipsoid", (0.042, 0.022, 0.008), pos=(0.052, 0.04, -0.019),
                    quat=quat_axis_angle((0, 0, 1), 0.6), rgba=_PALM_RGBA,
                    friction=_SKIN_FRICTION)],
        sites=[Site("palm_center", pos=PALM_CENTER_POS_M)],
        children=[fingers["index"], fingers["middle"], ring_met,
                  _thumb(_THUMB_CMC_M, gravcomp)],
        gravcomp=gravcomp)

    wrist = Body(
        "wrist_link", pos=(WRIST_OFFSET_M, 0.0, 0.0), joint=_joint("wrist_pitch", (0, 1, 0)),
        mass_kg=0.12, inertia_diag=cylinder_inertia(0.12, 0.022, 0.07, 1),
        geoms=[Geom("wrist_knuckle", "cylinder", (0.022, 0.034),
                    quat=(math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0), rgba=_JOINT_RGBA)],
        children=[palm], gravcomp=gravcomp)

    return Body(
        HAND_ROOT_BODY, mass_kg=0.2, com=(0.02, 0.0, 0.0),
        inertia_diag=cylinder_inertia(0.2, 0.04, 0.03, 0),
        geoms=[Geom("hand_mount_geom", "cylinder", (0.036, 0.014), pos=(0.016, 0.0, 0.0),
                    quat=(math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0), rgba=_JOINT_RGBA),
               Geom("hand_flange_plate", "cylinder", (0.05, 0.004),
                    pos=(0.004, 0.0, 0.0), quat=(math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0),
                    rgba=(0.2, 0.2, 0.22, 1.0))],
        sites=[Site("hand_base")],
        children=[wrist], gravcomp=gravcomp)


def contact_excludes() -> list[tuple[str, str]]:
    """Body pairs whose geoms overlap by construction and must not report self-contact.

    MuJoCo already skips parent/child pairs; these are grandparent pairs across the
    zero-length abduction/rotation links and the sibling metacarpals.
    """
    # hand_mount/wrist_link are parent and child, but MuJoCo does not filter that pair when
    # the mount is welded to the world (hand-only model), so it is listed too.
    pairs = [(HAND_ROOT_BODY, "wrist_link"), (HAND_ROOT_BODY, "palm"),
             ("palm", "thumb_metacarpal"),
             ("thumb_metacarpal", "thumb_proximal"), ("palm", "little_metacarpal")]
    for f in FINGERS:
        pairs.append(("palm", f"{f}_proximal"))
    pairs += [("ring_metacarpal", "ring_proximal"), ("little_metacarpal", "little_proximal"),
              ("ring_metacarpal", "little_proximal"), ("little_metacarpal", "ring_proximal"),
              ("ring_metacarpal", "middle_proximal")]
    # The wrist knuckle sits inside the palm heel, next to the metacarpals and the thumb base.
    pairs += [("wrist_link", b) for b in ("ring_metacarpal", "little_metacarpal",
                                          "thumb_metacarpal")]
    return pairs
