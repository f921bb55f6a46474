"""The two-machine deployment, played on one host: deploy/compose/robot-only.yml publishes
router-robot on a host port, deploy/compose/operator-only.yml (another compose project, so
other networks) dials it through the host, as an operator station dials a robot's address.
"""

from __future__ import annotations

import time

import pytest

from tests.deploy.conftest import OPERATOR_ROUTER, ROBOT_ROUTER, make_stack

# the first test of a module also builds the image (minutes on a clean machine)
pytestmark = [pytest.mark.deploy, pytest.mark.slow, pytest.mark.timeout(900)]

ROBOT_PORT = "17447"  # not the default, so a stack on this host's 7447 does not interfere


@pytest.fixture(scope="module")
def machines(docker_client, image):
    env = {"ROBOT_HOST": "host-gateway", "ROBOT_ROUTER_PORT": ROBOT_PORT}
    for robot in make_stack(docker_client, image, "robot", ["deploy/compose/robot-only.yml"], env):
        for operator in make_stack(docker_client, image, "op",
                                   ["deploy/compose/operator-only.yml"], env):
            robot.up()
            operator.up()
            yield robot, operator


def test_each_machine_runs_only_its_side(machines):
    robot, operator = machines
    on_robot = {c.labels["com.docker.compose.service"] for c in robot.client.containers.list(
        filters={"label": f"com.docker.compose.project={robot.project}"})}
    on_operator = {c.labels["com.docker.compose.service"] for c in operator.client.containers.list(
        filters={"label": f"com.docker.compose.project={operator.project}"})}
    assert on_robot == {"router-robot", "robot_driver", "force_mapper"}
    assert on_operator == {"router-operator", "capture", "hand_mapper", "arm_mapper",
                           "exoskeleton_driver"}


def test_state_and_targets_cross_between_the_machines(machines):
    robot, operator = machines
    deadline = time.monotonic() + 120.0
    state = targets = 0
    while time.monotonic() < deadline and not (state and targets):
        state = operator.run_probe("operator_net", OPERATOR_ROUTER, "operator", [
            "--connect-timeout-s", "30", "listen", "--key", "robot/state", "--seconds", "2",
        ]).last.get("counts", {}).get("teleop/sim/robot/state", 0)
        targets = robot.run_probe("robot_net", ROBOT_ROUTER, "robot", [
            "--connect-timeout-s", "30", "listen", "--key", "robot/arm/target", "--seconds", "2",
        ]).last.get("counts", {}).get("teleop/sim/robot/arm/target", 0)
    assert state > 0, "robot/state never reached the operator machine"
    assert targets > 0, "arm targets never reached the robot machine"


def test_published_port_wants_a_client_certificate(machines):
    # what a host on the robot machine's network meets: the port answers TLS (the operator
    # identity gets in) but refuses a client that has no certificate
    robot, operator = machines
    endpoint = f"tls/router-robot:{ROBOT_PORT}"
    via_host = {"router-robot": "host-gateway"}
    with_cert = operator.run_probe("wan", endpoint, "operator",
                                   ["--connect-timeout-s", "10", "connect"], extra_hosts=via_host)
    without = operator.run_probe("wan", endpoint, None, ["--connect-timeout-s", "3", "connect"],
                                 extra_hosts=via_host)
    assert with_cert.exit_code == 0, with_cert
    assert without.exit_code == 3 and "connect" in without.last["error"], without
