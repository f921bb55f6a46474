"""The robot backend interface: lookup by name or 'module:Class', errors that list the choices,
and the defaults a hardware backend inherits."""

import numpy as np
import pytest

from common.models import ROBOT_JOINT_NAMES, joint_limits_rad
from common.robot_backend import BackendError, RobotBackend, create_backend, register_backend


class FirstOrderRobot(RobotBackend):
    """A tiny in-memory robot: each poll moves q halfway to the command (no physics)."""

    name = "first_order"

    def __init__(self, config) -> None:
        self.q = np.zeros(len(ROBOT_JOINT_NAMES))
        self.cmd = self.q.copy()
        self.connected = False

    def connect(self) -> None:
        self.connected = True

    def read_state(self, q_rad, dq_rad_s) -> None:
        q_rad[:] = self.q
        dq_rad_s[:] = 0.0

    def command(self, q_rad) -> None:
        self.cmd[:] = q_rad

    def hold(self) -> None:
        self.cmd[:] = self.q

    def disconnect(self) -> None:
        self.connected = False

    def poll(self, now_s: float) -> None:
        self.q += 0.5 * (self.cmd - self.q)


class NotABackend:
    pass


def test_registered_backend_is_created_by_name():
    register_backend("first_order_test")(FirstOrderRobot)
    b = create_backend("first_order_test", config=None)
    assert isinstance(b, FirstOrderRobot)


def test_module_colon_class_imports_a_lab_backend():
    b = create_backend("tests.unit.test_robot_backend:FirstOrderRobot", config=None)
    b.connect()
    b.command(np.full(32, 0.2))
    b.poll(0.0)
    q, dq = np.zeros(32), np.zeros(32)
    b.read_state(q, dq)
    np.testing.assert_allclose(q, 0.1)


def test_unknown_backend_lists_the_choices():
    with pytest.raises(BackendError, match="mujoco"):
        create_backend("kuka", config=None)


def test_a_class_that_is_not_a_backend_is_refused():
    with pytest.raises(BackendError, match="not a RobotBackend"):
        create_backend("tests.unit.test_robot_backend:NotABackend", config=None)


def test_missing_module_says_what_to_give():
    with pytest.raises(BackendError, match="package.module:ClassName"):
        create_backend("no_such_lab.fri:FriBackend", config=None)


def test_hardware_defaults_model_limits_and_no_scene():
    b = FirstOrderRobot(None)
    lo, hi = b.joint_limits_rad()
    np.testing.assert_array_equal(lo, joint_limits_rad()[0])
    assert b.velocity_limits_rad_s().shape == (32,)
    assert b.scene() is None
    assert b.read_fingertip_forces(np.zeros(15)) is False
    with pytest.raises(BackendError, match="simulation only"):
        b.reset_scene(1)
    with pytest.raises(BackendError):
        b.home()
