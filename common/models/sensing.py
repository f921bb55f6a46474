"""Simulated fingertip force sensing and self-contact detection for the CASIA-like hand.

The real hand carries a 3-D force sensor in each fingertip; here the contact forces on every
geom of a digit's distal body are summed and expressed in the world frame. Sign: the force the
touched object exerts on the finger (pressing a fingertip down onto a table reads +z).
"""

from __future__ import annotations

import mujoco
import numpy as np

from common.models.casia_hand import DIGITS, DISTAL_BODY_NAMES, HAND_ROOT_BODY


class HandContactSensor:
    """Precomputed geom maps for one MjModel; `fingertip_forces_world_n` allocates nothing."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        ngeom = model.ngeom
        # digit index (0 thumb .. 4 little) of each geom, -1 for geoms not on a fingertip
        self.geom_digit = np.full(ngeom, -1, dtype=np.int64)
        for k, body_name in enumerate(DISTAL_BODY_NAMES):
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
            if b < 0:
                raise KeyError(f"model has no body {body_name!r}: load a model with the "
                               "CASIA-like hand (common.models.load_*_mujoco)")
            self.geom_digit[model.geom_bodyid == b] = k
        root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, HAND_ROOT_BODY)
        hand_bodies = np.zeros(model.nbody, dtype=bool)
        for b in range(model.nbody):
            p = b
            while p > 0 and p != root:
                p = model.body_parentid[p]
            hand_bodies[b] = p == root and root >= 0
        self.geom_on_hand = hand_bodies[model.geom_bodyid]
        self._f6 = np.zeros(6)
        self._out = np.zeros((len(DIGITS), 3))

    def fingertip_forces_world_n(self, data: mujoco.MjData, out: np.ndarray | None = None
                                 ) -> np.ndarray:
        """(5, 3) forces [N], world frame, thumb..little: what objects exert on each fingertip.

        Returns `out` (or an internal buffer, overwritten on the next call).
        """
        out = self._out if out is None else out
        out[:] = 0.0
        n = data.ncon
        if n == 0:
            return out
        gd = self.geom_digit
        d1s = gd[data.contact.geom1[:n]]
        d2s = gd[data.contact.geom2[:n]]
        frames = data.contact.frame[:n]
        # Only the few contacts touching a fingertip reach the Python loop.
        for i in np.flatnonzero((d1s >= 0) | (d2s >= 0)):
            mujoco.mj_contactForce(self.model, data, int(i), self._f6)
            # Contact frame rows are its axes in world; the force is the one geom1 exerts on
            # geom2 along the normal (which points from geom1 to geom2).
            f_world = self._f6[:3] @ frames[i].reshape(3, 3)
            if d2s[i] >= 0:
                out[d2s[i]] += f_world
            if d1s[i] >= 0:
                out[d1s[i]] -= f_world
        return out

    def hand_self_contacts(self, data: mujoco.MjData) -> int:
        """Number of active contacts between two geoms of the hand."""
        n = data.ncon
        if n == 0:
            return 0
        g1 = data.contact.geom1[:n]
        g2 = data.contact.geom2[:n]
        return int(np.count_nonzero(self.geom_on_hand[g1] & self.geom_on_hand[g2]))


_SENSORS: dict[int, tuple[mujoco.MjModel, HandContactSensor]] = {}


def _sensor(model: mujoco.MjModel) -> HandContactSensor:
    entry = _SENSORS.get(id(model))
    if entry is None or entry[0] is not model:
        entry = (model, HandContactSensor(model))
        _SENSORS[id(model)] = entry
    return entry[1]


def fingertip_forces_world_n(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(5, 3) contact forces [N] on the thumb..little fingertips, world frame, exerted by the
    touched objects on the finger. Returns a new array."""
    return _sensor(model).fingertip_forces_world_n(data).copy()


def hand_self_contacts(model: mujoco.MjModel, data: mujoco.MjData) -> int:
    """Number of MuJoCo contacts between two geoms of the hand (self-collision)."""
    return _sensor(model).hand_self_contacts(data)
