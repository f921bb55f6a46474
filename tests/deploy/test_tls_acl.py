"""TLS and access control between the two sides, with only the two routers of the stack up.

Probe containers stand in for services: on ``operator_net`` through router-operator, on
``robot_net`` through router-robot, so every message that reaches the other side has
crossed both routers and the ``wan`` link.
"""

from __future__ import annotations

import time

import pytest

from tests.deploy.conftest import OPERATOR_ROUTER, ROBOT_ROUTER, make_stack

# the first test of a module also builds the image (minutes on a clean machine)
pytestmark = [pytest.mark.deploy, pytest.mark.slow, pytest.mark.timeout(900)]


@pytest.fixture(scope="module")
def routers(docker_client, image):
    for stack in make_stack(docker_client, image, "acl"):
        stack.up("router-robot", "router-operator")
        # the operator router dials the robot router; wait until a probe gets across
        probe = stack.run_probe("operator_net", OPERATOR_ROUTER, "operator",
                                ["--connect-timeout-s", "30", "connect"])
        assert probe.last.get("connected"), probe
        yield stack


def test_client_without_certificate_cannot_connect(routers):
    result = routers.run_probe("operator_net", OPERATOR_ROUTER, None,
                               ["--connect-timeout-s", "3", "connect"])
    assert result.exit_code == 3 and result.last["connected"] is False, result


def test_certificate_of_untrusted_ca_cannot_connect(routers):
    # the CN says "operator", but no CA the routers trust signed it
    result = routers.run_probe("robot_net", ROBOT_ROUTER, "untrusted/operator",
                               ["--connect-timeout-s", "3", "connect"])
    assert result.exit_code == 3 and result.last["connected"] is False, result


def test_plain_tcp_is_refused(routers):
    result = routers.run_probe("operator_net", "tcp/router-operator:7447", None,
                               ["--connect-timeout-s", "3", "connect"])
    assert result.exit_code == 3, result


def test_only_operator_targets_reach_the_robot_side(routers):
    listener = routers.probe("robot_net", ROBOT_ROUTER, "robot",
                             ["listen", "--key", "robot/arm/target", "--seconds", "120"])
    listener.wait_ready()
    # the wrong identity first: a valid certificate of the deployment, but CN=robot
    intruder = routers.run_probe("operator_net", OPERATOR_ROUTER, "robot",
                                 ["put-arm-target", "--seconds", "1", "--rate-hz", "20"])
    operator = routers.run_probe("operator_net", OPERATOR_ROUTER, "operator",
                                 ["put-arm-target", "--seconds", "1", "--rate-hz", "20"])
    time.sleep(1.0)  # the last targets on their way
    got = listener.stop().last["counts"].get("teleop/sim/robot/arm/target", 0)
    # both knew of the subscriber (the router forwards declarations to either role), so a
    # missing target was dropped by the router, not at the source
    assert intruder.last["matched"] and operator.last["matched"], (intruder.last, operator.last)
    # every operator target crossed both routers; not one of the intruder's did
    assert got == operator.last["sent"], (got, operator.last, intruder.last)


def test_robot_identity_cannot_call_control(routers):
    server = routers.probe("robot_net", ROBOT_ROUTER, "robot",
                           ["serve-control", "--action", "estop", "--seconds", "120"])
    server.wait_ready()
    from_robot_side = routers.run_probe("robot_net", ROBOT_ROUTER, "robot",
                                        ["control", "--action", "estop", "--seconds", "2"])
    from_operator = routers.run_probe("operator_net", OPERATOR_ROUTER, "operator",
                                      ["control", "--action", "estop", "--seconds", "3"])
    served = server.stop().last["queries"]
    assert from_operator.last["answered"] is True, from_operator
    assert from_robot_side.last["answered"] is False, from_robot_side
    assert served == 1  # the robot identity's query never reached the queryable


def test_robot_identity_may_report_state_to_the_operator_side(routers):
    # the other half of the policy: what the robot side publishes reaches the operator side
    listener = routers.probe("operator_net", OPERATOR_ROUTER, "operator",
                             ["listen", "--key", "robot/state", "--seconds", "120"])
    listener.wait_ready()
    robot = routers.run_probe("robot_net", ROBOT_ROUTER, "robot",
                              ["put", "--key", "robot/state", "--seconds", "1", "--rate-hz", "20"])
    time.sleep(1.0)
    got = listener.stop().last["counts"].get("teleop/sim/robot/state", 0)
    assert robot.last["matched"] and got == robot.last["sent"], (got, robot.last)
