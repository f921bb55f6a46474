"""The simulated robot: iiwa 14 + CASIA-like hand in the MuJoCo task scene.

Position control of all 28 actuators from a 32-joint command in wire order
(``ROBOT_JOINT_NAMES``): the 7 arm joints and the 21 actuated hand joints take their entry;
the four ``*_dip`` entries are not actuated (MuJoCo's equality constraint makes each DIP
follow ``DIP_PIP_COUPLING`` × its PIP, as the real hand's linkage does). Read-back: joint
positions/velocities of all 32 joints, 3-D fingertip contact forces (world frame, what the
object exerts on the finger), and object poses in the robot base frame.

Every read fills a caller's preallocated array; the per-step path allocates nothing.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from common.models import (
    HAND_JOINT_NAMES,
    ROBOT_ACTUATOR_NAMES,
    ROBOT_JOINT_NAMES,
    SLAVE_ARM_JOINT_NAMES,
    TIP_SITE_NAMES,
    coupled_q,
    joint_limits_rad,
    mj_actuator_index,
    mj_dof_index,
    mj_qpos_index,
)
from common.models.scene import ObjectPoses, load_scene_mujoco
from common.models.sensing import HandContactSensor

TABLE_NAME = "table"  # the scene entry for the table top (see common.sim.tasks)
# Start pose: the arm leans over the table with the open hand's fingers pointing down and
# forward, palm ~0.42 m and the fingertips ~0.29 m above the table top (clear of the
# tallest object, the bottle, 0.26 m), wrist straight.
HOME_SLAVE_ARM_Q_RAD: tuple[float, ...] = (0.0, 0.2, 0.0, -1.7, 0.0, 0.6, 0.0, 0.0, 0.0)
OBJECT_JITTER_M = 0.02  # scene_reset with a seed: uniform xy offset within ±this [m]
OBJECT_YAW_JITTER_RAD = 0.3


def home_q_rad(slave_arm_q_rad: Sequence[float] = HOME_SLAVE_ARM_Q_RAD) -> np.ndarray:
    """The 32-joint home pose [rad]: ``slave_arm_q_rad`` (9: iiwa 1..7, wrist pitch, yaw),
    the rest of the hand open, clamped into the joint limits."""
    if len(slave_arm_q_rad) != len(SLAVE_ARM_JOINT_NAMES):
        raise ValueError(f"home pose needs {len(SLAVE_ARM_JOINT_NAMES)} slave-arm values "
                         f"({', '.join(SLAVE_ARM_JOINT_NAMES)}), got {len(slave_arm_q_rad)}")
    q = np.zeros(len(ROBOT_JOINT_NAMES))
    for name, v in zip(SLAVE_ARM_JOINT_NAMES, slave_arm_q_rad, strict=True):
        q[ROBOT_JOINT_NAMES.index(name)] = v
    lo, hi = joint_limits_rad()
    np.clip(q, lo, hi, out=q)
    q[7:] = coupled_q(q[7:], HAND_JOINT_NAMES)
    return q


class RobotSim:
    """The robot and its task objects in MuJoCo, stepped by the caller.

    Args:
        objects: scene object names (``common.models.scene.ALL_OBJECTS``), e.g. ``["bottle"]``.
        home_rad: the 32-joint start pose [rad] (default :func:`home_q_rad`).
        seed: object placement seed (0: the scene's nominal slots).

    Raises:
        KeyError: an unknown object name (the message lists the valid ones).
    """

    def __init__(self, objects: Sequence[str] = ("bottle",), home_rad: np.ndarray | None = None,
                 seed: int = 0) -> None:
        self.model = load_scene_mujoco(list(objects))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.timestep_s = float(m.opt.timestep)
        self.joint_names = ROBOT_JOINT_NAMES
        self._qpos_idx = mj_qpos_index(m, ROBOT_JOINT_NAMES)
        self._dof_idx = mj_dof_index(m, ROBOT_JOINT_NAMES)
        act_idx = mj_actuator_index(m, ROBOT_ACTUATOR_NAMES)
        # ctrl[act_idx[k]] = q[_q_of_act[k]]: actuators are named after their joint.
        self._q_of_act = np.array([ROBOT_JOINT_NAMES.index(a) for a in ROBOT_ACTUATOR_NAMES])
        self._act_contiguous = bool(np.array_equal(act_idx, np.arange(m.nu)))
        self._act_idx = act_idx
        self._ctrl = np.zeros(len(act_idx))
        self._ctrl_lo = m.actuator_ctrlrange[act_idx, 0].copy()
        self._ctrl_hi = m.actuator_ctrlrange[act_idx, 1].copy()
        self._sensor = HandContactSensor(m)
        self._tip_forces = np.zeros((len(TIP_SITE_NAMES), 3))
        self._objects = ObjectPoses(m)
        self.object_names: list[str] = list(self._objects.names)
        missing = [o for o in objects if o not in self.object_names]
        if missing:
            raise KeyError(f"objects {missing} were not placed in the scene")
        self._robot_qpos = np.zeros(m.nq, dtype=bool)
        self._robot_qpos[self._qpos_idx] = True
        self._robot_dof = np.zeros(m.nv, dtype=bool)
        self._robot_dof[self._dof_idx] = True
        self._free_qpos = {}
        for name in self.object_names:
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
            j = int(m.body_jntadr[b])
            if j >= 0 and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                self._free_qpos[name] = int(m.jnt_qposadr[j])
        self.table_pose = self._table_pose()
        self._base_pos, self._base_quat = self._base_pose()
        self.home_rad = home_q_rad() if home_rad is None else np.array(home_rad, dtype=float)
        self.reset(seed)

    # ------------------------------------------------------------------ set-up
    def _table_pose(self) -> np.ndarray:
        """Centre of the table top surface, world frame: [x, y, z, qw, qx, qy, qz]."""
        m = self.model
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table_top")
        if g < 0:
            return np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        pos = m.geom_pos[g].copy()
        pos[2] += m.geom_size[g][2]
        return np.concatenate([pos, [1.0, 0.0, 0.0, 0.0]])

    def _base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_kinematics(m, d)
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "iiwa_link_0")
        return d.xpos[b].copy(), d.xquat[b].copy()

    def reset(self, seed: int = 0) -> None:
        """Robot at home (at rest, command = home), objects placed with ``seed``."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self._qpos_idx] = self.home_rad
        self.command(self.home_rad)
        self.reset_objects(seed)

    def reset_objects(self, seed: int = 0) -> None:
        """Put every object back on its slot, at rest; a non-zero ``seed`` jitters each rigid
        object's position by ±``OBJECT_JITTER_M`` and its heading by ±``OBJECT_YAW_JITTER_RAD``.
        The robot is not moved."""
        m, d = self.model, self.data
        other_q, other_v = ~self._robot_qpos, ~self._robot_dof
        d.qpos[other_q] = m.qpos0[other_q]
        d.qvel[other_v] = 0.0
        if seed:
            rng = np.random.default_rng(seed)
            for adr in self._free_qpos.values():
                d.qpos[adr:adr + 2] += rng.uniform(-OBJECT_JITTER_M, OBJECT_JITTER_M, 2)
                quat = d.qpos[adr + 3:adr + 7].copy()
                dyaw = rng.uniform(-OBJECT_YAW_JITTER_RAD, OBJECT_YAW_JITTER_RAD)
                turn = np.array([np.cos(dyaw / 2), 0.0, 0.0, np.sin(dyaw / 2)])
                mujoco.mju_mulQuat(d.qpos[adr + 3:adr + 7], turn, quat)
        mujoco.mj_forward(m, d)

    def set_robot_q(self, q_rad: np.ndarray) -> None:
        """Teleport the robot to ``q_rad`` (32) at rest and command it there."""
        d = self.data
        d.qpos[self._qpos_idx] = q_rad
        d.qvel[self._dof_idx] = 0.0
        self.command(q_rad)
        mujoco.mj_forward(self.model, d)

    # ------------------------------------------------------------------ hot path
    def command(self, q_rad: np.ndarray) -> None:
        """Position targets of the 28 actuators from the 32-joint command [rad]."""
        ctrl = self._ctrl
        np.take(q_rad, self._q_of_act, out=ctrl)
        np.clip(ctrl, self._ctrl_lo, self._ctrl_hi, out=ctrl)
        if self._act_contiguous:
            self.data.ctrl[:] = ctrl
        else:
            self.data.ctrl[self._act_idx] = ctrl

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` timesteps."""
        mujoco.mj_step(self.model, self.data, nstep=n)

    @property
    def time_s(self) -> float:
        """Simulated time since the last reset [s]."""
        return float(self.data.time)

    def read_q(self, q_rad: np.ndarray) -> None:
        """Joint positions of the 32 joints [rad], into ``q_rad``."""
        np.take(self.data.qpos, self._qpos_idx, out=q_rad)

    def read_dq(self, dq_rad_s: np.ndarray) -> None:
        """Joint velocities of the 32 joints [rad/s], into ``dq_rad_s``."""
        np.take(self.data.qvel, self._dof_idx, out=dq_rad_s)

    def fingertip_forces_world_n(self, forces_n: np.ndarray) -> None:
        """3-D contact force on each fingertip (thumb … little) [N], world frame, into
        ``forces_n`` (15 values or shape (5, 3))."""
        f = self._sensor.fingertip_forces_world_n(self.data, self._tip_forces)
        forces_n.reshape(-1)[:] = f.reshape(-1)

    def hand_self_contacts(self) -> int:
        """Contacts between two parts of the hand (self-collision) right now."""
        return self._sensor.hand_self_contacts(self.data)

    # ------------------------------------------------------------------ scene
    @property
    def scene_names(self) -> list[str]:
        """Names of the ``robot/scene`` entries: the table top, then the objects."""
        return [TABLE_NAME, *self.object_names]

    def scene_poses(self, poses: np.ndarray) -> None:
        """Poses of :attr:`scene_names` in the robot base frame, 7 each (position [m],
        quaternion [w, x, y, z]), into ``poses`` (length 7 × len(scene_names))."""
        out = poses.reshape(-1, 7)
        self._to_base(self.table_pose[:3], self.table_pose[3:], out[0])
        objects = self._objects.read(self.data)
        for i, name in enumerate(self.object_names, 1):
            pos, quat = objects[name]
            self._to_base(pos, quat, out[i])

    def _to_base(self, pos_w: np.ndarray, quat_w: np.ndarray, out: np.ndarray) -> None:
        """World pose → robot base frame, into ``out`` (7)."""
        inv = np.empty(4)
        mujoco.mju_negQuat(inv, self._base_quat)
        rel = pos_w - self._base_pos
        mujoco.mju_rotVecQuat(out[:3], rel, inv)
        mujoco.mju_mulQuat(out[3:], inv, quat_w)
        out[3:] /= np.linalg.norm(out[3:])
