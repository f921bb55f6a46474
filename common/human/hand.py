"""Human right hand: MANO topology simplified to 20 DoF, 21 keypoints, per-operator bone lengths.

Wrist frame (the frame of every keypoint array, metres), right hand:

- origin at the wrist keypoint (0), the centre of the radiocarpal joint;
- +x from the wrist toward the middle-finger MCP (the middle MCP lies on the x axis);
- +y toward the thumb side (radial) in the palm plane;
- +z = x × y, the back of the hand (dorsal): the palm faces -z.

DoF order (``q20`` [rad]): fingers thumb, index, middle, ring, little; per finger
``[abd, flex1, flex2, flex3]``; for the thumb ``[CMC abd, CMC flex, MCP flex, IP flex]``.

- Finger abduction is a rotation about the local +z (palm normal) at the MCP, positive
  toward the thumb (radial); at ``abd = 0`` a finger points along +x (fingers parallel).
- Finger flexion (MCP, PIP, DIP) is a rotation about the local +y: positive curls the
  finger toward the palm (-z).
- Thumb: a rest frame at the CMC joint whose x axis lies in the palm plane at
  ``thumb_rest_yaw_rad`` from +x toward +y. CMC abd rotates about its local +y (positive
  lifts the thumb to the palm side, palmar abduction); CMC flex rotates about its local -z
  (positive swings the thumb across the palm toward the little finger); MCP and IP flex
  about an axis tilted by ``thumb_flex_tilt_rad`` from +y toward -z, so that flexing curls
  the tip both toward the palm and across it, as a pronated thumb does.

Keypoints (MANO/MediaPipe order): 0 wrist; 1-4 thumb CMC, MCP, IP, tip; 5-8 index MCP, PIP,
DIP, tip; 9-12 middle; 13-16 ring; 17-20 little. Each keypoint lies on the bone axis.

The joint correspondences the hand mapper uses (human DoF index for each robot joint of
the same function) are in ``ROBOT_JOINT_CORRESPONDENCE``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from common.rotations import rot_axis_angle_matrix

__all__ = [
    "DOF_NAMES",
    "FINGERS",
    "FINGER_FLEX_DOFS",
    "HandModel",
    "HandShape",
    "KEYPOINT_NAMES",
    "POSE_NAMES",
    "ROBOT_JOINT_CORRESPONDENCE",
    "TIP_KEYPOINTS",
    "default_hand",
    "keypoints_m",
]

FINGERS = ("thumb", "index", "middle", "ring", "little")
N_DOF = 20
N_KEYPOINTS = 21

DOF_NAMES: tuple[str, ...] = (
    "thumb_cmc_abd", "thumb_cmc_flex", "thumb_mcp_flex", "thumb_ip",
    "index_mcp_abd", "index_mcp_flex", "index_pip", "index_dip",
    "middle_mcp_abd", "middle_mcp_flex", "middle_pip", "middle_dip",
    "ring_mcp_abd", "ring_mcp_flex", "ring_pip", "ring_dip",
    "little_mcp_abd", "little_mcp_flex", "little_pip", "little_dip",
)  # fmt: skip

KEYPOINT_NAMES: tuple[str, ...] = ("wrist",) + tuple(
    f"{f}_{p}"
    for f, parts in zip(
        FINGERS,
        [("cmc", "mcp", "ip", "tip")] + [("mcp", "pip", "dip", "tip")] * 4,
        strict=True,
    )
    for p in parts
)

#: Keypoint index of each fingertip, by finger name.
TIP_KEYPOINTS: dict[str, int] = {f: 4 + 4 * i for i, f in enumerate(FINGERS)}

#: Human DoF indices (MCP flex, PIP, DIP) of the four fingers: eq 1's joint term.
FINGER_FLEX_DOFS: dict[str, tuple[int, int, int]] = {
    f: (4 * i + 1, 4 * i + 2, 4 * i + 3) for i, f in enumerate(FINGERS) if f != "thumb"
}

#: Robot hand joint name -> human DoF index with the same function. The four fingers'
#: MCP flex / PIP / DIP are the structural correspondences of eq 1; abduction and the
#: thumb are close in function, not in structure (the robot thumb has 5 joints), and
#: are given for the direct-joint baseline.
ROBOT_JOINT_CORRESPONDENCE: dict[str, int] = {
    **{f"{f}_mcp_flex": 4 * i + 1 for i, f in enumerate(FINGERS) if f != "thumb"},
    **{f"{f}_pip": 4 * i + 2 for i, f in enumerate(FINGERS) if f != "thumb"},
    **{f"{f}_dip": 4 * i + 3 for i, f in enumerate(FINGERS) if f != "thumb"},
    **{f"{f}_mcp_abd": 4 * i for i, f in enumerate(FINGERS) if f != "thumb"},
    "thumb_cmc_rot": 0,
    "thumb_cmc_flex": 1,
    "thumb_mcp_flex": 2,
    "thumb_ip": 3,
}

_DEG = np.pi / 180.0

# Joint limits [deg], adult active ranges (rounded), per finger [abd, flex1, flex2, flex3].
_LIMITS_DEG = np.array(
    [
        [[-10, 80], [-20, 60], [-10, 70], [-15, 85]],  # thumb
        [[-15, 25], [-20, 90], [0, 110], [-5, 90]],  # index
        [[-15, 15], [-20, 90], [0, 110], [-5, 90]],  # middle
        [[-20, 15], [-20, 90], [0, 110], [-5, 90]],  # ring
        [[-30, 15], [-20, 90], [0, 110], [-5, 90]],  # little
    ],
    dtype=float,
)


@dataclass(frozen=True)
class HandShape:
    """One operator's hand geometry (adult defaults, hand length ≈ 0.19 m).

    Attributes:
        base_pos_m: thumb CMC and index..little MCP positions in the wrist frame [m].
        bone_len_m: per finger the three bone lengths [m]: thumb metacarpal, proximal,
            distal (IP to tip); fingers proximal, middle, distal (DIP to tip).
        thumb_rest_yaw_rad: thumb metacarpal direction at rest, from +x toward +y [rad].
        thumb_flex_tilt_rad: tilt of the thumb MCP/IP flexion axis from +y toward -z [rad].
    """

    base_pos_m: tuple[tuple[float, float, float], ...] = (
        (0.024, 0.018, 0.0),
        (0.090, 0.022, 0.0),
        (0.094, 0.0, 0.0),
        (0.088, -0.019, 0.0),
        (0.079, -0.036, 0.0),
    )
    bone_len_m: tuple[tuple[float, float, float], ...] = (
        (0.044, 0.031, 0.027),
        (0.042, 0.025, 0.021),
        (0.045, 0.027, 0.022),
        (0.042, 0.026, 0.022),
        (0.034, 0.020, 0.020),
    )
    thumb_rest_yaw_rad: float = 40.0 * _DEG
    thumb_flex_tilt_rad: float = 45.0 * _DEG

    def __post_init__(self) -> None:
        pos = np.asarray(self.base_pos_m, dtype=float)
        bones = np.asarray(self.bone_len_m, dtype=float)
        if pos.shape != (5, 3) or bones.shape != (5, 3):
            raise ValueError(
                "HandShape needs base_pos_m and bone_len_m of shape (5, 3) "
                f"(thumb, index, middle, ring, little), got {pos.shape} and {bones.shape}"
            )
        if not (np.all(np.isfinite(pos)) and np.all(bones > 0.0)):
            raise ValueError("HandShape bone lengths must be positive and positions finite")

    def scaled(self, scale: float) -> HandShape:
        """The same hand, every length multiplied by ``scale`` (e.g. 0.9 for a smaller hand)."""
        return HandShape(
            base_pos_m=tuple(tuple(float(v) * scale for v in p) for p in self.base_pos_m),
            bone_len_m=tuple(tuple(float(v) * scale for v in b) for b in self.bone_len_m),
            thumb_rest_yaw_rad=self.thumb_rest_yaw_rad,
            thumb_flex_tilt_rad=self.thumb_flex_tilt_rad,
        )

    def to_dict(self) -> dict:
        """Plain lists and floats, TOML/JSON friendly."""
        d = asdict(self)
        d["base_pos_m"] = [list(p) for p in self.base_pos_m]
        d["bone_len_m"] = [list(b) for b in self.bone_len_m]
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> HandShape:
        """Inverse of ``to_dict``; missing keys take the adult defaults."""
        kw = dict(d)
        for k in ("base_pos_m", "bone_len_m"):
            if k in kw:
                kw[k] = tuple(tuple(float(v) for v in row) for row in kw[k])
        return cls(**kw)


POSE_NAMES = (
    "open",
    "flat",
    "pinch_index",
    "pinch_middle",
    "pinch_ring",
    "pinch_little",
    "tripod",
    "lateral",
    "fist",
)


@dataclass
class HandModel:
    """Forward kinematics, limits and canonical poses of one operator's hand."""

    shape: HandShape = field(default_factory=HandShape)

    def __post_init__(self) -> None:
        s = self.shape
        self._base_pos = np.asarray(s.base_pos_m, dtype=float)  # (5, 3)
        self._bone_len = np.asarray(s.bone_len_m, dtype=float)  # (5, 3)
        yaw = s.thumb_rest_yaw_rad
        R0 = np.tile(np.eye(3), (5, 1, 1))
        R0[0] = rot_axis_angle_matrix(np.array([0.0, 0.0, 1.0]), np.array(yaw))
        self._base_rot = R0  # (5, 3, 3)
        t = s.thumb_flex_tilt_rad
        axes = np.zeros((5, 4, 3))
        axes[1:, 0] = (0.0, 0.0, 1.0)  # abduction about the palm normal
        axes[1:, 1:] = (0.0, 1.0, 0.0)  # flexion
        axes[0, 0] = (0.0, 1.0, 0.0)  # thumb palmar abduction
        axes[0, 1] = (0.0, 0.0, -1.0)  # thumb CMC flexion across the palm
        axes[0, 2:] = (0.0, np.cos(t), -np.sin(t))  # pronated MCP / IP flexion
        self._axes = axes
        self.lower_rad = (_LIMITS_DEG[:, :, 0] * _DEG).reshape(N_DOF)
        self.upper_rad = (_LIMITS_DEG[:, :, 1] * _DEG).reshape(N_DOF)
        self._poses: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ kinematics
    def keypoints_m(self, q20: np.ndarray) -> np.ndarray:
        """21 keypoints [m] in the wrist frame for joint angles ``q20`` [rad].

        Accepts ``(20,)`` or a batch ``(..., 20)``; returns ``(21, 3)`` or ``(..., 21, 3)``.
        All five fingers (and the batch) are computed at once, without Python loops.

        Raises:
            ValueError: if the last dimension is not 20.
        """
        q = np.asarray(q20, dtype=float)
        if q.shape[-1:] != (N_DOF,):
            raise ValueError(f"q20 must have shape (..., 20) in DOF_NAMES order, got {q.shape}")
        batch = q.shape[:-1]
        qf = q.reshape(batch + (5, 4))
        Rj = rot_axis_angle_matrix(self._axes, qf)  # (..., 5, 4, 3, 3)
        L = self._bone_len
        R1 = self._base_rot @ Rj[..., 0, :, :] @ Rj[..., 1, :, :]
        p1 = np.broadcast_to(self._base_pos, batch + (5, 3))
        p2 = p1 + R1[..., :, 0] * L[:, 0:1]
        R2 = R1 @ Rj[..., 2, :, :]
        p3 = p2 + R2[..., :, 0] * L[:, 1:2]
        R3 = R2 @ Rj[..., 3, :, :]
        p4 = p3 + R3[..., :, 0] * L[:, 2:3]
        fingers = np.stack([p1, p2, p3, p4], axis=-2).reshape(batch + (20, 3))
        wrist = np.zeros(batch + (1, 3))
        return np.concatenate([wrist, fingers], axis=-2)

    def clamp(self, q20: np.ndarray) -> np.ndarray:
        """``q20`` clipped to the joint limits [rad]."""
        return np.clip(q20, self.lower_rad, self.upper_rad)

    # ------------------------------------------------------------------ poses
    def pose(self, name: str) -> np.ndarray:
        """A named canonical pose ``q20`` [rad] (a copy); names in ``POSE_NAMES``.

        Pinch, tripod and lateral poses are solved for this hand's bone lengths on first
        use (a few ms) and cached.

        Raises:
            KeyError: listing the valid names.
        """
        if name not in POSE_NAMES:
            raise KeyError(f"unknown hand pose {name!r}; valid: {', '.join(POSE_NAMES)}")
        if name not in self._poses:
            self._poses[name] = self._make_pose(name)
        return self._poses[name].copy()

    def power_grasp(self, diameter_m: float) -> np.ndarray:
        """Power grasp ``q20`` [rad] around a cylinder of ``diameter_m`` lying across the palm.

        The cylinder axis runs along y just below the palm at the MCP row; the finger and
        thumb keypoints past the MCP are placed at the cylinder radius plus a finger
        half-thickness from the axis, within joint limits.
        """
        if not (0.005 <= diameter_m <= 0.15):
            raise ValueError(f"diameter_m must be in [0.005, 0.15] m, got {diameter_m}")
        key = f"power_{diameter_m:.4f}"
        if key not in self._poses:
            self._poses[key] = self._solve_power(diameter_m)
        return self._poses[key].copy()

    def _make_pose(self, name: str) -> np.ndarray:
        if name == "open":
            return np.zeros(N_DOF)
        if name == "flat":
            # Flat hand, fingers spread: the glove's first calibration pose.
            return _q_from(
                thumb=(0.0, -0.15, 0.0, 0.0),
                index=(0.20, 0, 0, 0),
                middle=(0.0, 0, 0, 0),
                ring=(-0.15, 0, 0, 0),
                little=(-0.35, 0, 0, 0),
            )
        if name == "fist":
            # Fingers fully curled and together, thumb wrapped over index and middle.
            f = (0.0, 85 * _DEG, 100 * _DEG, 60 * _DEG)
            return _q_from(
                thumb=(50 * _DEG, 40 * _DEG, 30 * _DEG, 20 * _DEG),
                index=f, middle=f, ring=f, little=f,
            )  # fmt: skip
        if name.startswith("pinch_"):
            return self._solve_pinch(name.removeprefix("pinch_"))
        if name == "tripod":
            return self._solve_tripod()
        if name == "lateral":
            return self._solve_lateral()
        raise AssertionError(name)  # POSE_NAMES and this function out of sync

    def _solve_pinch(self, finger: str) -> np.ndarray:
        i = FINGERS.index(finger)
        prior = _q_from(
            thumb=(50 * _DEG, 20 * _DEG, 20 * _DEG, 15 * _DEG),
            index=(0.05, 15 * _DEG, 20 * _DEG, 10 * _DEG),
            middle=(0.0, 15 * _DEG, 20 * _DEG, 10 * _DEG),
            ring=(-0.05, 15 * _DEG, 20 * _DEG, 10 * _DEG),
            little=(-0.1, 15 * _DEG, 20 * _DEG, 10 * _DEG),
        )
        prior[4 * i + 1 : 4 * i + 4] = (40 * _DEG, 40 * _DEG, 20 * _DEG)
        free = np.zeros(N_DOF, bool)
        free[0:4] = True
        free[4 * i : 4 * i + 4] = True
        tip_t, tip_f = TIP_KEYPOINTS["thumb"], TIP_KEYPOINTS[finger]

        def residual(kp: np.ndarray) -> np.ndarray:
            return kp[tip_t] - kp[tip_f]

        return self._solve(residual, prior, free)

    def _solve_tripod(self) -> np.ndarray:
        prior = self.pose("pinch_index")
        prior[8:12] = prior[4:8]
        prior[8] = 0.0
        free = np.zeros(N_DOF, bool)
        free[0:12] = True
        t, ix, md = TIP_KEYPOINTS["thumb"], TIP_KEYPOINTS["index"], TIP_KEYPOINTS["middle"]
        gap_m = 0.018  # fingertips side by side around a small object

        def residual(kp: np.ndarray) -> np.ndarray:
            mid = 0.5 * (kp[ix] + kp[md])
            gap = np.linalg.norm(kp[ix] - kp[md]) - gap_m
            return np.concatenate([kp[t] - mid, [gap]])

        return self._solve(residual, prior, free)

    def _solve_lateral(self) -> np.ndarray:
        f = (0.0, 60 * _DEG, 80 * _DEG, 40 * _DEG)
        prior = _q_from(thumb=(10 * _DEG, 30 * _DEG, 15 * _DEG, 10 * _DEG),
                        index=f, middle=f, ring=f, little=f)  # fmt: skip
        free = np.zeros(N_DOF, bool)
        free[0:4] = True
        t = TIP_KEYPOINTS["thumb"]
        side_m = np.array([0.0, 0.01, 0.0])  # radial side of the index middle phalanx

        def residual(kp: np.ndarray) -> np.ndarray:
            return kp[t] - (0.5 * (kp[6] + kp[7]) + side_m)

        return self._solve(residual, prior, free)

    def _solve_power(self, diameter_m: float) -> np.ndarray:
        r_m = 0.5 * diameter_m + 0.009  # bone axis sits a finger half-thickness off the surface
        axis_x = self._base_pos[2, 0] - 0.005
        axis_z = -(0.5 * diameter_m + 0.012)  # palm skin touches the cylinder
        prior = self.pose("fist") * 0.5
        prior[0] = 50 * _DEG
        free = np.ones(N_DOF, bool)
        free[[4, 8, 12, 16]] = False  # keep abduction at zero
        fingers_kp = np.array([6, 7, 8, 10, 11, 12, 14, 15, 16, 18, 19, 20])
        thumb_kp = np.array([3, 4])

        def residual(kp: np.ndarray) -> np.ndarray:
            pts = kp[np.concatenate([fingers_kp, thumb_kp])]
            d = np.hypot(pts[:, 0] - axis_x, pts[:, 2] - axis_z)
            return d - r_m

        return self._solve(residual, prior, free, reg=0.01)

    def _solve(
        self,
        residual: Callable[[np.ndarray], np.ndarray],
        prior: np.ndarray,
        free: np.ndarray,
        reg: float = 0.003,
        iters: int = 200,
    ) -> np.ndarray:
        """Box-constrained Levenberg-Marquardt on ``residual(keypoints)`` + ``reg·(q - prior)``.

        A numerical Jacobian is fine here: ≤ 20 variables, run once per pose and shape.
        The regulariser keeps the unconstrained DoF near a natural prior pose; it is
        switched off for the final iterations so the contact residual goes to zero.
        """
        lo, hi = self.lower_rad[free], self.upper_rad[free]
        q = self.clamp(prior.astype(float))
        x = q[free].copy()
        h = 1e-6
        lam = 1e-4
        for it in range(iters):
            w = reg if it < iters // 2 else reg * 1e-3
            q[free] = x
            r = np.concatenate([residual(self.keypoints_m(q)), w * (x - prior[free])])
            # Numerical Jacobian of all free DoF in one batched FK call.
            qb = np.tile(q, (len(x), 1))
            qb[np.arange(len(x)), np.flatnonzero(free)] += h
            kpb = self.keypoints_m(qb)
            J = np.empty((len(r), len(x)))
            r0 = r[: len(r) - len(x)]
            for k in range(len(x)):
                J[: len(r0), k] = (residual(kpb[k]) - r0) / h
            J[len(r0) :] = w * np.eye(len(x))
            dx = np.linalg.solve(J.T @ J + lam * np.eye(len(x)), -J.T @ r)
            x = np.clip(x + dx, lo, hi)
            if np.linalg.norm(dx) < 1e-10:
                break
        q[free] = x
        return q


def _q_from(**fingers: tuple[float, float, float, float]) -> np.ndarray:
    q = np.zeros(N_DOF)
    for name, vals in fingers.items():
        i = FINGERS.index(name)
        q[4 * i : 4 * i + 4] = vals
    return q


_DEFAULT: HandModel | None = None


def default_hand() -> HandModel:
    """The shared model of the default adult hand (built once)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = HandModel()
    return _DEFAULT


def keypoints_m(q20: np.ndarray, shape: HandShape | None = None) -> np.ndarray:
    """21 keypoints [m] in the wrist frame; see ``HandModel.keypoints_m``."""
    model = default_hand() if shape is None else HandModel(shape)
    return model.keypoints_m(q20)
