"""The service loop's tick accounting: a slow tick is an overrun; a wait the OS overslept is a
scheduling stall."""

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
        time.sleep(self.tick_s)  # the service's own work

    def metrics_values(self) -> dict:
        return {}


class _OversleepingStop(threading.Event):
    """A stop event whose waits return 50 ms late, as on a machine that did not schedule the
    service's thread in time."""

    def wait(self, timeout: float | None = None) -> bool:
        got = super().wait(timeout)
        if timeout is not None and not self.is_set():
            time.sleep(0.05)
        return got


def _run_loop(service: _SlowService, stop: threading.Event, run_s: float) -> dict:
    metrics = MetricsRegistry()
    node = SimpleNamespace(metrics=metrics, lock=threading.Lock(),
                           publish_metrics=lambda values: None)
    loop = threading.Thread(target=_loop, args=(service, node, SimpleNamespace(
        metrics_period_s=10.0), stop))
    loop.start()
    time.sleep(run_s)
    stop.set()
    loop.join(2.0)
    return metrics.snapshot()[0]


def test_a_tick_longer_than_its_period_counts_overruns_not_stalls():
    service = _SlowService(0.06)
    counts = _run_loop(service, threading.Event(), 0.6)
    assert service.ticks >= 5
    assert counts.get("tick.overruns", 0) >= 3
    # every tick started late by > 25 ms, but the loop never overslept a wait: no stall
    assert counts.get("tick.stalls", 0) == 0


def test_a_wait_the_os_overslept_counts_a_stall():
    service = _SlowService(0.0)
    counts = _run_loop(service, _OversleepingStop(), 0.4)
    assert service.ticks >= 3
    assert counts.get("tick.stalls", 0) >= 3  # every wait 50 ms late, > the 25 ms threshold
