"""Session files: round trip, index, and recovery of a file cut off by a crash."""

from __future__ import annotations

import numpy as np
import pytest

from common.messages import GloveSample, ImuSample
from common.recording import MAGIC, RecordingError, SessionReader, SessionWriter


def _write_session(path, n=50):
    msgs = []
    with SessionWriter(path, rig="testrig", meta={"note": "unit"}) as w:
        for i in range(n):
            glove = GloveSample(fibres=np.full(19, float(i))).stamped(i + 1, 1_000 + i)
            payload = glove.encode()
            w.write(1_000_000_000 + i * 10_000_000, "operator/glove", payload)
            msgs.append(("operator/glove", payload))
            if i % 5 == 0:
                imu = ImuSample().stamped(i + 1).encode()
                w.write(1_000_000_000 + i * 10_000_000 + 1, "operator/imu", imu)
                msgs.append(("operator/imu", imu))
    return msgs


def test_round_trip_keeps_order_keys_payloads_and_header(tmp_path):
    path = tmp_path / "s.dxt"
    msgs = _write_session(path)
    r = SessionReader.open(path)
    assert r.indexed and r.truncated_bytes == 0
    assert r.header["rig"] == "testrig" and r.header["note"] == "unit"
    got = [(rec.key, rec.payload) for rec in r]
    assert got == msgs
    assert r.keys() == {"operator/glove": 50, "operator/imu": 10}
    assert r.duration_s == pytest.approx(0.49, abs=1e-6)
    assert GloveSample.decode(r.record(0).payload).fibres[0] == 0.0


def test_truncated_file_replays_every_complete_record(tmp_path):
    path = tmp_path / "s.dxt"
    msgs = _write_session(path)
    data = path.read_bytes()
    full = SessionReader.open(path)
    # Cut in the middle of record 30: records 0..29 were complete when the "crash" came.
    cut = full.offsets[30] + 7
    path.write_bytes(data[:cut])
    r = SessionReader.open(path)
    assert not r.indexed
    assert len(r) == 30
    assert [(rec.key, rec.payload) for rec in r] == msgs[:30]
    assert r.truncated_bytes == 7


def test_corrupt_record_stops_the_scan_there(tmp_path):
    path = tmp_path / "s.dxt"
    msgs = _write_session(path)
    full = SessionReader.open(path)
    data = bytearray(path.read_bytes())
    data[full.offsets[12] + 12] ^= 0xFF  # flip a byte in record 12's body: CRC mismatch
    path.write_bytes(bytes(data[: full.offsets[40]]))  # and no footer
    r = SessionReader.open(path)
    assert len(r) == 12
    assert [(rec.key, rec.payload) for rec in r] == msgs[:12]


def test_missing_footer_rebuilds_the_same_index(tmp_path):
    path = tmp_path / "s.dxt"
    _write_session(path)
    full = SessionReader.open(path)
    path.write_bytes(path.read_bytes()[:-16])  # trailer gone, index record still there
    r = SessionReader.open(path)
    assert not r.indexed
    assert r.offsets == full.offsets and r.times_ns == full.times_ns


def test_writer_flushes_so_an_unclosed_file_is_readable(tmp_path):
    path = tmp_path / "s.dxt"
    w = SessionWriter(path, flush_period_s=0.0)
    for i in range(5):
        w.write(i, "operator/imu", ImuSample().stamped(i + 1).encode())
    r = SessionReader.open(path)  # the writer is still open, as after a kill -9
    assert len(r) == 5
    w.close()


def test_not_a_session_file_is_refused_with_a_hint(tmp_path):
    path = tmp_path / "x.bin"
    path.write_bytes(b"hello world, not a recording")
    with pytest.raises(RecordingError, match="teleop record"):
        SessionReader.open(path)
    path.write_bytes(MAGIC + b"\x05\x00")
    with pytest.raises(RecordingError, match="header"):
        SessionReader.open(path)
