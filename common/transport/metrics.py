"""Counters and latency windows a service publishes on ``metrics/<service>``."""

from __future__ import annotations

import threading
from collections import defaultdict
from typing import Any

import numpy as np

from common.fastpath import compiled


class _PythonRing:
    """The ring of :class:`LatencyWindow` in Python (``common.fastpath.compiled.Window`` is
    the same in C): the last ``size`` durations [ms], how many were ever recorded and the
    largest ever. A list, not a numpy array: storing a Python float into a numpy array goes
    through numpy's scalar conversion, a third of the per-sample bookkeeping once."""

    __slots__ = ("_buf", "_size", "_n", "_i", "count", "max_ms")

    def __init__(self, size: int = 4096) -> None:
        if size < 1:
            raise ValueError(f"a latency window holds at least 1 sample, not {size}")
        self._buf: list[float] = [0.0] * size
        self._size = size
        self._n = 0
        self._i = 0
        self.count = 0
        self.max_ms = 0.0

    def record(self, value_ms: float) -> None:
        """Add one duration [ms]."""
        i = self._i
        self._buf[i] = value_ms
        i += 1
        self._i = 0 if i == self._size else i
        if self._n < self._size:
            self._n += 1
        self.count += 1
        if value_ms > self.max_ms:
            self.max_ms = value_ms

    def samples(self) -> list[float]:
        """The recorded window [ms] (in no particular order)."""
        return self._buf[: self._n]


class LatencyWindow(compiled.Window if compiled is not None else _PythonRing):
    """The last ``size`` samples of a duration [ms]; percentiles on demand.

    A ring buffer rather than a fixed-bucket histogram: exact percentiles over a recent
    window are what an operator wants to read, and recording is one store. ``count`` and
    ``max_ms`` cover every sample ever recorded, not only the window's. Every received
    message records its age here, so the ring is compiled where it can be (see
    :mod:`common.fastpath`).
    """

    __slots__ = ()

    def percentiles(self) -> dict[str, float]:
        """``{"p50": …, "p99": …, "max": …, "n": …}`` over the window [ms]; empty if none."""
        samples = self.samples()
        if not samples:
            return {}
        p50, p99 = np.percentile(samples, (50, 99))
        return {"p50": float(p50), "p99": float(p99), "max": float(self.max_ms),
                "n": float(self.count)}


class Counter:
    """A counter handle for one writer thread: ``c.value += 1`` with no lock and no lookup.

    The per-sample hot path (a subscriber's receive thread) counts through these; the
    registry sums the handles of a name when it takes a snapshot.
    """

    __slots__ = ("value",)

    def __init__(self) -> None:
        self.value = 0


class MetricsRegistry:
    """Thread-safe counters, latency windows and gauges of one service."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.counters: dict[str, int] = defaultdict(int)
        self.latencies: dict[str, LatencyWindow] = {}
        self.values: dict[str, float | str] = {}
        self._handles: dict[str, list[Counter]] = defaultdict(list)

    def counter(self, name: str, handle: Any = None) -> Counter:
        """A new handle counting into ``name``, for one writer thread (see :class:`Counter`).

        ``handle``: count with this object instead, anything whose ``value`` is its count
        (the compiled publisher and subscriber count in C and are their own handles).
        """
        handle = Counter() if handle is None else handle
        with self._lock:
            self._handles[name].append(handle)
        return handle

    def window(self, name: str) -> LatencyWindow:
        """The latency window ``name``, for recording from one thread without the lock."""
        with self._lock:
            window = self.latencies.get(name)
            if window is None:
                window = self.latencies[name] = LatencyWindow()
            return window

    def inc(self, name: str, by: int = 1) -> None:
        """Add ``by`` to counter ``name``."""
        with self._lock:
            self.counters[name] += by

    def observe_ms(self, name: str, value_ms: float) -> None:
        """Record a duration [ms] in window ``name`` (e.g. ``solve``, ``e2e``)."""
        with self._lock:
            window = self.latencies.get(name)
            if window is None:
                window = self.latencies[name] = LatencyWindow()
            window.record(value_ms)

    def set_value(self, name: str, value: float | str) -> None:
        """Set a gauge (mode, rate, …)."""
        with self._lock:
            self.values[name] = value

    def snapshot(self) -> tuple[dict[str, int], dict[str, float], dict[str, float | str]]:
        """Counters, flattened latency summaries (``<name>_p50`` …) and gauges."""
        with self._lock:
            counters = dict(self.counters)
            for name, handles in self._handles.items():
                counters[name] = counters.get(name, 0) + sum(h.value for h in handles)
            lat: dict[str, float] = {}
            for name, window in self.latencies.items():
                for k, v in window.percentiles().items():
                    lat[f"{name}_{k}"] = v
            values = dict(self.values)
        return counters, lat, values
