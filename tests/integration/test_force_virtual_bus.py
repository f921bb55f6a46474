"""The embedded default (`teleop up`): exoskeleton_driver with the simulated exoskeleton on an
in-process virtual CAN bus, force_mapper beside it, over the Zenoh loopback mesh.

No namespace needed; what reaches the device is read from the driver's metrics.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from common.config import ZenohConfig
from common.messages import FingertipForce, Metrics
from common.transport import open_session
from common.transport.local import free_loopback_ports

pytestmark = [pytest.mark.integration]
REPO = Path(__file__).resolve().parents[2]
TIPS = ("thumb", "index", "middle", "ring", "little")


def test_default_stack_renders_eq9_on_simulated_exoskeleton(tmp_path):
    base = free_loopback_ports(7)
    common = ["--set", f"zenoh.local_base_port={base}", "--set", "metrics_period_s=0.2",
              "--log-level", "warning"]
    procs = [subprocess.Popen([sys.executable, "-m", f"services.{name}", *common],
                              cwd=str(REPO),
                              stderr=open(tmp_path / f"{name}.log", "wb"))  # noqa: SIM115
             for name in ("force_mapper", "exoskeleton_driver")]
    session = open_session(ZenohConfig(local_base_port=base), None)
    latest: dict[str, Metrics] = {}
    session.declare_subscriber("teleop/sim/metrics/exoskeleton_driver",
                               lambda s: latest.update(m=Metrics.decode(s.payload.to_bytes())))
    pub = session.declare_publisher("teleop/sim/robot/fingertip_force")
    magnitudes = np.array([0.5, 1.0, 2.0, 3.0, 6.0])
    expected = 2.0 * (1.0 - np.exp(-0.5 * magnitudes))
    forces = np.zeros((5, 3))
    forces[:, 1] = -magnitudes
    msg = FingertipForce(forces_n=forces.ravel())
    try:
        deadline = time.monotonic() + 30.0
        values: dict = {}
        seq = 0
        while time.monotonic() < deadline:
            seq += 1
            msg.stamped(seq)
            msg.src_t_ns = msg.t_ns
            pub.put(msg.encode())
            time.sleep(0.005)
            m = latest.get("m")
            if m is not None and m.values.get("state") == "active":
                values = m.values
                applied = np.array([values[f"sim_applied_{t}_n"] for t in TIPS])
                if np.allclose(applied, expected, atol=0.01):
                    break
        else:
            pytest.fail(f"the simulated exoskeleton never rendered eq 9; last metrics {values}")
        command = np.array([values[f"command_{t}_n"] for t in TIPS])
        np.testing.assert_allclose(command, expected, atol=1e-9)
    finally:
        session.close()
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(10)
