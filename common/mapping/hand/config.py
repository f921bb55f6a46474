"""The hand mapping file: which robot frames match which human keypoints, and the eq 1-4 weights.

A mapping file (TOML) plus a robot model file is all it takes to drive another hand; see
``configs/casia.toml`` (the CASIA-like hand) and ``configs/leap.toml`` (LEAP: 4 fingers).
Structural errors come from pydantic and name the field; errors that need the robot model
(unknown frames, joints) are raised when the mapper is built and list the valid names.
"""

from __future__ import annotations

import importlib.resources
import tomllib
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from common.human.hand import DOF_NAMES, FINGER_FLEX_DOFS, FINGERS
from common.mapping.hand.errors import MappingConfigError

# Human joint names in the order of the 20-DoF vector (common.human.hand).
HUMAN_JOINT_NAMES = DOF_NAMES
_JOINT_TERM_DOFS = frozenset(i for dofs in FINGER_FLEX_DOFS.values() for i in dofs)
# MANO/MediaPipe keypoint of each fingertip.
TIP_KEYPOINT = {"thumb": 4, "index": 8, "middle": 12, "ring": 16, "little": 20}
WRIST_KEYPOINT = 0
N_KEYPOINTS = 21
CONFIG_DIR = Path(__file__).parent / "configs"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CouplingConfig(_Strict):
    """``q[joint] = ratio * q[master] + offset_rad``."""

    joint: str
    master: str
    ratio: float
    offset_rad: float = 0.0


class RobotConfig(_Strict):
    """Where the robot model comes from and which of its joints the hand mapper owns."""

    # A built-in model ("casia": common.models) or a URDF path: absolute, relative to the
    # mapping file, or "pkg://<package>/<path>" inside an installed package.
    builtin: Literal["casia"] | None = None
    urdf: str | None = None
    # Joints that belong to someone else (the arm mapper owns the CASIA wrist): held fixed.
    locked_joints_rad: dict[str, float] = Field(default_factory=dict)
    coupling: list[CouplingConfig] = Field(default_factory=list)
    # MuJoCo model for the self-collision metric (MJCF or URDF); None: the builtin's own.
    collision_model: str | None = None
    # Fingertip pad geoms of that model: a thumb pad touching a finger pad is a pinch, not a
    # self-collision.
    pad_geoms: dict[str, str] = Field(default_factory=dict)


class PointConfig(_Strict):
    """A robot frame (plus an offset in it) that matches a human keypoint."""

    frame: str
    keypoint: int = Field(ge=0, lt=N_KEYPOINTS)
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


class JointMapConfig(_Strict):
    """Robot joint = scale * human joint + offset_rad (direct_joint and the eq 1 joint term)."""

    robot: str
    human: str
    scale: float = 1.0
    offset_rad: float = 0.0
    # Part of the eq 1 joint-similarity term; None: yes for the MCP flex/PIP/DIP of the four
    # fingers (the paper's q^RH/q^MH structural correspondences), no otherwise.
    joint_term: bool | None = None

    @field_validator("human")
    @classmethod
    def _known_human_joint(cls, v: str) -> str:
        if v not in HUMAN_JOINT_NAMES:
            raise ValueError(f"unknown human joint {v!r}; valid: {list(HUMAN_JOINT_NAMES)}")
        return v

    @property
    def human_index(self) -> int:
        return HUMAN_JOINT_NAMES.index(self.human)

    @property
    def finger(self) -> str:
        return self.human.split("_")[0]

    @property
    def in_joint_term(self) -> bool:
        if self.joint_term is not None:
            return self.joint_term
        return self.human_index in _JOINT_TERM_DOFS


class ProjectionConfig(_Strict):
    """Projection of one vector set below a human distance, with hysteresis (eq 2, 3)."""

    enter_m: float = Field(0.03, gt=0)  # DexPilot project_dist
    exit_m: float = Field(0.05, gt=0)  # DexPilot escape_dist: leave only above this

    def model_post_init(self, __context) -> None:
        if self.exit_m < self.enter_m:
            raise ValueError(f"exit_m ({self.exit_m}) must be >= enter_m ({self.enter_m})")


class WeightsConfig(_Strict):
    """Eq 1-4 constants; defaults are the paper's."""

    alpha: float = Field(1.5, gt=0)  # eq 2: robot / human size
    eta1_m: float = 1e-4  # eq 2: S1 thumb-finger target when pinching
    eta2_m: float = 0.025  # eq 2: S2 finger-finger safe distance
    eta3_m: float = 0.03  # eq 2: S3 neighbouring-joint safe distance
    mu1: float = 45.0  # eq 3
    mu2: float = 50.0
    mu3: float = 25.0
    mu4: float = 10.0  # eq 3: every vector above its threshold
    # Wrist -> tip vectors take the d > eps branch of eq 3; None: mu4, the paper's weight.
    mu_wrist: float | None = None
    lambda1: float = 0.1  # eq 4: thumb far from the finger
    lambda2: float = 0.05
    lambda3: float = 0.01  # eq 4: thumb within eps1 of the finger (precision grasp)
    eps1_m: float = 0.02  # eq 4
    eps2_m: float = 0.04  # eq 4
    w3: float = 1e-3  # eq 1: smoothness
    # ||q_RH - q_MH|| is not differentiable at 0: sqrt(e^2 + delta^2) - delta instead.
    joint_norm_smoothing_rad: float = Field(0.02, gt=0)
    s1: ProjectionConfig = ProjectionConfig()
    s2: ProjectionConfig = ProjectionConfig(enter_m=0.03, exit_m=0.035)
    s3: ProjectionConfig = ProjectionConfig(enter_m=0.03, exit_m=0.035)


class SolverConfig(_Strict):
    """NLopt LD_SLSQP settings and the per-frame budget."""

    max_time_s: float = Field(0.0015, gt=0)  # per-frame budget (nlopt maxtime)
    # Caps the long tail of slow frames; the next frame continues from the warm start.
    max_evals: int = Field(10, gt=0)
    ftol_abs: float = Field(1e-5, gt=0)  # on the eq 1 cost
    # Diagonal (Gauss-Newton) preconditioning of SLSQP's variables each frame.
    precondition: bool = True
    precondition_refresh_frames: int = Field(4, ge=1)  # and whenever a projection switches
    xtol_abs_rad: float = Field(1e-4, gt=0)


class FramePointConfig(_Strict):
    """A point on the robot: a frame plus an offset in it [m] (no human counterpart)."""

    frame: str
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


class CapsuleConfig(_Strict):
    """A collision capsule: the segment a-b (two points on one rigid link) and its radius."""

    name: str
    digit: str  # capsules of one digit are never checked against each other
    # Only checked against these capsules (None: every capsule of another digit); e.g. the
    # palm, which the knuckles and the thumb's metacarpal touch by construction.
    only_with: list[str] | None = None
    a: FramePointConfig
    b: FramePointConfig
    radius_m: float = Field(gt=0)


class CollisionConfig(_Strict):
    """Clearance between capsules of different digits, as SLSQP inequality constraints.

    The paper's S3 vectors keep neighbouring joints apart only where the human's are close,
    and as a target rather than a floor; this is the exact form of the same intent:
    dist(segment_a, segment_b) >= r_a + r_b + margin_m for every pair of capsules on
    different digits, except the pinch contact (the thumb's pinch capsule on the pinched
    finger's, while the human's tips are within S1's enter distance).
    """

    margin_m: float = Field(0.002, ge=0)  # clearance kept beyond touching
    # Pairs with more clearance than this at a frame's warm start are not constrained in it.
    broad_phase_m: float = Field(0.008, gt=0)
    # > 0: within a frame SLSQP sees the clearances linearised at the last exact point (one
    # exact evaluation a run instead of one per step); an answer whose exact clearance is
    # worse than the linearised one by more than this is re-solved from there. 0: exact at
    # every evaluation.
    relinearize_m: float = Field(0.0001, ge=0)
    # digit -> its capsule that makes the pinch contact (thumb: the one with the pad).
    pinch_capsules: dict[str, str] = Field(default_factory=dict)
    capsules: list[CapsuleConfig] = Field(default_factory=list)


class HandMappingConfig(_Strict):
    """One mapping file."""

    name: str
    robot: RobotConfig
    wrist: PointConfig  # the robot frame at the human wrist (keypoint 0)
    # Rotation taking human wrist-frame vectors to the robot wrist frame, as roll-pitch-yaw.
    human_to_robot_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fingertips: dict[str, PointConfig]
    s3: list[tuple[PointConfig, PointConfig]] = Field(default_factory=list)
    joints: list[JointMapConfig] = Field(default_factory=list)
    # None: no collision term (hybrid then avoids collisions through S3 alone).
    collision: CollisionConfig | None = None
    weights: WeightsConfig = WeightsConfig()
    solver: SolverConfig = SolverConfig()
    source_path: str | None = None

    @field_validator("fingertips")
    @classmethod
    def _fingers(cls, v: dict[str, PointConfig]) -> dict[str, PointConfig]:
        unknown = set(v) - set(FINGERS)
        if unknown:
            raise ValueError(f"unknown finger(s) {sorted(unknown)}; valid: {list(FINGERS)}")
        if "thumb" not in v or len(v) < 2:
            raise ValueError("need the thumb and at least one other finger")
        return {f: v[f] for f in FINGERS if f in v}  # canonical order

    @property
    def human_to_robot_rotation(self) -> np.ndarray:
        """3x3 rotation, robot-from-human."""
        import pinocchio as pin

        return pin.rpy.rpyToMatrix(*self.human_to_robot_rpy_rad)


def resolve_path(spec: str, base_dir: Path | None) -> Path:
    """A model path: absolute, relative to ``base_dir``, or ``pkg://<package>/<path>``."""
    if spec.startswith("pkg://"):
        package, _, rel = spec[len("pkg://"):].partition("/")
        try:
            root = importlib.resources.files(package)
        except ModuleNotFoundError as exc:
            raise MappingConfigError(
                f"robot.urdf: package {package!r} is not installed (pip install it, or give a "
                "file path)"
            ) from exc
        path = Path(str(root.joinpath(rel)))
    else:
        path = Path(spec)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
    if not path.exists():
        raise MappingConfigError(f"robot model file {spec!r} not found (looked at {path})")
    return path


def load_mapping(source: str | Path | dict) -> HandMappingConfig:
    """Load and validate a mapping file (a path, a name in ``configs/``, or a parsed dict).

    Raises:
        MappingConfigError: the file is missing or a field is invalid (the message names it).
    """
    if isinstance(source, dict):
        raw, src = dict(source), None
    else:
        path = Path(source)
        if not path.exists() and (CONFIG_DIR / f"{source}.toml").exists():
            path = CONFIG_DIR / f"{source}.toml"
        if not path.exists():
            names = sorted(p.stem for p in CONFIG_DIR.glob("*.toml"))
            raise MappingConfigError(
                f"mapping file {str(source)!r} not found; built-in mappings: {names}"
            )
        with path.open("rb") as fh:
            raw = tomllib.load(fh)
        src = str(path.resolve())
    raw.setdefault("source_path", src)
    if "s3" in raw:
        raw["s3"] = [(p["a"], p["b"]) if isinstance(p, dict) else p for p in raw["s3"]]
    try:
        cfg = HandMappingConfig.model_validate(raw)
    except ValidationError as exc:
        lines = [
            f"  {'.'.join(str(x) for x in err['loc'])}: {err['msg']}" for err in exc.errors()
        ]
        where = src or "mapping dict"
        raise MappingConfigError(f"invalid hand mapping {where}:\n" + "\n".join(lines)) from None
    if (cfg.robot.builtin is None) == (cfg.robot.urdf is None):
        raise MappingConfigError("robot: set exactly one of robot.builtin or robot.urdf")
    return cfg
