"""Grasp trials in MuJoCo (paper Fig. 6): one human grasp motion, mapped by one hand mapping mode,
executed by the simulated iiwa 14 + CASIA-like hand; success = lifted ≥ 5 cm and held ≥ 5 s.

A trial, all in simulated time and in-process (no zenoh):

1. The object stands on the table at a pose drawn from the trial's seed.
2. The operator places the robot hand: the wrist goes to where the object sits in the
   operator's own grip, scaled by the mapping's size ratio α (eq 2) — the object's grasp
   point in the human wrist frame, times α, in the robot wrist frame — plus a placement error
   drawn from the seed. The arm reaches a pre-grasp pose, then moves in (joint-space
   interpolation between IK waypoints).
3. The human hand closes to the grasp pose, with a per-trial joint bias and per-frame tremor
   from the seed: pinch and tripod from the open hand with the thumb turned into opposition
   to the fingertips together; a power grasp from a preshape (hand opened 5 cm wider than the
   object, thumb opposed) to 1 cm past the diameter at which the operator's skin touches the
   object. Both preshapes are formed from the open hand before the approach.
   Every frame goes through the mapper under test; the robot hand's position servos track
   the mapped joints (rate-limited to the joints' max speeds).
4. The arm lifts the hand 10 cm and holds for 5.5 s.

Only the mapping mode differs between the methods: the same seed gives the same object pose,
the same placement and the same human motion. The criterion is
``common.sim.tasks``' (``LIFT_HEIGHT_M``, ``HOLD_S``), applied to the object's free-body height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import mujoco
import numpy as np

from common.force import ForceLawParams, force_law_n
from common.human.hand import DOF_NAMES, FINGERS, TIP_KEYPOINTS, HandModel, default_hand
from common.human.preshape import open_thumb_opposed
from common.models.robot import (
    ARM_ACTUATOR_NAMES,
    ARM_JOINT_NAMES,
    COUPLED_JOINTS,
    DIP_PIP_COUPLING,
    HAND_ACTUATOR_NAMES,
    joint_limits_rad,
    mj_actuator_index,
    mj_qpos_index,
    velocity_limits_rad_s,
)
from common.models.scene import DEFORMABLE_OBJECTS, load_scene_mujoco
from common.models.sensing import HandContactSensor
from common.sim.grasp_specs import GRASP_SPECS, GraspSpec
from common.sim.tasks import HOLD_S, LIFT_HEIGHT_M

__all__ = [
    "GRASP_SPECS",
    "MODES",
    "MODE_VARIANTS",
    "GraspSpec",
    "GraspTrialRunner",
    "TrialConfig",
    "TrialResult",
    "human_grasp_frame",
    "human_grasp_motion",
    "power_contact_diameter_m",
    "power_skin_clearance_m",
    "top_grasp_rotation",
]

MODES: tuple[str, ...] = ("hybrid", "direct_joint", "direct_cartesian")
# The digit (index into FINGERS, thumb ... little) each human DoF belongs to.
_DOF_INDEX = np.arange(len(DOF_NAMES))
_DIGIT_OF_DOF = np.array([FINGERS.index(name.split("_")[0]) for name in DOF_NAMES])
#: Sensitivity variants (not the paper's methods): name -> (mode, S1 pinch projection enter
#: distance [m]). eq 2's threshold ε is not given in the paper; 0.015 m instead of the
#: mapping file's value shows how much the hybrid power grasps depend on it.
MODE_VARIANTS: dict[str, tuple[str, float]] = {"hybrid_s1_15mm": ("hybrid", 0.015)}
PALM_BODY = "palm"  # its frame is the robot wrist frame the hand mapping uses (wrist at 0)


@dataclass(frozen=True)
class TrialConfig:
    """Timing [s], motion [m] and noise of a trial; defaults are the benchmark's."""

    alpha: float = 1.5  # eq 2 robot/human size ratio, used by the operator to place the hand
    nominal_xy_m: tuple[float, float] = (0.56, 0.0)
    object_xy_noise_m: float = 0.015  # uniform ± per axis
    object_yaw_noise_rad: float = 0.3  # uniform ±
    place_pos_noise_m: float = 0.004  # operator placement error, Gaussian σ per axis
    place_yaw_noise_rad: float = math.radians(3.0)  # Gaussian σ
    power_preshape_m: float = 0.05  # power grasp: start aperture over contact (diameter) [m]
    # Time to form the preshape from the open hand. It is formed during the reach, before the
    # pre-grasp pose (in reach-to-grasp the aperture peaks about two thirds into the reach;
    # the pre-grasp is the reach's last few cm), so its frames are mapped before the approach.
    preshape_s: float = 0.4
    # Pinch and tripod: the hand arrives open with the thumb already turned into opposition
    # (its first DoF at the grasp's), as people turn it during the reach. Closing from the
    # flat hand swings the thumb in across the palm, at right angles to the fingers, so the
    # two met a block on adjacent faces and squeezed it out sideways.
    precision_thumb_opposed: bool = True
    finger_bias_rad: float = 0.04  # per-DoF constant bias of the operator's grasp, σ
    tremor_rad: float = 0.005  # per-frame noise, σ
    pregrasp_m: float = 0.07  # pre-grasp distance back along the approach
    # Side (power) grasps: the pre-grasp also sits this far toward the wrist along the fingers
    # [m], so the hand comes in diagonally and the object enters the opening between the
    # opposed thumb and the fingertips from the fingertips' side. Straight along the palm
    # normal, the robot thumb of the preshape (at its joint limits, reaching 13.5 cm in front
    # of the palm) already overlaps the object's near edge at the pre-grasp: the trial started
    # with the thumb inside the object and the contact solver knocked tall objects over.
    pregrasp_back_m: float = 0.02
    lift_m: float = 0.10
    approach_s: float = 0.8
    close_s: float = 1.2
    settle_s: float = 0.3
    lift_s: float = 1.0
    hold_s: float = HOLD_S + 0.5
    frame_rate_hz: float = 50.0  # human frames through the mapper
    control_dt_s: float = 0.01  # servo set-point update period
    lift_threshold_m: float = LIFT_HEIGHT_M
    hold_required_s: float = HOLD_S
    feedback_threshold_n: float = 1.2  # felt force that ends the closure (OperatorParams)
    feedback_squeeze_frames: int = 3  # frames of closure past that point


class TrialResult(NamedTuple):
    """Outcome of one trial."""

    spec: str
    grasp: str
    mode: str
    seed: int
    success: bool
    max_lift_m: float  # largest rise of the object above its rest height
    hold_s: float  # longest unbroken time lifted ≥ the threshold
    final_lift_m: float
    tips_in_contact: int  # fingertips touching the object at the end of the closure
    ik_error_m: float  # worst arm IK position error over the waypoints
    map_ms: float  # mean mapping time per frame
    deformation: float = 0.0  # deformables: largest relative shape change (``_Scene``)
    felt_force_max_n: float = 0.0  # with feedback: strongest eq 9 force the operator felt
    pinch_vectors: int = -1  # hybrid: S1 (thumb -> finger) vectors projected (eq 2 "pinch")
    # at the last mapped frame; -1 for modes without projection
    start_overlap_m: float = 0.0  # deepest hand-object penetration at the pre-grasp [m]
    # (0: the approach starts clear of the object)


# ---------------------------------------------------------------------------------------------
# The human side.


class HumanMotion(NamedTuple):
    q20_rad: np.ndarray  # (n, 20) the closing motion, open -> grasp
    keypoints_m: np.ndarray  # (n, 21, 3) wrist frame
    grasp_point_m: np.ndarray  # (3,) where the object sits in the operator's grip
    grasp_dir: np.ndarray  # (3,) unit closing direction (thumb -> fingers; power: palm normal)
    n_reach: int = 0  # leading frames (open -> preshape) made before the approach starts


FINGER_THICKNESS_M = 0.018  # human finger: keypoints lie on the bone axis, skin ~9 mm off it
# Finger and thumb bones (keypoint pairs) that wrap the object in a power grasp.
_POWER_BONES = ((5, 6), (6, 7), (7, 8), (9, 10), (10, 11), (11, 12), (13, 14), (14, 15),
                (15, 16), (17, 18), (18, 19), (19, 20), (2, 3), (3, 4))


def _power_axis_xz_m(hand: HandModel, diameter_m: float) -> np.ndarray:
    """(x, z) [m] of the axis of ``HandModel.power_grasp(diameter_m)``'s cylinder (along y at
    the middle MCP, palm touching it), wrist frame."""
    return np.array([float(hand.shape.base_pos_m[2][0]) - 0.005, -(0.5 * diameter_m + 0.012)])


def power_skin_clearance_m(hand: HandModel, diameter_m: float) -> float:
    """Radius [m] of the largest cylinder, on the axis of ``power_grasp(diameter_m)``, that the
    finger and thumb bones clear with their skin (FINGER_THICKNESS_M / 2 off the bone axis).

    ``power_grasp`` puts the joint keypoints on a circle; the straight bones between them are
    chords that dip inside it (the proximal phalanx most), so the skin closes on a smaller
    cylinder than the keypoints suggest: about 1.3 cm less in diameter.
    """
    kp = hand.keypoints_m(hand.power_grasp(diameter_m))[:, [0, 2]]
    ax = _power_axis_xz_m(hand, diameter_m)
    a = kp[[b[0] for b in _POWER_BONES]]
    b = kp[[b[1] for b in _POWER_BONES]]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", ax - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    dist = np.linalg.norm(a + t[:, None] * ab - ax, axis=1)
    return float(dist.min()) - 0.5 * FINGER_THICKNESS_M


# (id(hand), diameter) -> (hand, contact diameter [m]); the hand is kept so that its id
# cannot be reused by another HandModel while the entry lives (HandModel is not hashable).
_CONTACT_CACHE: dict[tuple[int, float], tuple[HandModel, float]] = {}


def power_contact_diameter_m(hand: HandModel, object_diameter_m: float) -> float:
    """The ``power_grasp`` diameter [m] at which the operator's skin first touches a cylinder
    of ``object_diameter_m`` (bisection on ``power_skin_clearance_m``, which grows with it)."""
    key = (id(hand), round(object_diameter_m, 5))
    if key not in _CONTACT_CACHE:
        lo, hi = object_diameter_m, 0.15
        for _ in range(14):  # 0.15 m / 2^14: under 0.01 mm
            mid = 0.5 * (lo + hi)
            if 2.0 * power_skin_clearance_m(hand, mid) >= object_diameter_m:
                hi = mid
            else:
                lo = mid
        _CONTACT_CACHE[key] = (hand, hi)
    return _CONTACT_CACHE[key][1]


def _final_pose(hand: HandModel, spec: GraspSpec, alpha: float = 1.5) -> np.ndarray:
    if spec.human_pose == "power":
        d_contact = power_contact_diameter_m(hand, spec.width_m / alpha)
        return hand.power_grasp(max(0.005, d_contact - spec.squeeze_m))
    return hand.pose(spec.human_pose)


def _start_pose(hand: HandModel, spec: GraspSpec, cfg: TrialConfig) -> np.ndarray:
    """The hand as it arrives: preshaped for the grasp, or open flat when the preshape is off.

    A person reaching for a bottle opens the hand wider than the bottle, thumb already
    opposed (reach-to-grasp: the aperture peaks above the object's size before contact), then
    closes. Closing from the flat hand instead would swing the thumb through the object.
    Pinch and tripod: the open hand with the thumb's opposition (its first DoF) as in the
    grasp (``precision_thumb_opposed``).
    """
    q_open = hand.pose("open")
    if spec.human_pose != "power":
        if not cfg.precision_thumb_opposed:
            return q_open
        return open_thumb_opposed(hand, _final_pose(hand, spec, cfg.alpha))
    if cfg.power_preshape_m <= 0.0:
        return q_open
    d_contact = power_contact_diameter_m(hand, spec.width_m / cfg.alpha)
    return hand.power_grasp(min(0.15, d_contact + cfg.power_preshape_m))


def human_grasp_frame(hand: HandModel, spec: GraspSpec, alpha: float = 1.5,
                      cfg: TrialConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Where the object sits in the operator's grip: (point [m], closing direction) in the
    human wrist frame, for an object ``spec.width_m / alpha`` wide at human scale.

    Precision: along the noise-free closing motion (from ``cfg``'s preshape, default
    ``TrialConfig()``'s), the first instant the thumb pad and the opposing pad(s) are one
    object width apart; the point is midway between them and the
    direction runs from the thumb to the finger(s). Power: the axis of the cylinder the human
    power grasp wraps (``HandModel.power_grasp``), direction along the palm normal.
    """
    w_h = spec.width_m / alpha
    if spec.human_pose == "power":
        # The axis of the wrap at the moment the skin touches the object (not of a wrap of the
        # object's own diameter, whose bones would cut into it).
        d_contact = power_contact_diameter_m(hand, w_h)
        kp = hand.keypoints_m(hand.power_grasp(d_contact))
        x, z = _power_axis_xz_m(hand, d_contact)
        y = float(np.mean(kp[[5, 9, 13, 17], 1]))
        return np.array([x, y, z]), np.array([0.0, 0.0, -1.0])
    cfg = replace(cfg or TrialConfig(), alpha=alpha)
    q_start, q_end = _start_pose(hand, spec, cfg), _final_pose(hand, spec, alpha)
    s = np.linspace(0.0, 1.0, 201)[:, None]
    kp = hand.keypoints_m(q_start + s * (q_end - q_start))
    thumb = kp[:, TIP_KEYPOINTS["thumb"]]
    if spec.human_pose == "tripod":
        other = 0.5 * (kp[:, TIP_KEYPOINTS["index"]] + kp[:, TIP_KEYPOINTS["middle"]])
    else:
        other = kp[:, TIP_KEYPOINTS[spec.human_pose.removeprefix("pinch_")]]
    gap = np.linalg.norm(other - thumb, axis=1) - FINGER_THICKNESS_M
    k = int(np.argmax(gap <= w_h)) if np.any(gap <= w_h) else len(gap) - 1
    direction = other[k] - thumb[k]
    return 0.5 * (thumb[k] + other[k]), direction / np.linalg.norm(direction)


def _smoothstep(x: np.ndarray) -> np.ndarray:
    """0 -> 1 with zero slope at both ends (a person starts and ends a motion slowly)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def human_grasp_motion(spec: GraspSpec, cfg: TrialConfig, rng: np.random.Generator,
                       hand: HandModel | None = None) -> HumanMotion:
    """The operator's hand motion for ``spec``, plus noise: (power) open -> preshape while the
    arm reaches in, then the closure -> grasp with its squeeze.

    The final pose is the named pinch/tripod (fingertips together: past contact for any object
    between them) or a power grasp closed ``squeeze_m`` past the diameter at which the skin
    touches the object (``power_contact_diameter_m``). Pinch and tripod start from the open
    hand with the thumb opposed, power grasps from a preshape ``power_preshape_m`` wider than
    contact (``_start_pose``); the preshape is formed from the open hand before the arm's
    approach (``HumanMotion.n_reach`` frames).
    """
    hand = hand or default_hand()
    q_end = _final_pose(hand, spec, cfg.alpha)
    q_open = hand.pose("open")
    q_start = _start_pose(hand, spec, cfg)
    n_reach = 0 if np.array_equal(q_start, q_open) else int(round(
        cfg.preshape_s * cfg.frame_rate_hz))
    n = max(2, int(round(cfg.close_s * cfg.frame_rate_hz)) + 1)
    s = _smoothstep(np.linspace(0.0, 1.0, n))[:, None]
    q = q_start + s * (q_end - q_start) + s * rng.normal(0.0, cfg.finger_bias_rad, 20)
    if n_reach:
        r = _smoothstep(np.linspace(0.0, 1.0, n_reach + 1))[:-1, None]
        q = np.concatenate([q_open + r * (q_start - q_open), q])
    q = hand.clamp(q + rng.normal(0.0, cfg.tremor_rad, q.shape))
    point, direction = human_grasp_frame(hand, spec, cfg.alpha, cfg)
    return HumanMotion(q, hand.keypoints_m(q), point, direction, n_reach)


# ---------------------------------------------------------------------------------------------
# The arm: damped least squares IK on the palm frame.


class ArmIK:
    """Position + orientation IK of the palm body over the 7 arm joints (wrist held at 0)."""

    # Seeds: flange forward-down and forward-level, elbow up, both wrist turns.
    SEEDS = (
        (0.0, 0.7, 0.0, -1.4, 0.0, -0.9, 0.0),
        (0.0, 0.6, 0.0, -1.6, 0.0, 1.0, 0.0),
        (0.0, 0.9, 0.0, -1.2, 1.57, 1.2, 0.0),
        (0.0, 0.9, 0.0, -1.2, -1.57, 1.2, 0.0),
        (0.3, 0.8, 0.0, -1.5, 0.0, -0.5, 1.57),
        (-0.3, 0.8, 0.0, -1.5, 0.0, -0.5, -1.57),
    )

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.qi = mj_qpos_index(model, ARM_JOINT_NAMES)
        self.dof = np.array([model.jnt_dofadr[model.joint(n).id] for n in ARM_JOINT_NAMES])
        self.body = model.body(PALM_BODY).id
        lo, hi = joint_limits_rad(ARM_JOINT_NAMES)
        self.lo, self.hi = lo + 0.02, hi - 0.02
        self._jp = np.zeros((3, model.nv))
        self._jr = np.zeros((3, model.nv))

    def solve(self, pos_m: np.ndarray, rot: np.ndarray, q0: np.ndarray | None = None,
              iters: int = 200) -> tuple[np.ndarray, float, float]:
        """Arm q [rad] putting the palm frame at ``pos_m`` with axes ``rot`` (world).

        Returns (q7, position error [m], rotation error [rad]); tries the seeds when no
        ``q0`` is given (or it does not converge) and keeps the best.
        """
        best = (None, np.inf, np.inf)
        if q0 is not None:
            # Continuing a path: stay on the same IK branch whenever it is good enough.
            best = self._dls(pos_m, rot, np.asarray(q0, float), 2 * iters)
            if best[1] < 5e-3 and best[2] < 5e-2:  # a few mm: well within operator error
                return best
        for seed in (np.array(s) for s in self.SEEDS):
            q, ep, er = self._dls(pos_m, rot, seed, iters)
            if ep + 0.1 * er < best[1] + 0.1 * best[2]:
                best = (q, ep, er)
            if ep < 1e-4 and er < 1e-3:
                return best
        rng = np.random.default_rng(0)  # deterministic restarts for awkward targets
        for _ in range(20):
            q, ep, er = self._dls(pos_m, rot, 0.7 * rng.uniform(self.lo, self.hi), iters)
            if ep + 0.1 * er < best[1] + 0.1 * best[2]:
                best = (q, ep, er)
            if ep < 1e-4 and er < 1e-3:
                break
        return best

    def _dls(self, pos_m, rot, q, iters):
        m, d = self.model, self.data
        q = np.clip(q.copy(), self.lo, self.hi)
        ep = er = np.inf
        for _ in range(iters):
            d.qpos[:] = 0.0
            d.qpos[self.qi] = q
            mujoco.mj_kinematics(m, d)
            e_p = pos_m - d.xpos[self.body]
            R = d.xmat[self.body].reshape(3, 3)
            e_r = 0.5 * (np.cross(R[:, 0], rot[:, 0]) + np.cross(R[:, 1], rot[:, 1])
                         + np.cross(R[:, 2], rot[:, 2]))
            ep, er = float(np.linalg.norm(e_p)), float(np.linalg.norm(e_r))
            if ep < 1e-4 and er < 1e-3:
                break
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacBody(m, d, self._jp, self._jr, self.body)
            J = np.vstack([self._jp[:, self.dof], self._jr[:, self.dof]])
            e = np.concatenate([e_p, 0.5 * e_r])
            dq = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), e)
            n = float(np.linalg.norm(dq))
            if n > 0.3:
                dq *= 0.3 / n
            q = np.clip(q + dq, self.lo, self.hi)
        return q, ep, er


# ---------------------------------------------------------------------------------------------
# The trial runner.


def _top_rotation(psi: float, pitch: float) -> np.ndarray:
    cb, sb = math.cos(pitch), math.sin(pitch)
    h = np.array([math.cos(psi), math.sin(psi), 0.0])
    x = cb * h + np.array([0.0, 0.0, -sb])  # fingers forward, tipped down
    z = sb * h + np.array([0.0, 0.0, cb])  # palm (-z) facing down
    return np.column_stack([x, np.cross(z, x), z])


def top_grasp_rotation(close_dir_wrist: np.ndarray, obj_xy_m: np.ndarray, heading_rad: float,
                       pitch_rad: float, symmetry_rad: float) -> np.ndarray:
    """Hand axes (columns x, y, z; base/world frame) of a grasp from above: palm down, fingers
    tipped down ``pitch_rad`` [rad], turned about the vertical so that the closing direction
    ``close_dir_wrist`` (wrist frame) runs along ``heading_rad`` [rad] (across the object).

    The closing line has no sign (thumb on either side) and a symmetric object has several
    equivalent headings (``symmetry_rad`` apart: pi/2 for a block): of those, the one with
    the fingers pointing away from the robot base (at the origin of ``obj_xy_m`` [m]), as an
    operator standing behind it would.
    """
    d0 = _top_rotation(0.0, pitch_rad) @ np.asarray(close_dir_wrist, float)
    psi = heading_rad - math.atan2(d0[1], d0[0])
    radial = math.atan2(obj_xy_m[1], obj_xy_m[0])
    k = round((radial - psi) / symmetry_rad)
    return _top_rotation(psi + k * symmetry_rad, pitch_rad)


def _hand_rotation(spec: GraspSpec, obj_xy: np.ndarray, obj_yaw: float, yaw_err: float,
                   grasp_dir: np.ndarray) -> np.ndarray:
    """Hand frame axes (columns x, y, z) in the world for the approach of ``spec``.

    Top: the hand turns about the vertical so that its closing direction (``grasp_dir``,
    wrist frame) runs along the object's heading + ``spec.hand_yaw_rad`` (across the object).
    """
    if spec.approach == "top":
        return top_grasp_rotation(grasp_dir, obj_xy, obj_yaw + spec.hand_yaw_rad + yaw_err,
                                  spec.hand_pitch_rad, spec.symmetry_rad)
    if spec.approach == "side":
        a = np.array([obj_xy[0], obj_xy[1], 0.0])
        a /= np.linalg.norm(a)
        c, s = math.cos(yaw_err), math.sin(yaw_err)
        a = np.array([c * a[0] - s * a[1], s * a[0] + c * a[1], 0.0])
        y = np.array([0.0, 0.0, 1.0])  # thumb up
        z = -a  # palm faces the object, seen from the robot
        return np.column_stack([np.cross(y, z), y, z])
    raise ValueError(f"approach must be 'top' or 'side', got {spec.approach!r}")


class _Scene:
    """One MuJoCo scene of a trial and its index maps; reads the object's height and shape."""

    @classmethod
    def build(cls, model: mujoco.MjModel, obj: str) -> _Scene:
        return cls(model, obj)

    def __init__(self, model: mujoco.MjModel, obj: str) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.ik = ArmIK(model)
        self.arm_q = mj_qpos_index(model, ARM_JOINT_NAMES)
        self.arm_u = mj_actuator_index(model, ARM_ACTUATOR_NAMES)
        self.hand_u = mj_actuator_index(model, HAND_ACTUATOR_NAMES)
        self.hand_q = mj_qpos_index(model, HAND_ACTUATOR_NAMES)
        self.dip_q = mj_qpos_index(model, tuple(COUPLED_JOINTS))
        self.pip_q = mj_qpos_index(model, tuple(COUPLED_JOINTS.values()))
        self.obj_body = model.body(obj).id
        fid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_FLEX, f"{obj}_flex")
        if fid >= 0:
            self.obj_qadr = -1
            a, n = int(model.flex_vertadr[fid]), int(model.flex_vertnum[fid])
            self.flex = slice(a, a + n)
            body_of_vert = model.flex_vertbodyid[a:a + n]
            geom_is_obj = np.isin(model.geom_bodyid, body_of_vert)
            rest = mujoco.MjData(model)
            mujoco.mj_forward(model, rest)
            v0 = rest.flexvert_xpos[self.flex].copy()
            self._v0c = v0 - v0.mean(axis=0)
            self._r0 = float(np.sqrt(np.mean(np.sum(self._v0c ** 2, axis=1))))
        else:
            jid = model.joint(f"{obj}_free").id
            self.obj_qadr = int(model.jnt_qposadr[jid])
            self.flex = None
            geom_is_obj = model.geom_bodyid == self.obj_body
        self.geom_is_obj = geom_is_obj
        self.flex_id = fid
        self.tip_geoms = [np.flatnonzero(model.geom_bodyid == model.body(f"{dg}_distal").id)
                          for dg in ("thumb", "index", "middle", "ring", "little")]

    def object_height_m(self, d: mujoco.MjData) -> float:
        """Height of the object's origin (rigid) or vertex centroid (deformable) [m]."""
        if self.flex is None:
            return float(d.xpos[self.obj_body][2])
        return float(d.flexvert_xpos[self.flex, 2].mean())

    def shape_change(self, d: mujoco.MjData) -> float:
        """Deformation of a flex object: RMS vertex displacement after the best rigid fit
        (Kabsch) to the rest shape, relative to the rest shape's RMS radius [-]."""
        v = d.flexvert_xpos[self.flex]
        vc = v - v.mean(axis=0)
        U, _, Vt = np.linalg.svd(self._v0c.T @ vc)
        D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
        R = Vt.T @ D @ U.T
        resid = vc - self._v0c @ R.T
        return float(np.sqrt(np.mean(np.sum(resid ** 2, axis=1)))) / self._r0


class GraspTrialRunner:
    """Runs grasp trials; keeps one mapper per mode and one MuJoCo scene per object."""

    def __init__(self, cfg: TrialConfig | None = None, mapping: str = "casia") -> None:
        self.cfg = cfg or TrialConfig()
        self.mapping = mapping
        self._mappers: dict = {}
        self._scenes: dict[str, _Scene] = {}
        self._hand = default_hand()
        self._force_params = ForceLawParams()

    # ------------------------------------------------------------------ pieces
    def mapper(self, mode: str):
        """The mapper of ``mode`` (built once; reset before each trial)."""
        if mode not in self._mappers:
            from common.mapping.hand.config import load_mapping
            from common.mapping.hand.mapper import create_mapper

            cfg = load_mapping(self.mapping)
            # Offline frames: let the evaluation cap (not the wall clock) end each solve, so a
            # trial gives the same result on a busy machine.
            cfg = cfg.model_copy(update={"solver": cfg.solver.model_copy(
                update={"max_time_s": 0.1})})
            base = mode
            if mode in MODE_VARIANTS:
                base, enter_m = MODE_VARIANTS[mode]
                w = cfg.weights
                s1 = w.s1.model_copy(update={"enter_m": enter_m,
                                             "exit_m": max(w.s1.exit_m, enter_m + 0.005)})
                cfg = cfg.model_copy(update={"weights": w.model_copy(update={"s1": s1})})
            self._mappers[mode] = create_mapper(cfg, base)
        return self._mappers[mode]

    def scene(self, obj: str, draw: dict | None = None) -> _Scene:
        """The MuJoCo scene of ``obj`` (rigid: built once, posed per trial; deformable: a
        flexcomp has no free joint, so its scene is built at the drawn pose each trial)."""
        if obj in DEFORMABLE_OBJECTS:
            xy = draw["obj_xy"] if draw is not None else self.cfg.nominal_xy_m
            yaw = draw["obj_yaw"] if draw is not None else 0.0
            return _Scene.build(load_scene_mujoco({obj: (float(xy[0]), float(xy[1]), yaw)}),
                                obj)
        if obj not in self._scenes:
            x, y = self.cfg.nominal_xy_m
            self._scenes[obj] = _Scene.build(load_scene_mujoco({obj: (x, y, 0.0)}), obj)
        return self._scenes[obj]

    # ------------------------------------------------------------------ a trial
    def draw(self, spec: GraspSpec, seed: int) -> dict:
        """Everything random about trial ``seed`` of ``spec`` (identical for every mode)."""
        cfg = self.cfg
        rng = np.random.default_rng([seed, sum(map(ord, spec.name))])
        nx, ny = spec.xy_m or cfg.nominal_xy_m
        obj_xy = np.array([nx, ny]) + rng.uniform(-1, 1, 2) * cfg.object_xy_noise_m
        obj_yaw = spec.yaw0_rad + (float(rng.uniform(-1, 1) * cfg.object_yaw_noise_rad)
                                   if spec.yaw_matters else 0.0)
        place_err = rng.normal(0.0, cfg.place_pos_noise_m, 3)
        yaw_err = float(rng.normal(0.0, cfg.place_yaw_noise_rad))
        motion = human_grasp_motion(spec, cfg, rng, self._hand)
        return dict(obj_xy=obj_xy, obj_yaw=obj_yaw, place_err=place_err, yaw_err=yaw_err,
                    motion=motion)

    def waypoints(self, spec: GraspSpec, draw: dict) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Palm-frame poses (position [m], axes) of the pre-grasp, grasp and lifted hand."""
        cfg = self.cfg
        R = _hand_rotation(spec, draw["obj_xy"], draw["obj_yaw"], draw["yaw_err"],
                           draw["motion"].grasp_dir)
        g_robot = cfg.alpha * draw["motion"].grasp_point_m
        g_robot = g_robot + np.array([0.0, 0.0, -spec.standoff_m])
        c, s = math.cos(draw["obj_yaw"]), math.sin(draw["obj_yaw"])
        ox, oy = spec.grasp_offset_m
        target = np.array([draw["obj_xy"][0] + c * ox - s * oy, draw["obj_xy"][1] + s * ox + c * oy,
                           spec.grasp_height_m]) + draw["place_err"]
        p_grasp = target - R @ g_robot
        back = R[:, 2] * cfg.pregrasp_m  # away from the palm side
        if spec.approach == "side" and spec.diagonal_approach:
            back = back - R[:, 0] * cfg.pregrasp_back_m  # toward the wrist
        return {"pre": (p_grasp + back, R), "grasp": (p_grasp, R),
                "lift": (p_grasp + np.array([0.0, 0.0, cfg.lift_m]), R)}

    def run(self, spec: GraspSpec | str, mode: str, seed: int, *,
            open_hand: bool = False, feedback: bool = False, frames: list | None = None
            ) -> TrialResult:
        """One trial of ``spec`` with mapping ``mode``; the seed fixes everything random.

        Args:
            open_hand: the human hand never closes (tests: nothing may be lifted then).
            feedback: the operator feels the fingertip forces through eq 9 and stops closing
                each digit once its felt force reaches ``TrialConfig.feedback_threshold_n``
                (then squeezes it ``feedback_squeeze_frames`` frames more), the others going
                on until they touch too; without it the operator closes all the way.
            frames: a list that receives (phase, MjData copy) at the end of each phase.
        """
        spec = GRASP_SPECS[spec] if isinstance(spec, str) else spec
        cfg = self.cfg
        draw = self.draw(spec, seed)
        motion = draw["motion"]
        mapper = self.mapper(mode)
        mapper.reset()
        col = np.array([mapper.joint_names.index(a) if a in mapper.joint_names else -1
                        for a in HAND_ACTUATOR_NAMES])

        def mapped(k: int) -> np.ndarray:
            k = 0 if open_hand else k
            return _robot(mapper.map(motion.keypoints_m[k], motion.q20_rad[k]))

        def mapped_digits(k_digit: np.ndarray) -> np.ndarray:
            """The human hand with each digit at its own frame of the motion (feedback)."""
            if open_hand or (k_digit == k_digit[0]).all():
                return mapped(int(k_digit[0]))
            q = motion.q20_rad[k_digit[_DIGIT_OF_DOF], _DOF_INDEX]
            return _robot(mapper.map(self._hand.keypoints_m(q), q))

        def _robot(r) -> np.ndarray:
            timing[0] += r.solve_time_s
            timing[1] += 1
            return np.where(col >= 0, r.q_rad[np.maximum(col, 0)], 0.0)

        timing = [0.0, 0]
        sc = self.scene(spec.obj, draw)
        m, d = sc.model, sc.data
        wp = self.waypoints(spec, draw)
        path, ik_err = self._arm_path(sc, wp)
        for _ in range(3):  # the operator holds the open hand before closing (warm start)
            hand_u0 = mapped(0)
        for k in range(1, motion.n_reach + 1):  # power: the preshape, formed on the way in
            hand_u0 = mapped(k)
        self._reset_state(sc, draw, path["approach"][0], hand_u0)
        start_overlap = self._hand_object_overlap_m(sc)
        rest = sc.object_height_m(d)
        sensor = HandContactSensor(m) if feedback else None

        n_sub = max(1, int(round(cfg.control_dt_s / m.opt.timestep)))
        dt = n_sub * m.opt.timestep
        vmax = velocity_limits_rad_s(HAND_ACTUATOR_NAMES) * dt
        hand_cmd = hand_u0.copy()
        target = hand_u0.copy()
        frame_dt = 1.0 / cfg.frame_rate_hz
        n_frames = len(motion.q20_rad)
        # Each digit's frame of the closing motion (thumb ... little); with feedback a digit
        # stops at its own k_stop (-1: still closing), as the loop operator's do.
        k_digit = np.full(len(FINGERS), motion.n_reach)
        k_stop = np.full(len(FINGERS), -1)
        next_frame_t = 0.0
        felt_max = 0.0
        phases = (("approach", cfg.approach_s), ("close", cfg.close_s + cfg.settle_s),
                  ("lift", cfg.lift_s), ("hold", cfg.hold_s))
        lifted_since = None
        best_hold = best_lift = 0.0
        deform = 0.0
        tips_contact = 0
        t = 0.0
        for phase, dur in phases:
            n_ticks = max(1, int(round(dur / dt)))
            t_phase = 0.0
            for k in range(n_ticks):
                s = (k + 1) / n_ticks
                if phase == "approach":
                    d.ctrl[sc.arm_u] = _along(path["approach"], s * s * (3 - 2 * s))
                elif phase == "lift":
                    d.ctrl[sc.arm_u] = _along(path["lift"], s * s * (3 - 2 * s))
                if phase != "approach" and t_phase >= next_frame_t:
                    # A new human frame: the operator keeps closing each digit unless its
                    # felt force says it holds the object (with feedback); then it is mapped.
                    if sensor is not None and (k_stop < 0).any():
                        f_n = np.linalg.norm(sensor.fingertip_forces_world_n(d), axis=1)
                        felt = force_law_n(f_n, self._force_params)
                        felt_max = max(felt_max, float(felt.max()))
                        touched = (k_stop < 0) & (felt >= cfg.feedback_threshold_n)
                        k_stop[touched] = np.minimum(
                            n_frames - 1, k_digit[touched] + cfg.feedback_squeeze_frames)
                    limit = np.where(k_stop < 0, n_frames - 1, k_stop)
                    k_next = np.minimum(k_digit + 1, limit) if phase == "close" else k_digit
                    if (k_next != k_digit).any():  # a held pose maps to the same target
                        k_digit = k_next
                        target = mapped_digits(k_digit)
                    next_frame_t += frame_dt
                hand_cmd += np.clip(target - hand_cmd, -vmax, vmax)
                d.ctrl[sc.hand_u] = hand_cmd
                mujoco.mj_step(m, d, nstep=n_sub)
                t += dt
                t_phase += dt
                lift = sc.object_height_m(d) - rest
                best_lift = max(best_lift, lift)
                if lift >= cfg.lift_threshold_m:
                    lifted_since = t if lifted_since is None else lifted_since
                    best_hold = max(best_hold, t - lifted_since)
                else:
                    lifted_since = None
                if sc.flex is not None and k % 5 == 0:
                    deform = max(deform, sc.shape_change(d))
            if phase == "close":
                tips_contact = self._tips_touching(sc)
            if frames is not None:
                frames.append((phase, _copy_data(m, d)))
        final_lift = sc.object_height_m(d) - rest
        targets = getattr(mapper, "targets", None)
        pinch = -1
        if targets is not None and hasattr(targets, "projected") and "hybrid" in mode:
            pinch = int(np.count_nonzero(targets.projected & targets.is_s1))
        return TrialResult(spec.name, spec.grasp, mode, seed,
                           bool(best_hold >= cfg.hold_required_s), best_lift, best_hold,
                           final_lift, tips_contact, ik_err,
                           1e3 * timing[0] / max(1, timing[1]), deform, felt_max, pinch,
                           start_overlap)

    def _arm_path(self, sc: _Scene, wp: dict) -> tuple[dict[str, np.ndarray], float]:
        """IK along a few waypoints per segment, so joint interpolation stays near the line."""
        ik_err = 0.0
        q_prev = None
        path = {}
        for seg, (a, b) in {"approach": ("pre", "grasp"), "lift": ("grasp", "lift")}.items():
            qs = []
            for s in np.linspace(0.0, 1.0, 5):
                p = (1 - s) * wp[a][0] + s * wp[b][0]
                q, ep, _ = sc.ik.solve(p, wp[a][1], q_prev)
                ik_err = max(ik_err, ep)
                q_prev = q
                qs.append(q)
            path[seg] = np.array(qs)
        return path, ik_err

    @staticmethod
    def _reset_state(sc: _Scene, draw: dict, arm_q: np.ndarray, hand_u: np.ndarray) -> None:
        """Arm at the pre-grasp, hand at the first mapped frame, object at the drawn pose."""
        m, d = sc.model, sc.data
        mujoco.mj_resetData(m, d)
        d.qpos[sc.arm_q] = arm_q
        d.qpos[sc.hand_q] = hand_u
        d.qpos[sc.dip_q] = DIP_PIP_COUPLING * d.qpos[sc.pip_q]
        if sc.obj_qadr >= 0:
            a = sc.obj_qadr
            half = 0.5 * draw["obj_yaw"]
            d.qpos[a:a + 7] = [*draw["obj_xy"], m.qpos0[a + 2], math.cos(half), 0.0, 0.0,
                               math.sin(half)]
        d.ctrl[sc.arm_u] = arm_q
        d.ctrl[sc.hand_u] = hand_u
        mujoco.mj_forward(m, d)

    @staticmethod
    def _hand_object_overlap_m(sc: _Scene) -> float:
        """Deepest penetration [m] (>= 0) between the object and any robot geom, from the
        contacts of the current state (rigid objects; a flex reports 0)."""
        d = sc.data
        n = d.ncon
        if n == 0 or sc.flex is not None:
            return 0.0
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        on_obj1, on_obj2 = sc.geom_is_obj[g1], sc.geom_is_obj[g2]
        other = np.where(on_obj1, g2, g1)
        robot = (on_obj1 != on_obj2) & (sc.model.geom_bodyid[other] != 0)  # not the table
        if not np.any(robot):
            return 0.0
        return float(max(0.0, -d.contact.dist[:n][robot].min()))

    @staticmethod
    def _tips_touching(sc: _Scene) -> int:
        d = sc.data
        n = d.ncon
        if n == 0:
            return 0
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        if sc.flex is None:
            obj1, obj2 = sc.geom_is_obj[g1], sc.geom_is_obj[g2]
        else:  # flex contacts name the flex, not a geom (geom = -1)
            fl = d.contact.flex[:n]
            obj1, obj2 = fl[:, 0] == sc.flex_id, fl[:, 1] == sc.flex_id
        count = 0
        for geoms in sc.tip_geoms:
            on1, on2 = np.isin(g1, geoms), np.isin(g2, geoms)
            if np.any((on1 & obj2) | (on2 & obj1)):
                count += 1
        return count


def _along(path: np.ndarray, s: float) -> np.ndarray:
    """Piecewise-linear point at fraction ``s`` of a (k+1, n) waypoint array."""
    f = min(max(s, 0.0), 1.0) * (len(path) - 1)
    i = min(int(f), len(path) - 2)
    w = f - i
    return (1 - w) * path[i] + w * path[i + 1]


def _copy_data(m: mujoco.MjModel, d: mujoco.MjData) -> mujoco.MjData:
    c = mujoco.MjData(m)
    c.qpos[:] = d.qpos
    c.qvel[:] = d.qvel
    mujoco.mj_forward(m, c)
    return c


def with_config(runner: GraspTrialRunner, **changes) -> GraspTrialRunner:
    """A runner with some TrialConfig fields changed (shares nothing mutable)."""
    return GraspTrialRunner(replace(runner.cfg, **changes), runner.mapping)
