"""The service loop's tick accounting: a slow tick is an overrun, not a scheduling stall."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

from common.runtime import _loop
from common.transport.metrics import MetricsRegistry


class _SlowService:
    rate_hz = 100.0

    def __init__(self, tick_s: float) -> None:
        self.tick_s = tick_s
        self.ticks = 0

    def tick(self, now_s: float) -> None:
        self.ticks += 1
        time.sleep(self.tick_s)  # the service's own work, 6x its period

    def metrics_values(self) -> dict:
        return {}


def test_a_tick_longer_than_its_period_counts_overruns_not_stalls():
    metrics = MetricsRegistry()
    node = SimpleNamespace(metrics=metrics, lock=threading.Lock(),
                           publish_metrics=lambda values: None)
    service, stop = _SlowService(0.06), threading.Event()
    loop = threading.Thread(target=_loop, args=(service, node, SimpleNamespace(
        metrics_period_s=10.0), stop))
    loop.start()
    time.sleep(0.6)
    stop.set()
    loop.join(2.0)
    counts = metrics.snapshot()[0]
    assert service.ticks >= 5
    assert counts.get("tick.overruns", 0) >= 3
    # every tick started late by > 25 ms, but the loop never overslept a wait: no stall
    assert counts.get("tick.stalls", 0) == 0
