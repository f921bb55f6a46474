"""Latency windows and counters: what `teleop status` reads from a service."""

from __future__ import annotations

import numpy as np

from common.transport.metrics import LatencyWindow, MetricsRegistry


def test_latency_window_keeps_only_the_newest_samples():
    window = LatencyWindow(size=4)
    for value_ms in (100.0, 1.0, 2.0, 3.0, 4.0, 5.0):  # 100 and 1 fall out of the window
        window.record(value_ms)
    p = window.percentiles()
    assert p["p50"] == np.percentile([2.0, 3.0, 4.0, 5.0], 50)
    assert p["p99"] == np.percentile([2.0, 3.0, 4.0, 5.0], 99)
    assert p["max"] == 100.0  # the maximum ever seen, not the window's
    assert p["n"] == 6.0


def test_a_partly_filled_window_reads_only_what_was_recorded():
    window = LatencyWindow(size=8)
    assert window.percentiles() == {}
    window.record(2.0)
    window.record(4.0)
    assert window.percentiles()["p50"] == 3.0  # the unused slots (zeros) are not samples


def test_counter_handles_sum_into_the_snapshot():
    metrics = MetricsRegistry()
    a, b = metrics.counter("x.received"), metrics.counter("x.received")
    a.value += 2
    b.value += 3
    metrics.inc("x.received")
    metrics.observe_ms("solve", 1.5)
    counters, latency, _ = metrics.snapshot()
    assert counters["x.received"] == 6
    assert latency["solve_p50"] == 1.5
