"""The simulated robot: actuator mapping with DIP coupling, servo tracking, fingertip forces,
scene poses, object re-placement, and real-time pacing (fake clock)."""

import time

import numpy as np
import pytest

from common.models import DIP_PIP_COUPLING, ROBOT_JOINT_NAMES
from common.sim.realtime import RealTimePacer
from common.sim.robot_sim import RobotSim, home_q_rad

J = {n: i for i, n in enumerate(ROBOT_JOINT_NAMES)}


@pytest.fixture(scope="module")
def sim() -> RobotSim:
    return RobotSim(["bottle"])


def test_position_servos_track_the_command(sim):
    sim.reset()
    q = home_q_rad()
    q[J["iiwa_joint_7"]] += 0.3
    q[J["index_mcp_flex"]] = 0.6
    sim.command(q)
    sim.step(600)
    measured = np.zeros(32)
    sim.read_q(measured)
    assert measured[J["iiwa_joint_7"]] == pytest.approx(q[J["iiwa_joint_7"]], abs=0.01)
    assert measured[J["index_mcp_flex"]] == pytest.approx(0.6, abs=0.02)


def test_dip_is_not_actuated_and_follows_its_pip(sim):
    sim.reset()
    q = home_q_rad()
    q[J["middle_pip"]] = 1.0
    q[J["middle_dip"]] = 0.0  # ignored: the DIP has no actuator
    sim.command(q)
    sim.step(600)
    measured = np.zeros(32)
    sim.read_q(measured)
    assert measured[J["middle_pip"]] == pytest.approx(1.0, abs=0.03)
    assert measured[J["middle_dip"]] == pytest.approx(DIP_PIP_COUPLING * measured[J["middle_pip"]],
                                                      abs=0.02)


def test_fingertip_forces_zero_in_free_air_and_up_when_pressing_the_table(sim):
    sim.reset()
    sim.step(200)
    forces = np.zeros(15)
    sim.fingertip_forces_world_n(forces)
    assert np.abs(forces).max() < 1e-9
    # Fingers pointing down, tips pushed into the table top (z = 0).
    press = home_q_rad((0.0, 0.6, 0.0, -1.75, 0.0, 1.0, 0.0, 0.0, 0.0))
    sim.set_robot_q(press)
    sim.reset_objects()
    sim.step(300)
    sim.fingertip_forces_world_n(forces)
    f = forces.reshape(5, 3)
    assert f[1, 2] > 1.0 and f[2, 2] > 1.0  # index and middle pushed up by the table
    assert np.abs(f[0]).max() < 1e-9  # the thumb touches nothing


def test_scene_poses_in_the_base_frame(sim):
    sim.reset()
    poses = np.zeros(7 * len(sim.scene_names))
    sim.scene_poses(poses)
    table, bottle = poses.reshape(-1, 7)
    assert sim.scene_names == ["table", "bottle"]
    assert table[2] == pytest.approx(0.0)
    assert 0.3 < bottle[0] < 0.8 and bottle[2] == pytest.approx(0.1, abs=0.01)
    assert np.linalg.norm(bottle[3:]) == pytest.approx(1.0)


def test_scene_reset_seed_jitters_objects_but_not_the_robot(sim):
    sim.reset()
    nominal = np.zeros(14)
    sim.scene_poses(nominal)
    q_before = np.zeros(32)
    sim.read_q(q_before)
    sim.reset_objects(seed=5)
    moved = np.zeros(14)
    sim.scene_poses(moved)
    offset = np.linalg.norm(moved[7:9] - nominal[7:9])
    assert 0.0 < offset <= 0.02 * np.sqrt(2) + 1e-9
    sim.reset_objects(seed=0)
    again = np.zeros(14)
    sim.scene_poses(again)
    np.testing.assert_allclose(again, nominal, atol=1e-9)
    q_after = np.zeros(32)
    sim.read_q(q_after)
    np.testing.assert_array_equal(q_after, q_before)


def test_bottle_scene_steps_faster_than_real_time(sim):
    sim.reset()
    n = 500
    t0 = time.perf_counter()
    sim.step(n)
    cost_s = time.perf_counter() - t0
    assert n * sim.timestep_s / cost_s > 3.0  # measured ≈ 25x on an idle 2-core machine


def test_pacer_runs_the_steps_the_clock_owes():
    p = RealTimePacer(0.002, max_catch_up_steps=8, now_s=10.0)
    assert p.due(10.001) == 0
    assert p.due(10.0041) == 2
    assert p.due(10.0041) == 0
    assert p.due(10.010) == 3


def test_pacer_drops_time_instead_of_bursting():
    p = RealTimePacer(0.002, max_catch_up_steps=4, now_s=0.0)
    assert p.due(0.1) == 4  # 50 owed: run 4, forgive 46
    assert p.dropped_steps == 46
    assert p.due(0.102) == 1


def test_pacer_reports_the_real_time_factor():
    p = RealTimePacer(0.002, now_s=0.0, window_s=1.0)
    t = 0.0
    while t < 1.0:
        t += 0.004
        n = p.due(t)
        p.record(n, 0.0001 * n, t)
    assert p.rtf == pytest.approx(1.0, abs=0.01)
    assert p.max_rtf == pytest.approx(20.0)
