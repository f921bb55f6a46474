"""Robot hand kinematics for the mappers: point positions and the world-frame joint Jacobian.

One evaluation is one ``computeJointJacobians`` (which includes the forward kinematics) plus
one ``updateFramePlacements``; the gradient of any loss on the point positions follows from
the world-frame joint Jacobian ``data.J`` (principle of virtual work:
``kernels.point_force_to_q``), instead of one ``getFrameJacobian`` call per point.

The optimisation variable ``u`` holds the free (actuated) joints; coupled joints follow them
affinely, ``q = B u + c`` (DIP from PIP on the CASIA hand, URDF mimic joints elsewhere).
Locked joints (the wrist, owned by the arm mapper) are removed from the model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from common.mapping.hand import kernels
from common.mapping.hand.errors import MappingConfigError

# The clip ufunc itself: np.clip's Python wrapper costs more than the clipping (hot paths).
try:
    from numpy._core.umath import clip as clip_ufunc  # numpy >= 2
except ImportError:  # numpy 1.26
    from numpy.core.umath import clip as clip_ufunc


@dataclass(frozen=True)
class Coupling:
    """``q[joint] = ratio * q[master] + offset_rad`` (a DIP coupled to its PIP, a URDF mimic)."""

    joint: str
    master: str
    ratio: float
    offset_rad: float = 0.0


@dataclass(frozen=True)
class PointSpec:
    """A point on the robot: a Pinocchio frame plus an offset in that frame [m]."""

    name: str
    frame: str
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _single_dof_joint_names(model: pin.Model) -> list[str]:
    names = []
    for jid in range(1, model.njoints):
        if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
            raise MappingConfigError(
                f"joint {model.names[jid]!r} has nq={model.joints[jid].nq}: the hand mappers "
                "support 1-DoF joints only; lock it in [robot].locked_joints"
            )
        names.append(model.names[jid])
    return names


def _frame_translation_view(model: pin.Model, data: pin.Data) -> np.ndarray | None:
    """A live (nframes, 3) numpy view of every ``data.oMf[i].translation``, or None.

    Pinocchio keeps ``oMf`` in one aligned std::vector and eigenpy hands out views into it,
    so one strided view reads all frame positions in a single numpy call instead of one
    Python call per frame. The layout is checked here (after an FK at a random q); if it
    is not what this expects, callers fall back to reading frame by frame.
    """
    n = model.nframes
    if n < 2:
        return None
    first = data.oMf[0].translation
    addr = [data.oMf[i].translation.__array_interface__["data"][0] for i in range(n)]
    stride = addr[1] - addr[0]
    if any(b - a != stride for a, b in zip(addr[:-1], addr[1:], strict=True)):
        return None
    view = np.lib.stride_tricks.as_strided(first, shape=(n, 3),
                                           strides=(stride, first.strides[0]), writeable=False)
    q = pin.randomConfiguration(model) if np.all(np.isfinite(model.upperPositionLimit)) \
        else pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    expected = np.array([data.oMf[i].translation for i in range(n)])
    return view if np.array_equal(view, expected) else None


class HandKinematics:
    """Point positions and point-loss gradients of a robot hand over its free joints."""

    def __init__(
        self,
        full_model: pin.Model,
        points: Sequence[PointSpec],
        *,
        locked_joints_rad: Mapping[str, float] | None = None,
        couplings: Sequence[Coupling] = (),
    ) -> None:
        """Build the reduced model and the coupling map.

        Args:
            full_model: the hand as Pinocchio loaded it (1-DoF joints only).
            points: robot points the mapping uses (fingertips, S3 joints, the wrist).
            locked_joints_rad: joints removed from the optimisation, at these values [rad].
            couplings: joints that follow another joint affinely.

        Raises:
            MappingConfigError: an unknown joint or frame (the message lists the valid ones).
        """
        locked = dict(locked_joints_rad or {})
        all_joints = _single_dof_joint_names(full_model)
        for name in locked:
            if name not in all_joints:
                raise MappingConfigError(
                    f"robot.locked_joints: unknown joint {name!r}; valid joints: {all_joints}"
                )
        q_ref = pin.neutral(full_model)
        lock_ids = []
        for name, value in locked.items():
            jid = full_model.getJointId(name)
            q_ref[full_model.joints[jid].idx_q] = value
            lock_ids.append(jid)
        self.model = (
            pin.buildReducedModel(full_model, lock_ids, q_ref) if lock_ids else full_model.copy()
        )
        self.joint_names: list[str] = _single_dof_joint_names(self.model)
        self.nq = self.model.nq
        name_to_q = {n: self.model.joints[self.model.getJointId(n)].idx_q for n in self.joint_names}

        # q = B u + c over the free joints.
        dependent = {}
        for cp in couplings:
            for field, name in (("joint", cp.joint), ("master", cp.master)):
                if name not in name_to_q:
                    raise MappingConfigError(
                        f"robot.coupling.{field}: unknown or locked joint {name!r}; "
                        f"valid joints: {self.joint_names}"
                    )
            dependent[cp.joint] = cp
        for cp in dependent.values():
            if cp.master in dependent:
                raise MappingConfigError(
                    f"robot.coupling: master {cp.master!r} of {cp.joint!r} is itself coupled; "
                    "chain couplings to the free joint directly"
                )
        self.free_joint_names = [n for n in self.joint_names if n not in dependent]
        self.nu = len(self.free_joint_names)
        u_index = {n: i for i, n in enumerate(self.free_joint_names)}
        self.B = np.zeros((self.nq, self.nu))
        self.c_rad = np.zeros(self.nq)
        for name in self.joint_names:
            iq = name_to_q[name]
            if name in dependent:
                cp = dependent[name]
                self.B[iq, u_index[cp.master]] = cp.ratio
                self.c_rad[iq] = cp.offset_rad
            else:
                self.B[iq, u_index[name]] = 1.0
        # Column order of q follows idx_q; keep the names in that order too.
        order = np.argsort([name_to_q[n] for n in self.joint_names])
        self.joint_names = [self.joint_names[i] for i in order]

        self.q_lower_rad = self.model.lowerPositionLimit.copy()
        self.q_upper_rad = self.model.upperPositionLimit.copy()
        free_q = [name_to_q[n] for n in self.free_joint_names]
        self._free_q = np.asarray(free_q, dtype=int)
        self.u_lower_rad = self.q_lower_rad[free_q].copy()
        self.u_upper_rad = self.q_upper_rad[free_q].copy()
        # Dependent joints must stay in their own limits: shrink the master's bounds.
        for cp in dependent.values():
            iq = name_to_q[cp.joint]
            iu = u_index[cp.master]
            lo = (self.q_lower_rad[iq] - cp.offset_rad) / cp.ratio
            hi = (self.q_upper_rad[iq] - cp.offset_rad) / cp.ratio
            lo, hi = min(lo, hi), max(lo, hi)
            self.u_lower_rad[iu] = max(self.u_lower_rad[iu], lo)
            self.u_upper_rad[iu] = min(self.u_upper_rad[iu], hi)
        if np.any(self.u_lower_rad > self.u_upper_rad):
            raise MappingConfigError(
                "robot.coupling: a coupling ratio/offset leaves no feasible range for "
                f"{[n for n, lo, hi in zip(self.free_joint_names, self.u_lower_rad, self.u_upper_rad, strict=True) if lo > hi]}"  # noqa: E501
            )

        # Points: frame ids, offsets, and which velocity columns move each point.
        frame_names = [f.name for f in self.model.frames]
        self.point_names = [p.name for p in points]
        self._frame_ids = []
        self.support_mask = np.zeros((len(points), self.model.nv))
        for k, p in enumerate(points):
            if not self.model.existFrame(p.frame):
                raise MappingConfigError(
                    f"frame {p.frame!r} (point {p.name!r}) is not in the robot model; "
                    f"valid frames: {sorted(set(frame_names) - {'universe'})}"
                )
            fid = self.model.getFrameId(p.frame)
            if any(p.offset_m):
                # An offset point becomes its own frame, so FK places it in C++.
                base = self.model.frames[fid]
                placement = base.placement * pin.SE3(np.eye(3), np.asarray(p.offset_m, float))
                fid = self.model.addFrame(
                    pin.Frame(f"_point_{p.name}", base.parentJoint, fid, placement,
                              pin.FrameType.OP_FRAME)
                )
            self._frame_ids.append(fid)
            parent = self.model.frames[fid].parentJoint
            for jid in self.model.supports[parent]:
                if jid > 0:
                    self.support_mask[k, self.model.joints[jid].idx_v] = 1.0
        self.data = self.model.createData()
        # World-frame joint Jacobian (6, nv), rows 0-2 linear, 3-5 angular: a view into
        # data.J, which Pinocchio fills in place (reading the property costs a wrapper each).
        self.J = self.data.J
        self._frame_ids_arr = np.asarray(self._frame_ids, dtype=int)
        self._oMf_translation = _frame_translation_view(self.model, self.data)
        self.n_points = len(points)
        # Preallocated buffers reused by every evaluation.
        self.q_rad = self.c_rad.copy()
        self.pos_m = np.zeros((self.n_points, 3))
        self._jp = np.zeros((self.n_points, 3, self.model.nv))
        self._support_3 = self.support_mask[:, None, :].copy()

    # ------------------------------------------------------------------ q <-> u
    def expand(self, u_rad: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Full joint vector q = B u + c [rad] (reduced model order)."""
        out = self.q_rad if out is None else out
        kernels.expand(self.B, np.asarray(u_rad, dtype=np.float64), self.c_rad, out)
        return out

    def free_from_q(self, q_rad: np.ndarray) -> np.ndarray:
        """The free joints of a full joint vector [rad]."""
        return np.asarray(q_rad)[self._free_q]

    def clamp_free(self, u_rad: np.ndarray) -> np.ndarray:
        """Free joints clipped to their (coupling-aware) limits [rad]."""
        return clip_ufunc(u_rad, self.u_lower_rad, self.u_upper_rad)

    # ------------------------------------------------------------------ evaluation
    def update(self, u_rad: np.ndarray, with_jacobian: bool = True) -> np.ndarray:
        """Run FK (and the joint Jacobians) at u; returns the point positions [m], (K, 3).

        The returned array is an internal buffer, overwritten by the next call.
        """
        q = self.expand(u_rad)
        if with_jacobian:
            pin.computeJointJacobians(self.model, self.data, q)
        else:
            pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        if self._oMf_translation is not None:
            self._oMf_translation.take(self._frame_ids_arr, axis=0, out=self.pos_m)
        else:
            oMf = self.data.oMf
            for k, fid in enumerate(self._frame_ids):
                self.pos_m[k] = oMf[fid].translation
        return self.pos_m

    def point_jacobians(self) -> np.ndarray:
        """World position Jacobians of the points at the last ``update``, (K, 3, nv).

        Column j of point k: M_kj (v_j + w_j x p_k), from the world-frame ``data.J``.
        """
        J = self.J
        lin, w = J[:3], J[3:]
        P = self.pos_m
        out = self._jp
        # (w x p) component-wise, every point and joint at once.
        np.multiply(w[1], P[:, 2:3], out=out[:, 0])
        out[:, 0] -= w[2] * P[:, 1:2]
        np.multiply(w[2], P[:, 0:1], out=out[:, 1])
        out[:, 1] -= w[0] * P[:, 2:3]
        np.multiply(w[0], P[:, 1:2], out=out[:, 2])
        out[:, 2] -= w[1] * P[:, 0:1]
        out += lin
        out *= self._support_3
        return out

    def positions(self, q_rad: np.ndarray) -> np.ndarray:
        """Point positions [m] (a copy) for a full joint vector (reduced model order)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q_rad, dtype=float))
        pin.updateFramePlacements(self.model, self.data)
        return np.array([self.data.oMf[fid].translation for fid in self._frame_ids])
