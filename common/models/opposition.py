"""Thumb opposition: find hand configurations (within limits, DIP coupled) that bring two sites
together, e.g. a tip-to-tip pinch. Used to verify the hand design and to pose the hand."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from common.models import casia_hand
from common.models.robot import load_hand_pinocchio, pin_q_index


class PinchResult(NamedTuple):
    q_rad: np.ndarray  # 25 hand joints, HAND_JOINT_NAMES order, DIP coupled
    distance_m: float  # final distance between the two sites


def _coupling_matrix() -> np.ndarray:
    """Maps the 21 actuated joints to the 25 hand joints (both in contract order)."""
    names = casia_hand.HAND_JOINT_NAMES
    act = casia_hand.HAND_ACTUATED_JOINT_NAMES
    C = np.zeros((len(names), len(act)))
    for i, n in enumerate(names):
        leader = casia_hand.COUPLED_JOINTS.get(n)
        if leader is None:
            C[i, act.index(n)] = 1.0
        else:
            C[i, act.index(leader)] = casia_hand.DIP_PIP_COUPLING
    return C


def solve_site_meeting(site_a: str, site_b: str | None, free_joints: tuple[str, ...],
                       q0_rad: np.ndarray | None = None, iterations: int = 300,
                       face_weight: float = 0.0, model=None,
                       target_body: str | None = None,
                       target_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
                       ) -> PinchResult:
    """Bring `site_a` and `site_b` together by moving only `free_joints` (actuated names).

    Projected damped Gauss-Newton on the distance, joint limits as box bounds.
    `face_weight` > 0 also asks the two sites' z axes to point at each other (pads facing).
    With `site_b=None`, the target is the point `target_offset_m` in the frame of the body
    `target_body` (e.g. the side of a phalanx), which moves with the configuration.
    """
    import pinocchio as pin

    model = model if model is not None else load_hand_pinocchio()
    data = model.createData()
    names = casia_hand.HAND_JOINT_NAMES
    act = casia_hand.HAND_ACTUATED_JOINT_NAMES
    C = _coupling_matrix()
    idx = pin_q_index(model, names)
    lo = np.array([casia_hand.HAND_JOINT_RANGES_RAD[n][0] for n in act])
    hi = np.array([casia_hand.HAND_JOINT_RANGES_RAD[n][1] for n in act])
    free = np.array([act.index(j) for j in free_joints])
    qa = np.zeros(len(act)) if q0_rad is None else np.asarray(q0_rad, float)[
        [names.index(a) for a in act]]
    qa = np.clip(qa, lo, hi)
    fa = model.getFrameId(site_a)
    fb = model.getFrameId(site_b if site_b is not None else target_body)
    offset = np.asarray(target_offset_m, dtype=float)
    q_pin = np.zeros(model.nq)
    lam = 1e-4
    for _ in range(iterations):
        q_pin[idx] = C @ qa
        pin.computeJointJacobians(model, data, q_pin)
        pin.updateFramePlacements(model, data)
        Ja = pin.getFrameJacobian(model, data, fa, pin.LOCAL_WORLD_ALIGNED)
        Jb = pin.getFrameJacobian(model, data, fb, pin.LOCAL_WORLD_ALIGNED)
        off_w = data.oMf[fb].rotation @ offset
        Jb_lin = Jb[:3] - pin.skew(off_w) @ Jb[3:]  # velocity of the offset point
        # Pinocchio columns are in its own order: gather to contract order, then to actuated.
        Jd = ((Ja[:3] - Jb_lin)[:, idx] @ C)[:, free]
        r = data.oMf[fa].translation - (data.oMf[fb].translation + off_w)
        rows, res = [Jd], [r]
        if face_weight > 0:
            za, zb = data.oMf[fa].rotation[:, 2], data.oMf[fb].rotation[:, 2]
            # d(za + zb)/dq = -[za]x Jw_a - (-[zb]x Jw_b)
            Jza = -pin.skew(za) @ Ja[3:]
            Jzb = -pin.skew(zb) @ Jb[3:]
            rows.append(face_weight * ((Jza + Jzb)[:, idx] @ C)[:, free])
            res.append(face_weight * (za + zb))
        J = np.vstack(rows)
        e = np.concatenate(res)
        dq = -np.linalg.solve(J.T @ J + lam * np.eye(len(free)), J.T @ e)
        qa[free] = np.clip(qa[free] + np.clip(dq, -0.1, 0.1), lo[free], hi[free])
    q_pin[idx] = C @ qa
    pin.framesForwardKinematics(model, data, q_pin)
    target = data.oMf[fb].translation + data.oMf[fb].rotation @ offset
    dist = float(np.linalg.norm(data.oMf[fa].translation - target))
    return PinchResult(C @ qa, dist)


def pinch_configuration(finger: str, face_weight: float = 0.003, model=None) -> PinchResult:
    """Thumb-tip to `finger`-tip pinch (finger in index/middle/ring/little), wrist fixed at 0.

    With the default `face_weight` the pads also face each other (pad-to-pad pinch, typically
    < 2 mm apart and < 10 deg between the pad normals)."""
    if finger not in casia_hand.FINGERS:
        raise ValueError(f"finger must be one of {casia_hand.FINGERS}, got {finger!r}")
    free = ("thumb_cmc_rot", "thumb_cmc_flex", "thumb_mcp_abd", "thumb_mcp_flex", "thumb_ip",
            f"{finger}_mcp_abd", f"{finger}_mcp_flex", f"{finger}_pip")
    if finger in ("ring", "little"):
        free += ("palm_ring", "palm_little")
    names = casia_hand.HAND_JOINT_NAMES
    q0 = np.zeros(len(names))
    # Start from a half-opposed thumb and a half-flexed finger: away from the limits' corners.
    for j, v in (("thumb_cmc_rot", 1.0), ("thumb_cmc_flex", 0.4), ("thumb_mcp_flex", 0.3),
                 ("thumb_ip", 0.3), (f"{finger}_mcp_flex", 0.6), (f"{finger}_pip", 0.6)):
        q0[names.index(j)] = v
    return solve_site_meeting("thumb_tip", f"{finger}_tip", free, q0, face_weight=face_weight,
                              model=model)


def thumb_to_curled_finger(finger: str, mcp_rad: float = 0.7, pip_rad: float = 0.9,
                           model=None) -> PinchResult:
    """Tip pinch onto a finger held curled at (mcp, pip): only the thumb (and, for ring and
    little, the palm arch) moves. The natural-looking precision pinch."""
    names = casia_hand.HAND_JOINT_NAMES
    q0 = np.zeros(len(names))
    q0[names.index(f"{finger}_mcp_flex")] = mcp_rad
    q0[names.index(f"{finger}_pip")] = pip_rad
    q0[names.index("thumb_cmc_rot")] = 1.0
    q0[names.index("thumb_cmc_flex")] = 0.3
    free = ("thumb_cmc_rot", "thumb_cmc_flex", "thumb_mcp_abd", "thumb_mcp_flex", "thumb_ip")
    if finger in ("ring", "little"):
        free += ("palm_ring", "palm_little")
    return solve_site_meeting("thumb_tip", f"{finger}_tip", free, q0, model=model)
