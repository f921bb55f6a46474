"""hand_mapper wiring: operator/glove (or operator/hand_keypoints) -> common.mapping.hand ->
robot/hand/target.

Glove input: raw fibre readings -> ``GloveCalibration`` -> 20 human angles -> 21 keypoints
(``common.human.hand``) -> the mapper. Keypoint input (a vision tracker): keypoints straight
to the mapper, which reads the human angles back from them. Every mapped sample gives one
``HandTarget`` (the 23 joints of ``HAND_MAPPER_JOINT_NAMES``) carrying the sample's
``src_t_ns``. Until the glove is calibrated nothing is published (the robot driver holds).

``control/calibrate`` with ``what = "glove"`` and ``pose = "flat"`` / ``"fist"`` records
the last glove readings in that pose; after both, the two-pose calibration is computed and
the mapper's warm start reset.
"""

from __future__ import annotations

import logging

import numpy as np

from common.human.glove import GloveCalibration, GloveCalibrationError, TwoPoseCalibrator
from common.human.hand import default_hand
from common.mapping.hand import MappingConfigError, create_mapper, load_mapping
from common.mapping.hand.vectors import S1
from common.messages import ControlReply, ControlRequest, GloveSample, HandKeypoints, HandTarget
from common.models import HAND_MAPPER_JOINT_NAMES
from common.runtime import Service

log = logging.getLogger(__name__)
_PINCH_BIT = {"index": 1, "middle": 2, "ring": 4, "little": 8}


class HandMapperService(Service):
    """Publishes one HandTarget per valid input sample; glove calibration as a control action."""

    name = "hand_mapper"

    def setup(self) -> None:
        cfg = self.config
        mapping = load_mapping(cfg.mapping)
        self.mapper = create_mapper(mapping, cfg.mode)
        names = self.mapper.joint_names
        missing = [n for n in HAND_MAPPER_JOINT_NAMES if n not in names]
        if missing:
            raise MappingConfigError(
                f"hand_mapper.mapping {cfg.mapping!r}: robot/hand/target carries the CASIA hand's "
                f"23 joints, this mapping's robot lacks {missing}")
        self._out_index = np.array([names.index(n) for n in HAND_MAPPER_JOINT_NAMES])
        group = getattr(self.mapper, "group", None)
        self._s1_bits = (
            np.array([_PINCH_BIT[f] for f, k in zip(group.finger, group.kind, strict=True)
                      if k == S1], dtype=int) if group is not None else None)
        self.hand = default_hand()
        self.calibration = (GloveCalibration.from_dict(cfg.glove_calibration)
                            if cfg.glove_calibration else None)
        self._calibrator = TwoPoseCalibrator(cfg.calibration_samples, self.hand)
        self._target = HandTarget(mode=cfg.mode)
        self._warned: set[str] = set()
        self.pub = self.node.publisher("robot/hand/target", HandTarget)
        # conflate: a solve slower than the glove rate maps the newest sample, never a backlog
        if cfg.input == "glove":
            # every sample still feeds the calibration buffer, conflated or not
            self.node.subscriber("operator/glove", GloveSample, self._on_glove, conflate=True,
                                 every=lambda m: self._calibrator.add(m.fibres))
        else:
            self.node.subscriber("operator/hand_keypoints", HandKeypoints, self._on_keypoints,
                                 conflate=True)
        self.node.control("calibrate", self._ctl_calibrate)

    # ------------------------------------------------------------------ inputs
    def _on_glove(self, msg: GloveSample) -> None:
        if self.calibration is None:
            self.node.metrics.inc("operator/glove.uncalibrated")
            if "uncalibrated" not in self._warned:
                self._warned.add("uncalibrated")
                log.warning("glove not calibrated yet: call control/calibrate (what=glove, "
                            "pose=flat then pose=fist); not publishing until then")
            return
        q20 = self.calibration.q20(msg.fibres, self.hand)
        self._map(self.hand.keypoints_m(q20), q20, msg.src_t_ns)

    def _on_keypoints(self, msg: HandKeypoints) -> None:
        self._map(msg.keypoints_m.reshape(21, 3), None, msg.src_t_ns)

    def _map(self, keypoints_m: np.ndarray, q20: np.ndarray | None, src_t_ns: int) -> None:
        r = self.mapper.map(keypoints_m, q20)
        m = self.node.metrics
        m.observe_ms("solve", r.solve_time_s * 1e3)
        if not r.ok:
            m.inc("solve.failed")
        t = self._target
        t.q_rad[:] = r.q_rad[self._out_index]
        t.solve_ok = bool(r.ok)
        projected = getattr(getattr(self.mapper, "targets", None), "projected", None)
        if self._s1_bits is not None and projected is not None:
            kind_s1 = self.mapper.group.kind == S1
            t.pinch_mask = int(self._s1_bits[projected[kind_s1]].sum())
        self.pub.put(t, src_t_ns)

    # ------------------------------------------------------------------ control
    def _ctl_calibrate(self, req: ControlRequest) -> ControlReply:
        what = str(req.args.get("what", "glove"))
        if what not in ("glove", "all"):
            return ControlReply(ok=True, message=f"hand_mapper: nothing to calibrate for {what!r}")
        if self.config.input != "glove":
            return ControlReply(ok=True, message="hand_mapper: keypoint input needs no "
                                "calibration")
        pose = str(req.args.get("pose", ""))
        try:
            calibration = self._calibrator.record(pose)
        except GloveCalibrationError as exc:
            return ControlReply(ok=False, message=f"hand_mapper: {exc}")
        if calibration is None:
            return ControlReply(ok=True, message=f"hand_mapper: glove {pose} pose recorded on "
                                f"{len(self._calibrator.recent)} samples; now the "
                                f"{self._calibrator.missing()[0]} pose")
        self.calibration = calibration
        self._warned.discard("uncalibrated")
        self.mapper.reset()
        return ControlReply(ok=True, message="hand_mapper: glove calibrated (flat + fist)")

    def metrics_values(self) -> dict[str, float | str]:
        c = self.mapper.counters
        return {
            "mode": self.config.mode,
            "input": self.config.input,
            "calibrated": "yes" if (self.calibration is not None
                                    or self.config.input != "glove") else "no",
            "mapper.frames": float(c.frames),
            "mapper.solver_failures": float(c.solver_failures),
            "mapper.budget_hits": float(c.budget_hits),
            "mapper.rejected_inputs": float(c.rejected_inputs),
            "mapper.evals_per_frame": c.evals / max(c.frames, 1),
            # SLSQP's own work (time in NLopt minus our callbacks), the floor of a frame
            "mapper.slsqp_internal_ms_per_frame":
                1e3 * (c.solver_s - c.callbacks_s) / max(c.frames, 1),
        }
