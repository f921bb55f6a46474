"""Subscriber behaviour without a network: validation counters and conflation."""

from __future__ import annotations

import threading
import time

from common.messages import ImuSample
from common.transport.metrics import MetricsRegistry
from common.transport.pubsub import Subscriber


class _Payload:
    def __init__(self, data: bytes) -> None:
        self._data = data

    def to_bytes(self) -> bytes:
        return self._data


class _Sample:
    def __init__(self, data: bytes) -> None:
        self.payload = _Payload(data)
        self.key_expr = "teleop/x/operator/imu"


class _Session:
    """Stands in for zenoh.Session: the test calls the subscriber's callback itself."""

    def declare_subscriber(self, key, callback):
        self.callback = callback
        return self

    def undeclare(self) -> None:
        pass


def _sample(seq: int) -> _Sample:
    return _Sample(ImuSample(src_t_ns=seq).stamped(seq).encode())


def test_conflating_subscriber_hands_a_slow_handler_only_the_newest_sample():
    seen: list[int] = []
    release = threading.Event()

    def slow_handler(msg: ImuSample) -> None:
        seen.append(msg.seq)
        release.wait(2.0)

    metrics = MetricsRegistry()
    session = _Session()
    sub = Subscriber(session, "k", ImuSample, slow_handler, metrics, "operator/imu",
                     threading.RLock(), conflate=True)
    session.callback(_sample(1))
    deadline = time.monotonic() + 2
    while not seen and time.monotonic() < deadline:
        time.sleep(0.005)
    for seq in range(2, 10):  # arrive while the handler is busy with sample 1
        session.callback(_sample(seq))
    release.set()
    deadline = time.monotonic() + 2
    while len(seen) < 2 and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(0.05)
    sub.undeclare()
    assert seen == [1, 9]  # 2..8 skipped: no backlog
    counters = metrics.snapshot()[0]
    assert counters["operator/imu.conflated"] == 7
    assert counters["operator/imu.received"] == 9


def test_plain_subscriber_delivers_every_valid_sample_and_counts_bad_ones():
    seen: list[int] = []
    metrics = MetricsRegistry()
    session = _Session()
    Subscriber(session, "k", ImuSample, lambda m: seen.append(m.seq), metrics, "operator/imu",
               None)
    for seq in (1, 2, 3):
        session.callback(_sample(seq))
    session.callback(_Sample(b"\x00garbage"))
    assert seen == [1, 2, 3]
    counters = metrics.snapshot()[0]
    assert counters["operator/imu.received"] == 3
    assert counters["operator/imu.rejected"] == 1
    assert counters["operator/imu.rejected.<payload>"] == 1
