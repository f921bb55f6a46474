"""19-fibre data glove: fibre order, two-pose calibration (flat hand, fist) and a simulator.

Fibre order (``GloveSample.fibres``, sensor units): 15 flexion fibres — index, middle,
ring, little: MCP, PIP, DIP; thumb: CMC, MCP, IP — then 4 abduction fibres between
neighbouring fingers: thumb–index, index–middle, middle–ring, ring–little.

What each fibre sees (its *angle* [rad], a linear function of the 20 human DoF of
``common.human.hand``):

- a flexion fibre sees its joint's flexion (the thumb CMC fibre: CMC flex);
- thumb–index sees the thumb's CMC (palmar) abduction;
- index–middle sees ``abd_index − abd_middle``, middle–ring ``abd_middle − abd_ring``,
  ring–little ``abd_ring − abd_little`` (abduction positive toward the thumb).

Abduction fibres only see differences, so the inverse takes the middle finger as the
reference (``abd_middle = 0``) and integrates outward.

Calibration is per fibre linear: ``angle = (reading − offset) / gain``, from readings in
two known poses (``HandModel.pose("flat")``: flat hand, fingers spread; ``"fist"``: fingers
curled and together), which differ on every fibre.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from common.human.hand import DOF_NAMES, HandModel, default_hand

__all__ = [
    "CALIBRATION_POSES",
    "FIBRE_NAMES",
    "GloveCalibration",
    "GloveCalibrationError",
    "GloveSimulator",
    "N_FIBRES",
    "TwoPoseCalibrator",
    "calibrate_two_pose",
    "fibre_angles_rad",
    "q20_from_fibre_angles",
]

N_FIBRES = 19
_FINGERS4 = ("index", "middle", "ring", "little")

FIBRE_NAMES: tuple[str, ...] = (
    *(f"{f}_{j}" for f in _FINGERS4 for j in ("mcp", "pip", "dip")),
    "thumb_cmc", "thumb_mcp", "thumb_ip",
    "abd_thumb_index", "abd_index_middle", "abd_middle_ring", "abd_ring_little",
)  # fmt: skip


def _build_maps() -> tuple[np.ndarray, np.ndarray]:
    """``A`` (19×20): q20 → fibre angles; ``B`` (20×19): fibre angles → q20 (middle abd = 0)."""
    dof = {n: i for i, n in enumerate(DOF_NAMES)}
    A = np.zeros((N_FIBRES, 20))
    B = np.zeros((20, N_FIBRES))
    for k, name in enumerate(FIBRE_NAMES[:15]):
        finger, joint = name.split("_")
        if finger == "thumb":
            j = dof[{"cmc": "thumb_cmc_flex", "mcp": "thumb_mcp_flex", "ip": "thumb_ip"}[joint]]
        else:
            j = dof[f"{finger}_mcp_flex" if joint == "mcp" else f"{finger}_{joint}"]
        A[k, j] = 1.0
        B[j, k] = 1.0
    ti, im, mr, rl = 15, 16, 17, 18
    abd = {f: dof[f"{f}_mcp_abd"] for f in _FINGERS4}
    A[ti, dof["thumb_cmc_abd"]] = 1.0
    A[im, abd["index"]], A[im, abd["middle"]] = 1.0, -1.0
    A[mr, abd["middle"]], A[mr, abd["ring"]] = 1.0, -1.0
    A[rl, abd["ring"]], A[rl, abd["little"]] = 1.0, -1.0
    B[dof["thumb_cmc_abd"], ti] = 1.0
    B[abd["index"], im] = 1.0
    B[abd["ring"], mr] = -1.0
    B[abd["little"], mr] = -1.0
    B[abd["little"], rl] = -1.0
    return A, B


_A, _B = _build_maps()


def fibre_angles_rad(q20: np.ndarray) -> np.ndarray:
    """The angle [rad] each of the 19 fibres sees for human joint angles ``q20`` [rad]."""
    return np.asarray(q20, dtype=float) @ _A.T


def q20_from_fibre_angles(angles19_rad: np.ndarray) -> np.ndarray:
    """Human joint angles ``q20`` [rad] from fibre angles, middle-finger abduction = 0."""
    return np.asarray(angles19_rad, dtype=float) @ _B.T


class GloveCalibrationError(ValueError):
    """The calibration readings cannot give a gain for some fibre."""


@dataclass(frozen=True, eq=False)
class GloveCalibration:
    """Per-fibre linear calibration: ``angle_rad = (reading − offset) / gain``.

    Attributes:
        gain: (19,) sensor units per rad.
        offset: (19,) reading at angle 0 [sensor units].
    """

    gain: np.ndarray
    offset: np.ndarray

    def __post_init__(self) -> None:
        g = np.asarray(self.gain, dtype=float).reshape(-1)
        o = np.asarray(self.offset, dtype=float).reshape(-1)
        if g.shape != (N_FIBRES,) or o.shape != (N_FIBRES,):
            raise GloveCalibrationError(
                f"gain and offset need {N_FIBRES} values (FIBRE_NAMES order), "
                f"got {g.shape} and {o.shape}"
            )
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(o)) and np.all(g != 0.0)):
            raise GloveCalibrationError("gain must be finite and non-zero, offset finite")
        object.__setattr__(self, "gain", g)
        object.__setattr__(self, "offset", o)
        object.__setattr__(self, "_inv_gain", 1.0 / g)

    def angles_rad(self, readings: np.ndarray) -> np.ndarray:
        """Fibre angles [rad] from raw readings ``(..., 19)``."""
        return (np.asarray(readings, dtype=float) - self.offset) * self._inv_gain

    def q20(self, readings: np.ndarray, model: HandModel | None = None) -> np.ndarray:
        """Human joint angles ``(..., 20)`` [rad] from raw readings, clamped to the hand limits.

        Raises:
            ValueError: if the last dimension is not 19.
        """
        r = np.asarray(readings, dtype=float)
        if r.shape[-1:] != (N_FIBRES,):
            raise ValueError(f"glove readings must have shape (..., 19), got {r.shape}")
        return (model or default_hand()).clamp(q20_from_fibre_angles(self.angles_rad(r)))

    def to_dict(self) -> dict:
        """TOML/JSON friendly: lists of floats keyed by fibre name order."""
        return {
            "fibres": list(FIBRE_NAMES),
            "gain": self.gain.tolist(),
            "offset": self.offset.tolist(),
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> GloveCalibration:
        """Inverse of ``to_dict``; checks that the fibre order matches this module's."""
        fibres = tuple(d.get("fibres", FIBRE_NAMES))
        if fibres != FIBRE_NAMES:
            raise GloveCalibrationError(
                f"calibration fibre order {fibres} differs from FIBRE_NAMES {FIBRE_NAMES}"
            )
        return cls(gain=np.asarray(d["gain"], float), offset=np.asarray(d["offset"], float))


def calibrate_two_pose(
    flat_readings: np.ndarray,
    fist_readings: np.ndarray,
    model: HandModel | None = None,
    min_span: float = 1e-6,
) -> GloveCalibration:
    """Gains and offsets from readings taken in the flat-hand and fist poses.

    Args:
        flat_readings: (19,) or (N, 19) readings (averaged) while the operator holds
            ``model.pose("flat")``.
        fist_readings: the same for ``model.pose("fist")``.
        model: the operator's hand model (the poses' angles do not depend on the bone
            lengths; default adult hand).
        min_span: smallest reading change between the poses that counts as a live fibre.

    Raises:
        GloveCalibrationError: naming the fibres whose readings did not change (a dead or
            slipped fibre, or the operator did not change pose).
    """
    model = model or default_hand()
    r_flat = np.atleast_2d(np.asarray(flat_readings, dtype=float)).mean(axis=0)
    r_fist = np.atleast_2d(np.asarray(fist_readings, dtype=float)).mean(axis=0)
    if r_flat.shape != (N_FIBRES,) or r_fist.shape != (N_FIBRES,):
        raise GloveCalibrationError(f"readings must have 19 values, got {r_flat.shape}")
    a_flat = fibre_angles_rad(model.pose("flat"))
    a_fist = fibre_angles_rad(model.pose("fist"))
    span = r_fist - r_flat
    dead = np.flatnonzero(~np.isfinite(span) | (np.abs(span) < min_span))
    if dead.size:
        names = ", ".join(FIBRE_NAMES[i] for i in dead)
        raise GloveCalibrationError(
            f"fibres {names} read the same in the flat and fist poses: check the fibre and "
            "repeat the calibration, holding each pose"
        )
    gain = span / (a_fist - a_flat)
    offset = r_flat - gain * a_flat
    return GloveCalibration(gain=gain, offset=offset)


CALIBRATION_POSES = ("flat", "fist")


class TwoPoseCalibrator:
    """The flat + fist calibration as an operator performs it: hold a pose, say which.

    Every glove reading goes to :meth:`add`; :meth:`record` takes the mean of the newest
    ``window`` readings as that pose. Once both poses are recorded, :meth:`record` returns the
    calibration (and starts over, so a failed calibration is simply repeated).

    Args:
        window: readings averaged per pose (the newest ones).
        model: the operator's hand model (default adult hand).
    """

    def __init__(self, window: int, model: HandModel | None = None) -> None:
        if window < 1:
            raise ValueError(f"calibration window must be >= 1 reading, got {window}")
        self.model = model or default_hand()
        self.recent: deque[np.ndarray] = deque(maxlen=window)
        self.poses: dict[str, np.ndarray] = {}

    def add(self, readings: np.ndarray) -> None:
        """One glove reading (19 fibres, sensor units); copied."""
        self.recent.append(np.array(readings, dtype=float))

    def missing(self) -> tuple[str, ...]:
        """The poses still to record, in order."""
        return tuple(p for p in CALIBRATION_POSES if p not in self.poses)

    def record(self, pose: str) -> GloveCalibration | None:
        """Record the recent readings as ``pose`` ("flat" or "fist").

        Returns:
            The calibration once both poses are recorded, else None.

        Raises:
            GloveCalibrationError: an unknown pose, no reading yet, or fibres that read the
                same in both poses (both poses are then discarded: repeat the calibration).
        """
        if pose not in CALIBRATION_POSES:
            raise GloveCalibrationError(
                f"glove calibration needs pose='flat' (flat hand, fingers spread) or "
                f"pose='fist', got {pose!r}")
        if not self.recent:
            raise GloveCalibrationError("no glove reading received yet; is anything publishing "
                                        "operator/glove?")
        self.poses[pose] = np.mean(np.stack(self.recent), axis=0)
        if self.missing():
            return None
        flat, fist = self.poses["flat"], self.poses["fist"]
        self.poses.clear()
        return calibrate_two_pose(flat, fist, self.model)


class GloveSimulator:
    """A glove on one simulated operator: readings from joint angles, seeded.

    ``reading = offset + gain · (a + k · a²) + noise`` per fibre, with ``a`` the fibre angle
    [rad], a per-fibre gain (sensor units/rad), offset, quadratic nonlinearity ``k`` [1/rad]
    and Gaussian noise, all drawn from ``seed`` and unknown to the calibration.
    """

    def __init__(
        self,
        seed: int = 0,
        nominal_gain: float = 800.0,
        gain_spread: float = 0.3,
        nonlinearity_per_rad: float = 0.04,
        noise_units: float = 2.0,
    ) -> None:
        rng = np.random.default_rng(seed)
        self.gain = nominal_gain * rng.uniform(1 - gain_spread, 1 + gain_spread, N_FIBRES)
        self.offset = rng.uniform(1500.0, 2500.0, N_FIBRES)
        self.k_per_rad = rng.uniform(-nonlinearity_per_rad, nonlinearity_per_rad, N_FIBRES)
        self.noise_units = float(noise_units)
        self._rng = np.random.default_rng(rng.integers(2**63))

    def read(self, q20_rad: np.ndarray) -> np.ndarray:
        """Readings ``(..., 19)`` [sensor units] for human joint angles ``(..., 20)`` [rad]."""
        a = fibre_angles_rad(q20_rad)
        clean = self.offset + self.gain * (a + self.k_per_rad * a * a)
        return clean + self._rng.normal(0.0, self.noise_units, clean.shape)
