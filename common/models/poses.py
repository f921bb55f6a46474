"""Named grasp poses of the CASIA-like hand (25 joints, HAND_JOINT_NAMES order, DIP coupled).

Finger angles are set by hand; the thumb is solved numerically onto a fingertip (pinch,
tripod) or onto a point on a phalanx (power, fist, lateral), see `opposition`.
Used for pictures, tests and as warm starts.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from common.models import casia_hand
from common.models.robot import coupled_q

HAND_POSE_NAMES: tuple[str, ...] = ("open", "pinch", "tripod", "power", "fist", "lateral")


def _from_dict(values: dict[str, float]) -> np.ndarray:
    names = casia_hand.HAND_JOINT_NAMES
    q = np.zeros(len(names))
    for n, v in values.items():
        q[names.index(n)] = v
    lo = np.array([casia_hand.HAND_JOINT_RANGES_RAD[n][0] for n in names])
    hi = np.array([casia_hand.HAND_JOINT_RANGES_RAD[n][1] for n in names])
    return coupled_q(np.clip(q, lo, hi))


def _fingers(mcp: float, pip: float, abd: float = 0.0,
             fingers: tuple[str, ...] = casia_hand.FINGERS) -> dict[str, float]:
    out = {}
    for f in fingers:
        out[f"{f}_mcp_flex"] = mcp
        out[f"{f}_pip"] = pip
        out[f"{f}_mcp_abd"] = abd
    return out


# Thumb targets for the wrap grasps: (fingers' joint values, body, point in that body's frame
# [m]) — the thumb tip is solved onto the point, so the picture stays right when the thumb's
# geometry changes. Phalanx frames: x along the bone, z out of its back.
_THUMB_TARGETS = {
    # fist: thumb pad across the back of the curled middle phalanx of the middle finger
    "fist": ({**_fingers(1.55, 1.7), "palm_ring": 0.25, "palm_little": 0.4,
              "thumb_cmc_rot": 1.0, "thumb_cmc_flex": 0.6}, "middle_middle", (0.02, 0.0, 0.026)),
    # power: thumb closing over a ~0.07 m cylinder held against the curled fingers
    "power": ({**_fingers(0.95, 1.05), "palm_ring": 0.15, "palm_little": 0.25,
               "thumb_cmc_rot": 1.2, "thumb_cmc_flex": 0.4}, "middle_middle",
              (0.03, 0.0, -0.045)),
    # lateral (key) pinch: thumb pad on the radial side of the index's middle phalanx
    "lateral": ({**_fingers(1.3, 1.5), "thumb_cmc_rot": 0.3, "thumb_cmc_flex": 0.4},
                "index_middle", (0.02, 0.022, 0.0)),
}
_THUMB = ("thumb_cmc_rot", "thumb_cmc_flex", "thumb_mcp_abd", "thumb_mcp_flex", "thumb_ip")


@cache
def _solved(name: str) -> tuple[float, ...]:
    from common.models.opposition import solve_site_meeting, thumb_to_curled_finger

    if name == "pinch":
        return tuple(thumb_to_curled_finger("index").q_rad)
    if name in _THUMB_TARGETS:
        fingers, body, offset = _THUMB_TARGETS[name]
        r = solve_site_meeting("thumb_tip", None, _THUMB, _from_dict(fingers),
                               target_body=body, target_offset_m=offset)
        return tuple(r.q_rad)
    # tripod: middle follows the index; thumb meets the middle tip, then the index is bent a
    # little less so its tip rests beside the middle's.
    names = casia_hand.HAND_JOINT_NAMES
    q0 = _from_dict({"thumb_cmc_rot": 1.1, "thumb_cmc_flex": 0.4, "thumb_mcp_flex": 0.3,
                     "thumb_ip": 0.3, **_fingers(0.6, 0.6, fingers=("index", "middle")),
                     "index_mcp_abd": 0.0, "middle_mcp_abd": 0.15})
    free = _THUMB + ("middle_mcp_abd", "middle_mcp_flex", "middle_pip")
    q = np.array(solve_site_meeting("thumb_tip", "middle_tip", free, q0).q_rad)
    for j in ("mcp_flex", "pip"):
        q[names.index(f"index_{j}")] = q[names.index(f"middle_{j}")] * 0.92
    q[names.index("index_mcp_abd")] = 0.05
    return tuple(coupled_q(q))


def hand_pose(name: str) -> np.ndarray:
    """25 hand joint angles [rad] of the named pose (copy)."""
    if name == "open":
        return _from_dict({})
    if name in HAND_POSE_NAMES:
        return np.array(_solved(name))
    raise KeyError(f"unknown pose {name!r}; poses are {list(HAND_POSE_NAMES)}")
