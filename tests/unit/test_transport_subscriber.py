"""Subscriber behaviour without a network: validation counters and conflation."""

from __future__ import annotations

import threading
import time

from common.messages import ImuSample
from common.transport.metrics import MetricsRegistry
from common.transport.pubsub import Subscriber
from tests.fake_zenoh import FakeSample, FakeSession


def _sample(seq: int) -> FakeSample:
    return FakeSample(ImuSample(src_t_ns=seq).stamped(seq).encode(), "teleop/x/operator/imu")


def test_conflating_subscriber_hands_a_slow_handler_only_the_newest_sample():
    seen: list[int] = []
    release = threading.Event()

    def slow_handler(msg: ImuSample) -> None:
        seen.append(msg.seq)
        release.wait(2.0)

    metrics = MetricsRegistry()
    session = FakeSession()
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
    session = FakeSession()
    Subscriber(session, "k", ImuSample, lambda m: seen.append(m.seq), metrics, "operator/imu",
               None)
    for seq in (1, 2, 3):
        session.callback(_sample(seq))
    session.callback(FakeSample(b"\x00garbage"))
    assert seen == [1, 2, 3]
    counters = metrics.snapshot()[0]
    assert counters["operator/imu.received"] == 3
    assert counters["operator/imu.rejected"] == 1
    assert counters["operator/imu.rejected.<payload>"] == 1
