"""What the simulated operator sees of the robot: its palm pose, from ``robot/state`` joints.

A person at the operator station sees where the robot hand is; the simulated operator gets
the same from the published joint angles through the robot model's forward kinematics
(Pinocchio, the same model file the mappers use), at the ``palm_center`` site.
"""

from __future__ import annotations

import numpy as np

from common.models.robot import ROBOT_JOINT_NAMES, load_robot_pinocchio, pin_q_index

__all__ = ["RobotHandView"]


class RobotHandView:
    """Palm-centre position [m] and frame (3×3) in the robot base frame from 32 joint angles."""

    def __init__(self, site: str = "palm_center") -> None:
        import pinocchio as pin

        self._pin = pin
        self.model = load_robot_pinocchio()
        self.data = self.model.createData()
        if not self.model.existFrame(site):
            frames = [f.name for f in self.model.frames]
            raise KeyError(f"site {site!r} not in the robot model; frames: {frames}")
        self._frame = self.model.getFrameId(site)
        self._index = pin_q_index(self.model, ROBOT_JOINT_NAMES)
        self._q = np.zeros(self.model.nq)

    def palm_pose(self, q32_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(position_m (3,), rotation (3, 3))`` of the palm site for wire-ordered joints."""
        self._q[self._index] = q32_rad
        self._pin.forwardKinematics(self.model, self.data, self._q)
        placement = self._pin.updateFramePlacement(self.model, self.data, self._frame)
        return placement.translation.copy(), placement.rotation.copy()
