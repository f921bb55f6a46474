"""The arm mapper: IMU calibration → eq 5–6 → clutch + eq 7 → workspace bound → eq 8 IK.

    mapper = ArmMapper(ArmMapperParams())
    mapper.calibrate(imu_quats_in_calibration_pose)      # arm hanging, palm toward the body
    mapper.step(imu_quats)                               # disengaged: robot holds
    mapper.engage()                                      # references re-index here
    result = mapper.step(imu_quats)                      # result.q_rad → robot/arm/target

Input validation happens here, before any maths: NaN/Inf, wrong shapes or non-unit
quaternions raise :class:`ArmInputError` and are counted; nothing reaches the solver.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from common.human.arm import ArmShape, ImuCalibration, hand_position_m
from common.mapping.arm.clutch import Clutch, ClutchState
from common.mapping.arm.ik import ArmIK, IkParams, load_slave_arm
from common.mapping.arm.motion import MotionMap, MotionParams
from common.mapping.arm.workspace import Workspace
from common.rotations import QuaternionError, check_unit_quat, quat_from_matrix

__all__ = ["ArmInputError", "ArmMapper", "ArmMapperParams", "ArmStepResult", "HOME_Q_RAD"]

#: iiwa "ready" pose + wrist at zero (the simulated robot's home too) [rad].
HOME_Q_RAD = (0.0, 0.6, 0.0, -1.75, 0.0, 1.0, 0.0, 0.0, 0.0)


class ArmInputError(ValueError):
    """An IMU sample that must not reach the solver (NaN, wrong shape, non-unit)."""


class ArmMapperParams(BaseModel):
    """Arm mapping parameters; the paper names eq 7–8's symbols but gives no values."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    w_pos: float = Field(100.0, gt=0.0)
    """Eq 8 w_pos [1/m²]: with w_quat = 1, 1 cm of position error costs as much as ~11° of
    orientation error, so an unreachable orientation gives way before position does."""
    w_quat: float = Field(1.0, gt=0.0)
    """Eq 8 w_quat [-]."""
    beta: float = Field(1e-4, ge=0.0)
    """Eq 8 β [1/rad²]: smoothness toward the previous solution (and singularity damping)."""
    orientation_cost: Literal["chordal", "paper"] = "chordal"
    """Eq 8's orientation term: "paper" (1 − |⟨⟩|)², quartic near the optimum so the β term
    makes it lag by ~2° while tracking (measured, benchmarks/arm.py); "chordal" 1 − ⟨⟩²."""
    rho: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Eq 7 ρ1..ρ3, per robot-base axis [-]."""
    q_base_from_body: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """Fixed rotation operator body frame → robot base frame [w, x, y, z]."""
    orientation_mode: Literal["relative", "absolute"] = "relative"
    """quat_TA composition (common.mapping.arm.motion)."""
    q_body_from_world: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """IMU world frame → operator body frame (heading), used at calibration."""
    arm_shape: ArmShape = Field(default_factory=ArmShape)
    """Operator's L_u, L_f, L_p (eq 5)."""
    workspace: Workspace = Field(default_factory=Workspace)
    ik_frame: Literal["palm_center", "hand_base", "iiwa_flange"] = "palm_center"
    q_home_rad: tuple[float, ...] = HOME_Q_RAD
    """Slave-arm pose assumed before the first engagement [rad] (9 values)."""
    max_solve_time_s: float = Field(0.8e-3, gt=0.0)
    """NLopt maxtime per frame [s]."""
    max_evals: int = Field(40, ge=1)
    predictor_steps: int = Field(1, ge=0)
    """Gauss-Newton warm-start steps before SLSQP (common.mapping.arm.ik.IkParams)."""
    xtol_abs_rad: float = Field(1e-5, gt=0.0)
    ftol_abs: float = Field(1e-10, gt=0.0)
    reach_tol_pos_m: float = Field(0.005, gt=0.0)
    """Position error above which a solve's status is ``unreachable`` [m]."""
    reach_tol_rot_rad: float = Field(0.0524, gt=0.0)
    """Orientation error above which a solve's status is ``unreachable`` [rad] (3°)."""
    quat_norm_tol: float = Field(0.01, gt=0.0)
    """IMU quaternions whose norm differs from 1 by more are rejected."""

    def ik_params(self) -> IkParams:
        return IkParams(
            w_pos=self.w_pos,
            w_quat=self.w_quat,
            beta=self.beta,
            orientation_cost=self.orientation_cost,
            max_time_s=self.max_solve_time_s,
            max_evals=self.max_evals,
            xtol_abs_rad=self.xtol_abs_rad,
            ftol_abs=self.ftol_abs,
            predictor_steps=self.predictor_steps,
        )

    def motion_params(self) -> MotionParams:
        return MotionParams(
            rho=self.rho, q_base_from_body=self.q_base_from_body, orientation=self.orientation_mode
        )


class ArmStepResult(NamedTuple):
    """One mapper step. ``q_rad`` (9,) is what to send (the held pose unless engaged)."""

    q_rad: np.ndarray
    status: str  # ok | clamped | unreachable | disengaged | uncalibrated
    pos_err_m: float
    rot_err_rad: float
    solve_time_s: float
    target_pos_m: np.ndarray | None
    target_quat: np.ndarray | None
    engaged: bool
    fallback: bool


class ArmMapper:
    """Calibration, clutch, eq 5–7 and the eq 8 IK for one operator and one robot arm."""

    def __init__(self, params: ArmMapperParams | None = None, ik: ArmIK | None = None) -> None:
        self.params = params or ArmMapperParams()
        p = self.params
        self.ik = ik or ArmIK(load_slave_arm(p.ik_frame), p.ik_params())
        home = np.asarray(p.q_home_rad, float)
        if home.shape != (self.ik.n,):
            raise ValueError(f"q_home_rad needs {self.ik.n} values, got {home.shape}")
        self.q_rad = np.clip(home, self.ik.lower_rad, self.ik.upper_rad)
        self.motion = MotionMap(p.motion_params())
        self.workspace = p.workspace
        self.clutch = Clutch()
        self.calibration: ImuCalibration | None = None
        self._human_pos_m: np.ndarray | None = None
        self._human_quat: np.ndarray | None = None
        self.counters = {
            "steps": 0,
            "rejected": 0,
            "solves": 0,
            "fallbacks": 0,
            "clamped": 0,
            "unreachable": 0,
            "engagements": 0,
            "calibrations": 0,
        }

    # ------------------------------------------------------------------ inputs
    def _validated(self, imu_quats: np.ndarray, name: str = "IMU sample") -> np.ndarray:
        q = np.asarray(imu_quats, dtype=float)
        if q.shape[-2:] != (3, 4):
            self.counters["rejected"] += 1
            raise ArmInputError(
                f"{name} must be (3, 4) quaternions [w, x, y, z] for upper arm, forearm, hand; "
                f"got shape {q.shape}"
            )
        try:
            return check_unit_quat(q, tol=self.params.quat_norm_tol, name=name)
        except QuaternionError as exc:
            self.counters["rejected"] += 1
            raise ArmInputError(str(exc)) from exc

    def _human_pose(self, imu_quats: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq 5–6: palm position [m] and palm quaternion in the body frame."""
        links = self.calibration.link_quats(imu_quats)
        return hand_position_m(links, self.params.arm_shape), links[2]

    # ------------------------------------------------------------------ actions
    def calibrate(self, imu_quats: np.ndarray) -> ImuCalibration:
        """IMU calibration from readings ``(3, 4)`` or ``(N, 3, 4)`` taken with the arm hanging
        down, palm toward the body. Leaves the clutch disengaged.

        Raises:
            ArmInputError: on NaN or non-unit readings.
        """
        q = self._validated(imu_quats, name="calibration readings")
        self.calibration = ImuCalibration.from_calibration_pose(
            q, np.asarray(self.params.q_body_from_world, float)
        )
        self.clutch.calibrated()
        self.counters["calibrations"] += 1
        last = q if q.ndim == 2 else q[-1]
        self._human_pos_m, self._human_quat = self._human_pose(last)
        return self.calibration

    def engage(
        self, imu_quats: np.ndarray | None = None, q_robot_rad: np.ndarray | None = None
    ) -> bool:
        """Engage the clutch; re-index so the target starts at the robot's current pose.

        Args:
            imu_quats: current IMU readings (default: the last sample ``step`` saw).
            q_robot_rad: the robot's current slave-arm joints [rad] (default: the last
                target this mapper sent, which the robot holds while disengaged).

        Returns True if newly engaged (False: already engaged, nothing changed).

        Raises:
            common.mapping.arm.clutch.ClutchError: before calibration.
            ArmInputError: on invalid readings.
        """
        if imu_quats is not None and self.clutch.state is not ClutchState.UNCALIBRATED:
            self._human_pos_m, self._human_quat = self._human_pose(self._validated(imu_quats))
        if not self.clutch.engage():
            return False
        if q_robot_rad is not None:
            q = np.asarray(q_robot_rad, float)
            if q.shape != (self.ik.n,) or not np.all(np.isfinite(q)):
                self.clutch.disengage()
                raise ArmInputError(f"q_robot_rad must be {self.ik.n} finite angles, got {q}")
            self.q_rad = np.clip(q, self.ik.lower_rad, self.ik.upper_rad)
        robot_pos, robot_R = self.ik.fk(self.q_rad)
        self.motion.reindex(self._human_pos_m, self._human_quat, robot_pos,
                            quat_from_matrix(robot_R))  # fmt: skip
        self.counters["engagements"] += 1
        return True

    def disengage(self) -> None:
        """Release the clutch: the robot holds ``q_rad``; the operator may move freely."""
        self.clutch.disengage()

    # ------------------------------------------------------------------ per frame
    def step(self, imu_quats: np.ndarray) -> ArmStepResult:
        """Map one IMU sample ``(3, 4)`` (upper arm, forearm, hand; IMU world frame).

        Raises:
            ArmInputError: on NaN/Inf, a wrong shape or non-unit quaternions (counted in
                ``counters["rejected"]``); the state is unchanged.
        """
        q_imu = self._validated(imu_quats)
        if q_imu.ndim != 2:
            self.counters["rejected"] += 1
            raise ArmInputError("step takes one sample (3, 4), not a batch")
        self.counters["steps"] += 1
        state = self.clutch.state
        if state is ClutchState.UNCALIBRATED:
            return self._hold("uncalibrated")
        self._human_pos_m, self._human_quat = self._human_pose(q_imu)
        if state is ClutchState.DISENGAGED:
            return self._hold("disengaged")
        pos_t, quat_t = self.motion.target(self._human_pos_m, self._human_quat)
        pos_c, clamped = self.workspace.clamp(pos_t)
        r = self.ik.solve(pos_c, quat_t, self.q_rad)
        self.counters["solves"] += 1
        self.q_rad = r.q_rad
        p = self.params
        if r.fallback:
            self.counters["fallbacks"] += 1
        if r.pos_err_m > p.reach_tol_pos_m or r.rot_err_rad > p.reach_tol_rot_rad:
            status = "unreachable"
            self.counters["unreachable"] += 1
        elif clamped:
            status = "clamped"
            self.counters["clamped"] += 1
        else:
            status = "ok"
        return ArmStepResult(r.q_rad.copy(), status, r.pos_err_m, r.rot_err_rad,
                             r.solve_time_s, pos_c, quat_t, True, r.fallback)  # fmt: skip

    def _hold(self, status: str) -> ArmStepResult:
        return ArmStepResult(self.q_rad.copy(), status, 0.0, 0.0, 0.0, None, None, False, False)
