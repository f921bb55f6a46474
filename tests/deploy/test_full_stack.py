"""The whole simulated stack of docker-compose.yml across its two networks.

Operator side (capture, mappers, exoskeleton) on ``operator_net``, robot side
(robot_driver, force_mapper) on ``robot_net``, the routers linked over ``wan``. Probe
containers read and call the fabric the way a service would. The tests run in file order:
the last one takes the stack down and checks that nothing is left behind.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from tests.deploy.conftest import OPERATOR_ROUTER, ROBOT_ROUTER, make_stack

# the first test of a module also builds the image (minutes on a clean machine)
pytestmark = [pytest.mark.deploy, pytest.mark.slow, pytest.mark.timeout(900)]

STARTUP_TIMEOUT_S = 120.0
MOVING = ("armed", "running")
#: robot_driver defaults (hold_timeout_s, estop_timeout_s) plus the probe's 50 ms sampling
#: and container scheduling on a loaded 2-core machine
HOLD_WITHIN_S = 1.0
ESTOP_WITHIN_S = 2.5
STILL_RAD = 1e-3
#: wrist_pitch/yaw are hand joints in contact with the scene: one run saw them settle by
#: 0.036 rad while latched (the iiwa joints moved < 1e-8 rad); a followed target moves more
WRIST_SETTLE_RAD = 0.08
IIWA_DOF = 7


def _operator(stack, args, identity="operator"):
    return stack.run_probe("operator_net", OPERATOR_ROUTER, identity, args)


def _robot_side(stack, args):
    return stack.run_probe("robot_net", ROBOT_ROUTER, "robot", args)


def _states_seen_from_robot_side(stack, seconds: float = 3.0) -> list[list]:
    """robot/state rows ``[t_s, mode, arm q_rad, reason]`` seen within ``seconds``."""
    return _robot_side(stack, ["watch-state", "--seconds", str(seconds)]).last.get("states", [])


def _modes_seen_from_robot_side(stack, seconds: float = 3.0) -> set[str]:
    """Every mode robot/state showed within ``seconds``. On a loaded machine a slow solver
    can cause a short hold that the simulated operator re-arms, so tests look at sets."""
    return {s[1] for s in _states_seen_from_robot_side(stack, seconds)}


def _arm(stack) -> None:
    """Bring the robot to armed/running from any mode (reset first if it is latched)."""
    deadline = time.monotonic() + 60.0
    mode = None
    while time.monotonic() < deadline:
        states = _states_seen_from_robot_side(stack, 2.0)
        if any(s[1] in MOVING for s in states):
            return
        mode = states[-1][1] if states else None
        if mode in ("estop", "hold"):
            _operator(stack, ["control", "--action", "reset", "--seconds", "3"])
        if mode is not None:
            _operator(stack, ["control", "--action", "arm", "--seconds", "3"])
        time.sleep(1.0)
    raise AssertionError(f"robot not armed within 60 s (mode {mode!r})")


@pytest.fixture(scope="module")
def stack(docker_client, image):
    for s in make_stack(docker_client, image, "full"):
        s.up()
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        counts: dict = {}
        while time.monotonic() < deadline:
            counts = _operator(s, ["--connect-timeout-s", "30", "listen", "--key", "robot/state",
                                   "--seconds", "2"]).last.get("counts", {})
            if counts:
                break
        assert counts, f"no robot/state on the operator side within {STARTUP_TIMEOUT_S} s:\n" \
                       + s.run_compose("logs", "--tail", "30")
        yield s


def test_robot_state_and_feedback_reach_the_operator_side(stack):
    counts = _operator(stack, ["listen", "--key", "**", "--seconds", "3"]).last["counts"]
    # robot_driver publishes state at 125 Hz; under load we accept a third of that
    assert counts.get("teleop/sim/robot/state", 0) >= 120, counts
    assert counts.get("teleop/sim/robot/scene", 0) > 0, counts
    # force_mapper (robot side) -> exoskeleton_driver (operator side)
    assert counts.get("teleop/sim/operator/feedback", 0) > 0, counts


def test_targets_reach_the_robot_side(stack):
    counts = _robot_side(stack, ["listen", "--key", "robot/*/target", "--seconds", "3"]
                         ).last["counts"]
    assert counts.get("teleop/sim/robot/arm/target", 0) > 30, counts
    assert counts.get("teleop/sim/robot/hand/target", 0) > 30, counts


def test_wrong_identity_cannot_stop_or_command_the_robot(stack):
    _arm(stack)
    reply = _operator(stack, ["control", "--action", "estop", "--seconds", "2"], identity="robot")
    assert reply.last["answered"] is False, reply
    states = _states_seen_from_robot_side(stack)
    # (a watchdog stop on a loaded machine would say "no ... command", not control/estop)
    assert not [s for s in states if "control/estop" in s[3]], states[-3:]
    assert {s[1] for s in states} & set(MOVING)


def test_network_loss_holds_then_safe_stops_and_needs_rearm(stack, docker_client):
    _arm(stack)
    wan = docker_client.networks.get(stack.network("wan"))
    router = stack.container("router-robot")
    watch = stack.probe("robot_net", ROBOT_ROUTER, "robot", ["watch-state", "--seconds", "14"])
    watch.wait_ready()
    time.sleep(1.0)
    t_cut_s = time.time()
    wan.disconnect(router)
    time.sleep(4.0)
    wan.connect(router, aliases=["router-robot"])
    t_back_s = time.time()
    states = watch.result().last["states"]

    before = [s for s in states if s[0] < t_cut_s]
    after = [s for s in states if s[0] >= t_cut_s]
    # running, or in a short hold the simulated operator re-arms (a slow solver on a loaded
    # machine); not latched
    assert before and before[-1][1] in (*MOVING, "hold"), before[-3:]
    modes_after = [s[1] for s in after]
    assert "hold" in modes_after and "estop" in modes_after, modes_after
    t_hold_s = after[modes_after.index("hold")][0]
    i_estop = modes_after.index("estop")
    t_estop_s = after[i_estop][0]
    assert t_hold_s - t_cut_s <= HOLD_WITHIN_S, (t_hold_s - t_cut_s)
    assert t_hold_s < t_estop_s <= t_cut_s + ESTOP_WITHIN_S, (t_estop_s - t_cut_s)
    # latched: the only way out of estop is control/reset (-> idle), and no reset can cross
    # the cut, so estop lasts past the reconnect. (The simulated operator, like a person,
    # resets and re-arms after a watchdog e-stop once it sees one, so the way out may come.)
    rest = modes_after[i_estop:]
    n_latched = next((i for i, m in enumerate(rest) if m != "estop"), len(rest))
    t_latched_until_s = after[i_estop + n_latched - 1][0]
    assert t_latched_until_s > t_back_s, (t_latched_until_s - t_back_s)
    if n_latched < len(rest):
        assert rest[n_latched] == "idle", rest[n_latched - 1:n_latched + 3]
    # nothing moves from the e-stop until someone arms again (idle holds too), although
    # queued and fresh targets arrive after the reconnect
    n_still = next((i for i, m in enumerate(rest) if m not in ("estop", "idle")), len(rest))
    q_arm = np.array([s[2] for s in after[i_estop:i_estop + n_still]])
    drift_rad = np.abs(q_arm - q_arm[0]).max(axis=0)
    assert drift_rad[:IIWA_DOF].max() < STILL_RAD, drift_rad
    assert drift_rad[IIWA_DOF:].max() < WRIST_SETTLE_RAD, drift_rad

    # Zenoh notices the dead link at its lease (10 s) and reconnects within ~1 s of that;
    # seen here: targets back 4-7 s after the reconnect. 60 s covers a loaded CI machine.
    deadline = time.monotonic() + 60.0
    counts: dict = {}
    while time.monotonic() < deadline and not counts.get("teleop/sim/robot/arm/target"):
        counts = _robot_side(stack, ["listen", "--key", "robot/arm/target", "--seconds", "2"]
                             ).last["counts"]
    if not counts.get("teleop/sim/robot/arm/target"):
        logs = {svc: stack.container(svc).logs(tail=25).decode(errors="replace")
                for svc in ("router-robot", "router-operator", "arm_mapper")}
        raise AssertionError(f"the link never came back, 60 s after the reconnect: {logs}")
    # reset + arm from the operator side bring it back (if the simulated operator has not)
    _arm(stack)
    assert _modes_seen_from_robot_side(stack) & set(MOVING)


def test_compose_down_leaves_no_container_or_network(stack):
    containers, networks = stack.leftovers()
    assert len(containers) == 8 and len(networks) == 3, (containers, networks)
    stack.down()
    assert stack.leftovers() == ([], [])
