"""force_mapper wiring: robot/fingertip_force -> eq 9 (common.force) -> operator/feedback."""

from __future__ import annotations

import time

import numpy as np

from common.config import ConfigError
from common.force import FINGERTIPS, ForceInputError, ForceMapper
from common.messages import FingertipFeedback, FingertipForce
from common.runtime import Service

FEEDBACK_MAX_N = 6.5  # FingertipFeedback.forces_n range: the exoskeleton's maximum


class ForceMapperService(Service):
    """Publishes one FingertipFeedback per valid FingertipForce (the sensor rate), src_t_ns kept.

    When input stops for force_law.stale_timeout_s it publishes one zero feedback, then
    nothing until input resumes (the exoskeleton driver's own watchdog takes it from there).
    """

    name = "force_mapper"

    def setup(self) -> None:
        cfg = self.config
        law = cfg.force_law
        if law.force_max_n > FEEDBACK_MAX_N:
            raise ConfigError(f"field 'force_law.force_max_n': {law.force_max_n} N exceeds the "
                              f"exoskeleton's {FEEDBACK_MAX_N} N (FingertipFeedback range)")
        if law.use_normal_component:
            raise ConfigError("field 'force_law.use_normal_component': FingertipForce carries no "
                              "contact normals; leave it false (magnitudes are used)")
        self.rate_hz = cfg.stale_check_hz
        self.mapper = ForceMapper(law)
        self._feedback = FingertipFeedback(forces_n=np.zeros(len(FINGERTIPS)))
        self._stale_zero_sent = True  # nothing to zero before the first input
        self.pub = self.node.publisher("operator/feedback", FingertipFeedback)
        self.node.subscriber("robot/fingertip_force", FingertipForce, self._on_force)

    def _on_force(self, msg: FingertipForce) -> None:
        t0 = time.perf_counter()
        forces_n = msg.forces_n.reshape(len(FINGERTIPS), 3)
        try:
            out_n = self.mapper.update(forces_n, time.monotonic())
        except ForceInputError:
            self.node.metrics.inc("robot/fingertip_force.rejected.law")
            return
        self._feedback.forces_n[:] = out_n
        self.pub.put(self._feedback, msg.src_t_ns)
        self._stale_zero_sent = False
        self.node.metrics.observe_ms("map", (time.perf_counter() - t0) * 1e3)

    def tick(self, now_s: float) -> None:
        if not self._stale_zero_sent and self.mapper.is_stale(now_s):
            self._feedback.forces_n[:] = 0.0
            self._feedback.src_t_ns = 0  # derived from no sample: the publisher stamps it
            self.pub.put(self._feedback)
            self.node.metrics.inc("stale")
            self._stale_zero_sent = True

    def metrics_values(self) -> dict[str, float | str]:
        values: dict[str, float | str] = {
            "stale": "yes" if self.mapper.is_stale(time.monotonic()) else "no"}
        for tip, f in zip(FINGERTIPS, self._feedback.forces_n, strict=True):
            values[f"feedback_{tip}_n"] = float(f)
        return values
