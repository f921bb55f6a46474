"""Self-collision of a robot hand pose: MuJoCo contacts between the hand's own geoms.

A pinch is a contact the operator makes on purpose: the thumb's distal segment (the body of
its pad geom) touching the distal segment of a finger the human thumb is pinching. Those
contacts are reported apart (``pad_contacts``); every other penetrating contact between two
hand bodies is a self-collision.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from common.mapping.hand.config import HandMappingConfig, resolve_path
from common.mapping.hand.errors import MappingConfigError


@dataclass(frozen=True)
class ContactCount:
    """Contacts of one pose."""

    self_collisions: int
    pad_contacts: int  # thumb distal on a pinched finger's distal
    pairs: tuple[tuple[str, str], ...]  # geom names of the self-collisions


class SelfCollisionChecker:
    """Counts contacts between hand geoms for joint vectors given by name."""

    def __init__(self, model: mujoco.MjModel, joint_names: list[str],
                 pad_geoms: dict[str, str] | None = None) -> None:
        """Args:
            model: MuJoCo model of the hand alone (no objects).
            joint_names: the joints of the q vectors passed to ``count``; the others stay at
                0, and bodies they alone would move form one rigid group: contacts inside a
                group (e.g. the locked wrist against its mount) are not the mapper's doing and
                are skipped.
            pad_geoms: finger -> fingertip pad geom name (its body is the distal segment).

        Raises:
            MappingConfigError: a joint or pad geom missing from the model.
        """
        self.model = model
        self.data = mujoco.MjData(model)
        adr = []
        for n in joint_names:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
            if jid < 0:
                raise MappingConfigError(
                    f"collision model has no joint {n!r}; its joints: "
                    f"{[model.joint(i).name for i in range(model.njnt)]}")
            adr.append(model.jnt_qposadr[jid])
        self._qpos_index = np.asarray(adr, dtype=int)
        mapped = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names}
        group = np.zeros(model.nbody, dtype=int)
        for b in range(1, model.nbody):  # parents come before children in MuJoCo
            moved = any(j in mapped for j in range(model.body_jntadr[b],
                                                   model.body_jntadr[b] + model.body_jntnum[b]))
            group[b] = b if moved else group[model.body_parentid[b]]
        self._geom_group = group[model.geom_bodyid]
        pads = dict(pad_geoms or {})
        ids = {}
        for finger, name in pads.items():
            gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
            if gid < 0:
                raise MappingConfigError(
                    f"robot.pad_geoms.{finger}: no geom {name!r}; geoms: "
                    f"{[model.geom(i).name for i in range(model.ngeom)]}")
            ids[finger] = gid
        body = {f: int(model.geom_bodyid[g]) for f, g in ids.items()}
        thumb = body.pop("thumb", None)
        self._pinch_pair = (
            {f: frozenset((thumb, b)) for f, b in body.items()} if thumb is not None else {})
        self.fingers = list(self._pinch_pair)

    def count(self, q_rad: np.ndarray, pinching: tuple[str, ...] = ()) -> ContactCount:
        """Contacts at joint values ``q_rad`` (order of ``joint_names``) [rad].

        Args:
            pinching: fingers the human thumb is pinching in this frame; the thumb's distal
                segment touching theirs is counted as a pad contact, not a self-collision.
        """
        allowed = {self._pinch_pair[f] for f in pinching if f in self._pinch_pair}
        d = self.data
        d.qpos[:] = 0.0
        d.qpos[self._qpos_index] = q_rad
        mujoco.mj_fwdPosition(self.model, d)
        n_self = n_pad = 0
        pairs = []
        for i in range(d.ncon):
            c = d.contact[i]
            if c.dist >= 0.0:
                continue  # within margin, not touching
            if self._geom_group[c.geom1] == self._geom_group[c.geom2]:
                continue  # rigidly joined while the mapper's joints move
            bodies = frozenset((int(self.model.geom_bodyid[c.geom1]),
                                int(self.model.geom_bodyid[c.geom2])))
            if bodies in allowed:
                n_pad += 1
                continue
            n_self += 1
            pairs.append((self.model.geom(c.geom1).name, self.model.geom(c.geom2).name))
        return ContactCount(n_self, n_pad, tuple(pairs))


def collision_checker_for(cfg: HandMappingConfig, joint_names: list[str]
                          ) -> SelfCollisionChecker | None:
    """The checker of a mapping's robot, or None when it has no collision model.

    The builtin CASIA hand uses its MuJoCo model; a URDF hand needs ``robot.collision_model``
    (an MJCF or URDF MuJoCo can load, meshes included).
    """
    if cfg.robot.collision_model:
        base = Path(cfg.source_path).parent if cfg.source_path else None
        path = resolve_path(cfg.robot.collision_model, base)
        model = mujoco.MjModel.from_xml_path(str(path))
    elif cfg.robot.builtin == "casia":
        from common import models

        model = models.load_hand_mujoco()
    else:
        return None
    return SelfCollisionChecker(model, joint_names, cfg.robot.pad_geoms)
