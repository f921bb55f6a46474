"""capture (sim and replay backends) and `teleop record`, as processes over zenoh."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from common.messages import GloveSample, ImuSample
from common.recording import SessionReader
from services.up import free_base_port

pytestmark = pytest.mark.integration


def _capture(rig, port, *extra, env=None):
    return subprocess.Popen(
        [sys.executable, "-m", "services.capture", "--rig", rig,
         "--set", f"zenoh.local_base_port={port}", "--log-level", "warning", *extra],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)


def _record(rig, port, out, duration_s):
    return subprocess.Popen(
        [sys.executable, "-m", "services.cli", "record", "--rig", rig, "--base-port", str(port),
         "--out", str(out), "--duration", str(duration_s), "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(8)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _finish(rec, cap):
    """Ctrl-C the recorder (it closes the file cleanly), then stop the capture."""
    rec.send_signal(signal.SIGINT)
    rec.wait(30)
    _stop(cap)


def _decoded(path, key, cls):
    return [(rec.t_ns, cls.decode(rec.payload)) for rec in SessionReader.open(path)
            if rec.key == key]


def _wait_for_messages(path, timeout_s=60.0):  # process start-up on a loaded machine
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if os.path.exists(path) and os.path.getsize(path) > 4096:
            return
        time.sleep(0.2)
    raise AssertionError(f"nothing recorded in {path} within {timeout_s} s")


@pytest.fixture
def sim_session(tmp_path):
    """A 3 s recording of the simulated operator (no robot: it calibrates and waits)."""
    rig, port = f"cap{os.getpid()}", free_base_port()
    out = tmp_path / "sim.dxt"
    cap = _capture(rig, port, "--set", "device.operator.robot_wait_s=600")
    rec = _record(rig, port, out, 60.0)
    try:
        _wait_for_messages(out)  # capture is up and flowing
        time.sleep(3.0)
    finally:
        _finish(rec, cap)
    return rig, port, out


def test_sim_capture_publishes_glove_and_imu_at_100_hz_stamped_at_capture(sim_session):
    _, _, path = sim_session
    reader = SessionReader.open(path)
    assert reader.indexed  # a clean stop wrote the footer
    glove = _decoded(path, "operator/glove", GloveSample)
    imu = _decoded(path, "operator/imu", ImuSample)
    for msgs in (glove, imu):
        t = np.array([m.t_ns for _, m in msgs]) * 1e-9
        # the median period is the rate the loop keeps; a busy machine only adds late ticks
        assert np.median(np.diff(t)) == pytest.approx(0.010, abs=0.0015)
        assert (len(t) - 1) / (t[-1] - t[0]) > 60.0
        assert all(m.src_t_ns == m.t_ns for _, m in msgs)  # a source sample is its own origin
        assert all(rx >= m.t_ns for rx, m in msgs)
    # the operator moves (calibration poses): the glove readings change over the session
    fibres = np.array([m.fibres for _, m in glove])
    assert np.ptp(fibres, axis=0).max() > 100.0


def test_replay_plays_a_session_at_recorded_timing(sim_session, tmp_path):
    rig, port, path = sim_session
    original = _decoded(path, "operator/glove", GloveSample)
    out = tmp_path / "replayed.dxt"
    rig2 = rig + "r"
    rec = _record(rig2, port, out, 60.0)
    time.sleep(1.5)  # the recorder is subscribed before the replay starts
    cap = _capture(rig2, port, "--replay", str(path))
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            time.sleep(0.5)
            if os.path.exists(out) and len(SessionReader.open(out)) >= 2 * len(original) - 5:
                break
        time.sleep(0.5)
    finally:
        _finish(rec, cap)
    replayed = _decoded(out, "operator/glove", GloveSample)
    assert len(replayed) >= len(original) - 2
    # same readings, in order
    n = min(len(original), len(replayed))
    a = np.array([m.fibres for _, m in original[:n]])
    b = np.array([m.fibres for _, m in replayed[:n]])
    assert np.allclose(a, b)
    # same timing: the replay spans the recorded duration (± scheduling jitter)
    span = lambda msgs: (msgs[n - 1][1].t_ns - msgs[0][1].t_ns) * 1e-9  # noqa: E731
    assert span(replayed) == pytest.approx(span(original), abs=0.15)
    # restamped at replay time: src_t_ns is the replay's capture time, not the original's
    assert replayed[0][1].src_t_ns > original[-1][1].t_ns


def test_a_recorder_killed_mid_write_leaves_a_replayable_file(tmp_path):
    rig, port = f"kill{os.getpid()}", free_base_port()
    out = tmp_path / "crash.dxt"
    cap = _capture(rig, port, "--set", "device.operator.robot_wait_s=600")
    rec = _record(rig, port, out, 60.0)
    try:
        _wait_for_messages(out)
        time.sleep(1.0)
        rec.kill()  # SIGKILL: no footer, maybe half a record
        rec.wait(5)
    finally:
        _stop(cap)
    reader = SessionReader.open(out)
    assert not reader.indexed
    assert len(reader) > 50
    for rec_ in reader:  # every complete record decodes
        cls = GloveSample if rec_.key == "operator/glove" else ImuSample
        cls.decode(rec_.payload)


_LAB_DEVICE = '''
import numpy as np
from services.capture.devices import Device, DeviceConfig, Reading, register_device


class ConstGloveConfig(DeviceConfig):
    level: float = 1234.0


@register_device("const_glove", ConstGloveConfig)
class ConstGlove(Device):
    def read(self, now_s):
        q = np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
        return Reading(glove_fibres=np.full(19, self.config.level), imu_quats=q)
'''


def test_a_lab_device_registered_from_its_own_module_is_published(tmp_path):
    (tmp_path / "mylab_glove.py").write_text(_LAB_DEVICE)
    rig, port = f"lab{os.getpid()}", free_base_port()
    out = tmp_path / "lab.dxt"
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}:{os.environ.get('PYTHONPATH', '')}")
    cap = _capture(rig, port, "--set", 'device_module="mylab_glove"',
                   "--set", 'backend="const_glove"', "--set", "device.level=777.0", env=env)
    rec = _record(rig, port, out, 60.0)
    try:
        _wait_for_messages(out)
        time.sleep(1.0)
    finally:
        _finish(rec, cap)
    glove = _decoded(out, "operator/glove", GloveSample)
    assert len(glove) > 50
    assert all(np.all(m.fibres == 777.0) for _, m in glove)  # the device's config reached it
