"""Eq 8: slave-arm IK (7 iiwa joints + 2 wrist joints) with NLopt LD_SLSQP and Pinocchio gradients.

    min_q  w_pos ‖pos(q) − pos_TA‖² + w_quat · E_rot(q) + β ‖q − q_{t−1}‖²,   lower ≤ q ≤ upper

with ``E_rot = (1 − |⟨quat(q), quat_TA⟩|)²`` (``orientation_cost="paper"``, eq 8 as printed) or
``E_rot = 1 − ⟨quat(q), quat_TA⟩²`` (``"chordal"`` = sin²(θ/2), quadratic near the optimum
where the paper's form is quartic). Both use ``|⟨q1, q2⟩| = ½·sqrt(1 + tr(R_TAᵀ R))``, which is
the quaternion inner product with the sign ambiguity (double cover) removed by construction,
so no quaternion of the current pose is ever formed.

Each objective evaluation runs one Pinocchio frame Jacobian (which also places the frame:
one FK pass); everything else is small fixed-size numpy on preallocated arrays.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from common.rotations import check_unit_quat

__all__ = ["ArmIK", "IkParams", "IkResult", "SlaveArmModel", "load_slave_arm"]

IK_FRAMES = ("palm_center", "hand_base", "iiwa_flange")
_EMPTY = np.empty(0)


@dataclass(frozen=True)
class IkParams:
    """Eq 8 weights and the solver's budget.

    Attributes:
        w_pos: eq 8 position weight [1/m²]. The paper gives no value; with w_quat = 1,
            100 m⁻² makes 1 cm of position error cost about as much as 11° of orientation
            error, so an unreachable orientation gives way before position does.
        w_quat: eq 8 orientation weight [-].
        beta: eq 8 smoothness weight β [1/rad²]; small, so the previous solution pulls the
            arm only along directions the task leaves free (null space, singularities).
        orientation_cost: ``"paper"`` (1 − |⟨⟩|)² or ``"chordal"`` 1 − ⟨⟩² (see module doc).
        max_time_s: wall-clock budget per solve (NLopt maxtime) [s].
        max_evals: objective evaluations per solve.
        xtol_abs_rad: stop when a step changes every joint by less than this [rad].
        ftol_abs: stop when eq 8's value changes by less than this.
        predictor_steps: Gauss-Newton steps on eq 8's residuals from the warm start before
            SLSQP runs (0: SLSQP from the previous solution alone). NLopt's SLSQP restarts
            its quasi-Newton Hessian at identity on every call, so from the previous
            solution it spends ~20 evaluations per frame; one damped Gauss-Newton step
            (β is the damping) lands next to the optimum and SLSQP then converges in a
            few evaluations. The answer is still SLSQP's optimum of eq 8.
    """

    w_pos: float = 100.0
    w_quat: float = 1.0
    beta: float = 1e-4
    orientation_cost: Literal["paper", "chordal"] = "chordal"
    max_time_s: float = 0.8e-3
    max_evals: int = 40
    xtol_abs_rad: float = 1e-5
    ftol_abs: float = 1e-10
    predictor_steps: int = 1

    def __post_init__(self) -> None:
        if min(self.w_pos, self.w_quat) <= 0 or self.beta < 0:
            raise ValueError("IkParams: w_pos and w_quat must be > 0 and beta >= 0")
        if self.orientation_cost not in ("paper", "chordal"):
            raise ValueError(
                f"IkParams.orientation_cost must be 'paper' or 'chordal', "
                f"got {self.orientation_cost!r}"
            )
        if self.max_time_s <= 0 or self.max_evals < 1:
            raise ValueError("IkParams: max_time_s must be > 0 and max_evals >= 1")


class IkResult(NamedTuple):
    """One IK solve. ``q_rad`` (9,) is always finite and within limits."""

    q_rad: np.ndarray
    pos_err_m: float
    rot_err_rad: float
    solve_time_s: float
    evals: int
    fallback: bool  # True: the solver failed and ``q_rad`` is the last good solution


@dataclass
class SlaveArmModel:
    """The 9-DoF slave arm as a Pinocchio model (hand joints but the wrist locked at zero)."""

    model: object  # pinocchio.Model
    frame_id: int
    frame_name: str
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    joint_names: tuple[str, ...]

    def fk(self, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(pos_m (3,), R (3, 3))`` of the IK frame in the robot base frame."""
        import pinocchio as pin

        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, np.asarray(q_rad, float))
        M = data.oMf[self.frame_id]
        return M.translation.copy(), M.rotation.copy()


def load_slave_arm(frame: str = "palm_center") -> SlaveArmModel:
    """Reduce the robot model (``common.models.robot``) to the 9 slave-arm joints.

    Locking the 23 finger/palm joints keeps FK and Jacobians to the 9 joints that move the
    palm. ``frame`` is one of ``IK_FRAMES``.

    Raises:
        KeyError: for an unknown frame (lists the valid ones).
    """
    import pinocchio as pin

    from common.models.robot import SLAVE_ARM_JOINT_NAMES, joint_limits_rad, load_robot_pinocchio

    if frame not in IK_FRAMES:
        raise KeyError(f"unknown IK frame {frame!r}; valid: {', '.join(IK_FRAMES)}")
    full = load_robot_pinocchio()
    lock = [
        full.getJointId(n) for n in list(full.names)[1:] if n not in SLAVE_ARM_JOINT_NAMES
    ]
    reduced = pin.buildReducedModel(full, lock, pin.neutral(full))
    names = tuple(reduced.names)[1:]
    if names != tuple(SLAVE_ARM_JOINT_NAMES):
        raise RuntimeError(
            f"reduced model joint order {names} differs from {SLAVE_ARM_JOINT_NAMES}; "
            "the IK assumes wire order equals Pinocchio order"
        )
    # 'hand_base' is both a body and a site: take the site (OP_FRAME).
    ids = [
        i
        for i, f in enumerate(reduced.frames)
        if f.name == frame and f.type == pin.FrameType.OP_FRAME
    ]
    if not ids:
        raise KeyError(f"frame {frame!r} not in the robot model")
    lo, hi = joint_limits_rad(SLAVE_ARM_JOINT_NAMES)
    return SlaveArmModel(reduced, ids[0], frame, lo, hi, tuple(SLAVE_ARM_JOINT_NAMES))


class ArmIK:
    """Warm-started eq 8 solver over the 9-DoF slave arm. Not thread-safe (one per thread)."""

    def __init__(self, arm: SlaveArmModel | None = None, params: IkParams | None = None) -> None:
        import nlopt
        import pinocchio as pin

        self.arm = arm or load_slave_arm()
        self.params = params or IkParams()
        self._pin = pin
        self._model = self.arm.model
        self._data = self._model.createData()
        self._fid = self.arm.frame_id
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        n = self._model.nq
        self.n = n
        self.lower_rad = self.arm.lower_rad.copy()
        self.upper_rad = self.arm.upper_rad.copy()
        # Preallocated per-solve state, written in place by solve().
        self._pos_t = np.zeros(3)
        self._R_t = np.eye(3)
        self._R_tT = np.eye(3)
        self._v6 = np.zeros(6)
        self._g = np.zeros(n)
        # NLopt minimises eq 8 divided by w_pos: SLSQP starts every solve from an identity
        # Hessian, and with this scale that guess matches the position curvature (JᵀJ ~ 1),
        # which halves the evaluations per solve. The minimiser is unchanged.
        self._scale = 1.0 / float(self.params.w_pos)
        self._w_pos = 1.0
        self._w_quat = float(self.params.w_quat) * self._scale
        self._beta = float(self.params.beta) * self._scale
        # Levenberg floor so the predictor stays bounded even with beta = 0.
        self._damping_eye = max(self._beta, 1e-8) * np.eye(n)
        self._q_prev = np.zeros(n)
        self._best_x = np.zeros(n)
        self._best_f = np.inf
        self._evals = 0
        self._paper = self.params.orientation_cost == "paper"
        opt = nlopt.opt(nlopt.LD_SLSQP, n)
        opt.set_lower_bounds(self.lower_rad)
        opt.set_upper_bounds(self.upper_rad)
        opt.set_min_objective(self._objective)
        opt.set_maxtime(self.params.max_time_s)
        opt.set_maxeval(self.params.max_evals)
        opt.set_xtol_abs(self.params.xtol_abs_rad)
        opt.set_ftol_abs(self.params.ftol_abs * self._scale)
        self._opt = opt
        self._nlopt = nlopt
        self.fallbacks = 0
        self.last_cpu_time_s = 0.0

    # ------------------------------------------------------------------ objective
    def _objective(self, x: np.ndarray, grad: np.ndarray) -> float:
        """Eq 8 value and, when NLopt asks (``grad.size > 0``), its analytic gradient.

        Written for few numpy calls: at 9 joints the cost is call overhead, not flops.
        """
        self._evals += 1
        J = self._pin.computeFrameJacobian(self._model, self._data, x, self._fid, self._lwa)
        M = self._data.oMf[self._fid]
        e = M.translation - self._pos_t
        A = M.rotation @ self._R_tT  # R·R_TAᵀ: identity at the target orientation
        Af = A.ravel()
        tr = float(Af[0] + Af[4] + Af[8])
        s = 0.5 * np.sqrt(max(1.0 + tr, 1e-18))  # |⟨q, q_TA⟩| = cos(θ/2)
        dq = x - self._q_prev
        e2 = float(e @ e)
        d2 = float(dq @ dq)
        if self._paper:
            f = self._w_pos * e2 + self._w_quat * (1.0 - s) ** 2 + self._beta * d2
        else:
            f = self._w_pos * e2 + self._w_quat * (1.0 - s * s) + self._beta * d2
        if grad.size:
            # d tr(R R_TAᵀ)/dq_j = ω_j · a, a the axial vector of A − Aᵀ, ω_j = J_ang[:, j].
            if self._paper:
                coef = -2.0 * self._w_quat * (1.0 - s) / (8.0 * max(s, 1e-9))
            else:
                coef = -0.25 * self._w_quat
            v = self._v6
            v[:3] = e
            v[:3] *= 2.0 * self._w_pos
            B = (A - A.T).ravel()
            v[3] = coef * B[5]
            v[4] = coef * B[6]
            v[5] = coef * B[1]
            np.dot(v, J, out=self._g)
            dq *= 2.0 * self._beta
            self._g += dq
            grad[:] = self._g
        if f < self._best_f:
            self._best_f = f
            self._best_x[:] = x
        return f

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        pos_target_m: np.ndarray,
        quat_target: np.ndarray,
        q_prev_rad: np.ndarray,
    ) -> IkResult:
        """Solve eq 8 warm-started at ``q_prev_rad`` (also eq 8's q_{t−1}).

        Args:
            pos_target_m: (3,) target position of the IK frame in the robot base frame [m].
            quat_target: (4,) target orientation ``[w, x, y, z]`` (unit; either sign).
            q_prev_rad: (9,) previous solution [rad]; clipped into the limits.

        Raises:
            ValueError / QuaternionError: on NaN/Inf or non-unit input, before the solver
                runs (the caller drops the sample).
        """
        pos = np.asarray(pos_target_m, dtype=float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"pos_target_m must be 3 finite values [m], got {pos}")
        quat = np.asarray(quat_target, dtype=float)
        if quat.shape != (4,) or not math.isfinite(n2 := float(quat @ quat)) or abs(n2 - 1) > 2e-3:
            quat = check_unit_quat(quat, name="quat_target")  # raises with the details
        q0 = np.asarray(q_prev_rad, dtype=float)
        if q0.shape != (self.n,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q_prev_rad must be {self.n} finite angles [rad], got {q0}")
        t0 = time.perf_counter()
        c0 = time.thread_time()
        self._pos_t[:] = pos
        self._R_t[:] = self._pin.Quaternion(*quat.tolist()).matrix()  # (w, x, y, z)
        self._R_tT[:] = self._R_t.T
        np.clip(q0, self.lower_rad, self.upper_rad, out=self._q_prev)
        self._best_f = np.inf
        x0 = self._q_prev.copy()
        if self.params.predictor_steps == 0:
            self._objective(x0, _EMPTY)  # holding still is the baseline best
        for k in range(self.params.predictor_steps):
            self._gauss_newton_step(x0, record_start=k == 0)
        self._evals = 0
        fallback = False
        try:
            self._opt.optimize(x0)
        except self._nlopt.RoundoffLimited:
            pass  # the best point seen is valid; SLSQP often ends so at the optimum
        except (RuntimeError, ValueError):
            fallback = True  # NLopt failure: keep the last good solution
        q = self._best_x.copy()
        if fallback or not (np.isfinite(self._best_f) and np.all(np.isfinite(q))):
            fallback = True
            self.fallbacks += 1
            q[:] = self._q_prev
        q = np.clip(q, self.lower_rad, self.upper_rad)
        dt = time.perf_counter() - t0
        self.last_cpu_time_s = time.thread_time() - c0  # excludes preemption (benchmarks)
        pos_err, rot_err = self.errors(q, pos, self._R_t)
        return IkResult(q, pos_err, rot_err, dt, self._evals, fallback)

    def _gauss_newton_step(self, x: np.ndarray, record_start: bool = False) -> None:
        """In place: one damped Gauss-Newton step on eq 8 (chordal form), clipped to limits.

        Residuals ``√w_pos·e``, ``½√w_quat·φ`` (φ: rotation vector of R·R_TAᵀ, since
        sin²(θ/2) ≈ θ²/4) and ``√β·(q − q_{t−1})``; β doubles as the damping that keeps the
        step bounded at singularities. ``record_start``: also record eq 8 at the start point
        as the best seen (holding still is the baseline), reusing this step's kinematics.
        """
        J = self._pin.computeFrameJacobian(self._model, self._data, x, self._fid, self._lwa)
        M = self._data.oMf[self._fid]
        e = M.translation - self._pos_t
        A = M.rotation @ self._R_tT
        dq = x - self._q_prev
        if record_start:
            Af = A.ravel()
            s = 0.5 * math.sqrt(max(1.0 + float(Af[0] + Af[4] + Af[8]), 1e-18))
            rot = (1.0 - s) ** 2 if self._paper else 1.0 - s * s
            f = self._w_pos * float(e @ e) + self._w_quat * rot + self._beta * float(dq @ dq)
            if f < self._best_f:
                self._best_f = f
                self._best_x[:] = x
        phi = self._pin.log3(A)
        Jp, Jw = J[:3], J[3:]
        wq = 0.25 * self._w_quat
        H = self._w_pos * (Jp.T @ Jp) + wq * (Jw.T @ Jw) + self._damping_eye
        g = self._w_pos * (Jp.T @ e) + wq * (Jw.T @ phi) + self._beta * dq
        x -= np.linalg.solve(H, g)
        np.clip(x, self.lower_rad, self.upper_rad, out=x)

    def errors(
        self, q_rad: np.ndarray, pos_m: np.ndarray, R_target: np.ndarray
    ) -> tuple[float, float]:
        """``(position error [m], rotation error [rad])`` of the IK frame at ``q_rad``."""
        self._pin.forwardKinematics(self._model, self._data, q_rad)
        M = self._pin.updateFramePlacement(self._model, self._data, self._fid)
        pos_err = float(np.linalg.norm(M.translation - pos_m))
        c = (float(np.vdot(M.rotation, R_target)) - 1.0) * 0.5  # vdot = tr(R R_TAᵀ)
        return pos_err, math.acos(min(1.0, max(-1.0, c)))

    def fk(self, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(pos_m, R)`` of the IK frame at ``q_rad`` (uses this solver's data)."""
        self._pin.framesForwardKinematics(self._model, self._data, np.asarray(q_rad, float))
        M = self._data.oMf[self._fid]
        return M.translation.copy(), M.rotation.copy()
