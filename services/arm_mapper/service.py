"""arm_mapper wiring: operator/imu -> common.mapping.arm.ArmMapper -> robot/arm/target.

Every valid IMU sample gives one ``ArmTarget`` carrying its ``src_t_ns``: while the clutch
is open (or before calibration) the target says ``engaged = false`` and the robot driver
holds, its watchdog still fed. ``control/calibrate`` (``what = "imu"``) calibrates on the
last IMU samples (the operator holds the calibration pose); ``control/clutch``
(``engage = true/false``) engages from the robot's measured pose (``robot/state``) when it
is fresh, so the robot does not jump.
"""

from __future__ import annotations

import logging
import time
from collections import deque

import numpy as np

from common.mapping.arm import ArmInputError, ArmMapper, ClutchError
from common.messages import ArmTarget, ControlReply, ControlRequest, ImuSample, RobotState
from common.models.robot import ROBOT_JOINT_NAMES, SLAVE_ARM_JOINT_NAMES
from common.runtime import Service

log = logging.getLogger(__name__)
_SLAVE_IN_ROBOT = np.array([ROBOT_JOINT_NAMES.index(n) for n in SLAVE_ARM_JOINT_NAMES])


class ArmMapperService(Service):
    """Publishes one ArmTarget per valid ImuSample; calibrate and clutch as control actions."""

    name = "arm_mapper"

    def setup(self) -> None:
        cfg = self.config
        self.mapper = ArmMapper(cfg.mapping)
        self._target = ArmTarget(q_rad=self.mapper.q_rad.copy(), status="uncalibrated",
                                 engaged=False)  # fmt: skip
        self._recent: deque[np.ndarray] = deque(maxlen=cfg.calibration_samples)
        self._imu = np.zeros((3, 4))
        self._robot_q: np.ndarray | None = None
        self._robot_t_s = -np.inf
        self._warned: set[str] = set()
        self.pub = self.node.publisher("robot/arm/target", ArmTarget)
        # conflate: an IK solve slower than the IMU rate takes the newest sample, not a backlog
        self.node.subscriber("operator/imu", ImuSample, self._on_imu, conflate=True)
        self.node.subscriber("robot/state", RobotState, self._on_state)
        self.node.control("calibrate", self._ctl_calibrate)
        self.node.control("clutch", self._ctl_clutch)

    # ------------------------------------------------------------------ inputs
    def _on_imu(self, msg: ImuSample) -> None:
        imu = self._imu
        imu[0], imu[1], imu[2] = msg.upper_arm_quat, msg.forearm_quat, msg.hand_quat
        try:
            r = self.mapper.step(imu)
        except ArmInputError as exc:
            self.node.metrics.inc("operator/imu.rejected.mapper")
            if "imu" not in self._warned:  # once per kind, not once per frame
                self._warned.add("imu")
                log.warning("dropping IMU samples the mapper rejects: %s", exc)
            return
        self._recent.append(imu.copy())
        if r.engaged:
            self.node.metrics.observe_ms("ik_solve", r.solve_time_s * 1e3)
            self.node.metrics.inc(f"status.{r.status}")
            if r.fallback:
                self.node.metrics.inc("ik.fallbacks")
        t = self._target
        t.q_rad[:] = r.q_rad
        t.status = r.status
        t.engaged = r.engaged
        self.pub.put(t, msg.src_t_ns)

    def _on_state(self, msg: RobotState) -> None:
        self._robot_q = msg.q_rad[_SLAVE_IN_ROBOT].copy()
        self._robot_t_s = time.monotonic()

    # ------------------------------------------------------------------ control
    def _ctl_calibrate(self, req: ControlRequest) -> ControlReply:
        what = str(req.args.get("what", "imu"))
        if what not in ("imu", "arm", "all"):
            return ControlReply(ok=True, message=f"arm_mapper: nothing to calibrate for {what!r}",
                                mode=self.mapper.clutch.state.value)  # fmt: skip
        if not self._recent:
            return ControlReply(ok=False, message="arm_mapper: no IMU sample received yet; "
                                "is capture publishing operator/imu?")  # fmt: skip
        try:
            self.mapper.calibrate(np.stack(self._recent))
        except ArmInputError as exc:
            return ControlReply(ok=False, message=f"arm_mapper: {exc}")
        self._warned.discard("imu")
        return ControlReply(ok=True, message=f"arm_mapper: IMUs calibrated on "
                            f"{len(self._recent)} samples; clutch disengaged",
                            mode=self.mapper.clutch.state.value)  # fmt: skip

    def _ctl_clutch(self, req: ControlRequest) -> ControlReply:
        engage = bool(req.args.get("engage", True))
        if not engage:
            self.mapper.disengage()
            return ControlReply(ok=True, message="arm_mapper: disengaged",
                                mode=self.mapper.clutch.state.value)  # fmt: skip
        fresh = time.monotonic() - self._robot_t_s < self.config.robot_state_max_age_s
        q_robot = self._robot_q if fresh and self.config.engage_from_robot_state else None
        try:
            changed = self.mapper.engage(q_robot_rad=q_robot)
        except (ClutchError, ArmInputError) as exc:
            return ControlReply(ok=False, message=f"arm_mapper: {exc}",
                                mode=self.mapper.clutch.state.value)  # fmt: skip
        source = "robot/state" if q_robot is not None else "the last target"
        text = f"engaged from {source}" if changed else "already engaged"
        return ControlReply(ok=True, message=f"arm_mapper: {text}",
                            mode=self.mapper.clutch.state.value)  # fmt: skip

    def metrics_values(self) -> dict[str, float | str]:
        values: dict[str, float | str] = {
            "clutch": self.mapper.clutch.state.value,
            "status": self._target.status,
        }
        for k, v in self.mapper.counters.items():
            values[f"mapper.{k}"] = float(v)
        return values
