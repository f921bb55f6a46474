"""Simulated operator: human arm IK, wearables, and the task state machine in a fake loop.

The fake loop stands in for the mappers and the robot: it calibrates the IMUs from the
readings the operator sends in the calibration pose, maps the hand position change with
eq 5–7 (its own, true, ρ and rotation, which the operator only believes it knows) and
moves a "robot hand" there with a first-order lag, as the real stack would.
"""

from __future__ import annotations

import numpy as np
import pytest

from common.human.arm import ArmShape, ImuCalibration, hand_position_m
from common.human.glove import calibrate_two_pose
from common.human.hand import TIP_KEYPOINTS, default_hand
from common.mapping.hand import load_mapping
from common.rotations import quat_from_axis_angle, quat_to_matrix
from common.sim.operator import Observation, OperatorBeliefs, OperatorParams, SimOperator
from common.sim.operator_arm import READY_POSE_RAD, HumanArmIK
from common.sim.operator_devices import SimWearables, WearableParams
from common.sim.operator_tasks import (
    OBJECTS,
    TASK_NAMES,
    THUMB_ALONGSIDE_RAD,
    build_task,
    power_grasp_pose,
)

DT = 0.01
BOTTLE = np.array([0.65, 0.10, 0.10])


def test_arm_ik_reaches_a_reachable_point_with_the_palm_orientation_kept():
    ik = HumanArmIK()
    p0, R0, _ = ik.forward(READY_POSE_RAD)
    quat0 = ik.palm_quat(READY_POSE_RAD)
    goal = p0 + np.array([0.12, -0.06, 0.10])
    q = READY_POSE_RAD.copy()
    for _ in range(80):
        res = ik.solve(q, goal, quat0)
        q = res.q7_rad
    assert res.pos_err_m < 0.005 and res.rot_err_rad < 0.02
    assert np.all(q >= ik.lower_rad - 1e-12) and np.all(q <= ik.upper_rad + 1e-12)


def test_arm_ik_jacobian_matches_finite_differences():
    ik = HumanArmIK()
    q = READY_POSE_RAD + np.array([0.1, -0.05, 0.2, -0.3, 0.2, 0.1, -0.1])
    _, _, J = ik.forward(q)
    h = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        numeric = (ik.forward(q + dq)[0] - ik.forward(q - dq)[0]) / (2 * h)
        assert np.allclose(J[:3, i], numeric, atol=1e-7)


def test_unreachable_point_gives_the_closest_posture_and_reports_the_error():
    ik = HumanArmIK()
    q = READY_POSE_RAD.copy()
    for _ in range(100):
        res = ik.solve(q, np.array([2.0, 0.0, 0.0]))
        q = res.q7_rad
    reach_m = 0.30 + 0.26 + 0.08
    assert res.pos_err_m >= 2.0 - reach_m - 1e-9  # nothing reaches past arm's length
    assert res.pos_err_m == pytest.approx(np.linalg.norm(ik.forward(q)[0] - [2.0, 0, 0]))
    assert np.all(q >= ik.lower_rad) and np.all(q <= ik.upper_rad)


def test_imu_drift_grows_with_time_and_noise_stays_small():
    w = SimWearables(WearableParams(seed=3, imu_noise_deg=0.0, imu_drift_deg_per_min=2.0))
    q7 = np.zeros(7)
    calib = ImuCalibration.from_calibration_pose(w.imu_quats(q7, 0.0))
    shape = ArmShape()
    p_start = hand_position_m(calib.link_quats(w.imu_quats(READY_POSE_RAD, 0.0)), shape)
    p_later = hand_position_m(calib.link_quats(w.imu_quats(READY_POSE_RAD, 120.0)), shape)
    assert 0.001 < np.linalg.norm(p_later - p_start) < 0.05  # slow: mm to cm over minutes
    noisy = SimWearables(WearableParams(seed=3, imu_drift_deg_per_min=0.0))
    calib = ImuCalibration.from_calibration_pose(noisy.imu_quats(q7, 0.0))
    spread = np.std([hand_position_m(calib.link_quats(noisy.imu_quats(q7, 0.0)), shape)
                     for _ in range(50)], axis=0)
    assert np.all(spread < 0.005) and np.all(spread > 0.0)


class FakeLoop:
    """Mappers + robot in one object: eq 5–7 with the true mapping, a lagging robot hand."""

    def __init__(self, rho=(1.0, 1.0, 1.0), yaw_deg=0.0):
        self.R = quat_to_matrix(
            quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.radians(yaw_deg)))
        self.M = np.diag(rho) @ self.R
        self.robot_hand = np.array([0.6, 0.0, 0.43])  # the simulated robot's home
        # like the simulated robot's home: fingers forward and down, palm facing back-down
        c, s_ = np.cos(0.93), np.sin(0.93)
        self.hand_rot = np.array([[c, 0, s_], [0, 1.0, 0], [-s_, 0, c]])
        self.imu_calib = None
        self.glove_flat = self.glove_fist = None
        self.engaged = False
        self.shape = ArmShape()
        self.target = self.robot_hand.copy()
        self.events = []

    def obs(self, t_s, felt):
        return Observation(t_s=t_s, robot_mode="running", hand_pos_m=self.robot_hand.copy(),
                           hand_rot=self.hand_rot, objects={"bottle": np.r_[BOTTLE, 1, 0, 0, 0]},
                           felt_force_n=felt)

    def step(self, out):
        for ev in out.events:
            self.events.append(ev)
            if ev.action == "calibrate" and ev.args["what"] == "imu":
                self.imu_calib = ImuCalibration.from_calibration_pose(out.imu_quats)
            elif ev.action == "calibrate" and ev.args.get("pose") == "flat":
                self.glove_flat = out.glove_fibres
            elif ev.action == "calibrate" and ev.args.get("pose") == "fist":
                self.glove_fist = out.glove_fibres
            elif ev.action == "clutch" and not ev.args["engage"]:
                self.engaged = False  # the robot holds where it is
            elif ev.action == "clutch":  # engage: re-index eq 7 to the poses now
                links = self.imu_calib.link_quats(out.imu_quats)
                self.engaged_at = hand_position_m(links, self.shape)
                self.palm0 = quat_to_matrix(links[2])
                self.start = self.robot_hand.copy()
                self.rot0 = self.hand_rot.copy()
                self.engaged = True
        if self.engaged:
            links = self.imu_calib.link_quats(out.imu_quats)
            p_h = hand_position_m(links, self.shape)
            self.target = self.start + self.M @ (p_h - self.engaged_at)
            turn = quat_to_matrix(links[2]) @ self.palm0.T  # relative orientation mapping
            self.hand_rot = self.R @ turn @ self.R.T @ self.rot0
        self.robot_hand += (self.target - self.robot_hand) * min(1.0, DT / 0.05)


def run(op, loop, duration_s, felt_fn=None):
    felt = np.zeros(5)
    phases = []
    for k in range(int(duration_s / DT)):
        out = op.tick(loop.obs(k * DT, felt))
        loop.step(out)
        for ev in out.events:  # the fake mappers did what was asked
            op.acknowledge(ev, True)
        if felt_fn is not None:
            felt = felt_fn(op)
        if not phases or phases[-1] != out.phase:
            phases.append(out.phase)
        if op.finished:
            break
    return phases


@pytest.fixture(scope="module")
def grasp_run():
    """grasp_bottle through a mapping the operator gets wrong (ρ, 8° of yaw), with force
    feedback: the fake fingertips feel contact once the closure passes 40 %."""
    params = OperatorParams(beliefs=OperatorBeliefs(rho=(1.0, 1.0, 1.0)), force_feedback=True,
                            force_threshold_n=1.0, grasp_squeeze=0.1)
    op = SimOperator(build_task("grasp_bottle", params, default_hand(), hold_s=1.0), params)
    loop = FakeLoop(rho=(1.3, 1.2, 0.85), yaw_deg=8.0)

    def felt(op_):
        step = op_.steps[op_.index]
        closure = getattr(step, "closure", 0.0) if step.name == "grasp" else 0.0
        return np.full(5, max(0.0, (closure - 0.4) * 10.0))  # every digit touches together

    phases = run(op, loop, 80.0, felt)
    return op, loop, phases


def test_operator_grasps_and_lifts_through_a_mapping_it_only_roughly_knows(grasp_run):
    op, loop, phases = grasp_run
    assert op.phase == "done", phases
    actions = [e.action for e in loop.events]
    assert actions[:4] == ["calibrate"] * 3 + ["clutch"]
    # re-clutching (release, move back, engage) is the only other action, in pairs
    assert set(actions[4:]) <= {"clutch"} and len(actions[4:]) % 2 == 0
    assert len(actions[4:]) // 2 == op.result.get("reclutches", 0)
    # the robot hand ended up above the grasp point (a little over the bottle's middle) by
    # the lift height
    grasp_z = BOTTLE[2] + OBJECTS["bottle"].grasp_height_m
    assert loop.robot_hand[2] - grasp_z == pytest.approx(0.12, abs=0.02)
    # the hand turned to a side grasp: forearm along the reach (fingers pointing away from
    # the robot), palm facing the bottle from its right, thumb up
    phi = np.arctan2(BOTTLE[1], BOTTLE[0])
    assert loop.hand_rot[:, 0] @ np.array([np.cos(phi), np.sin(phi), 0.0]) > 0.8
    assert -loop.hand_rot[:, 2] @ np.array([-np.sin(phi), np.cos(phi), 0.0]) > 0.8
    assert loop.hand_rot[2, 1] > 0.8


def test_force_feedback_stops_the_closure_at_the_threshold(grasp_run):
    op, _, _ = grasp_run
    assert op.result["contact_closure"] == pytest.approx(0.5, abs=0.05)
    grasp = next(s for s in op.steps if s.name == "grasp")
    assert grasp.closure < 0.65  # stopped well short of the full (over-tight) grasp pose


def test_glove_calibration_poses_give_a_usable_calibration():
    params = OperatorParams(force_feedback=False)
    hand = default_hand()
    op = SimOperator(build_task("grasp_bottle", params, hand), params)
    loop = FakeLoop()
    run(op, loop, 5.0)
    cal = calibrate_two_pose(loop.glove_flat, loop.glove_fist)
    fist = hand.pose("fist")
    est = cal.q20(op.wearables.glove_fibres(fist))
    # fibre nonlinearity is the calibration error: small, not zero
    err = np.abs(est - hand.clamp(fist))
    assert err.max() < 0.15 and err.max() > 1e-4


def test_operator_reports_the_step_that_timed_out():
    params = OperatorParams(force_feedback=False, robot_wait_s=2.0)
    op = SimOperator(build_task("grasp_bottle", params, default_hand()), params)
    t = 0.0
    for _ in range(int(12 / DT)):  # the robot never gets armed
        out = op.tick(Observation(t_s=t, robot_mode="hold"))
        for ev in out.events:
            op.acknowledge(ev, ev.action == "calibrate")  # re-arming is refused
        t += DT
    assert op.phase == "failed:wait_robot"


def test_calibration_pose_is_held_until_the_mapper_confirms_and_asked_again():
    params = OperatorParams(calibration_hold_s=1.0)
    op = SimOperator(build_task("grasp_bottle", params, default_hand()), params)
    asked = []
    t = 0.0
    for _ in range(int(6.0 / DT)):
        out = op.tick(Observation(t_s=t))
        for ev in out.events:
            asked.append(t)
            op.acknowledge(ev, len(asked) >= 3)  # the arm mapper is not up for the first two
        t += DT
        if op.phase != "imu_calibration":
            break
    assert len(asked) == 3
    assert asked[1] - asked[0] == pytest.approx(2.0, abs=0.05)  # asked again after 2 s
    assert op.phase == "glove_fist" and t == pytest.approx(asked[2], abs=0.05)


def test_pinch_objects_are_picked_from_above_and_power_objects_wrapped():
    """grasp_flashlight and the blocks go the Fig. 6 precision route (open with the thumb
    opposed, pre-grasp above, reach, pinch); from the side their palm-centre targets were out
    of reach. The power objects keep the preshape-and-wrap route."""
    params, hand = OperatorParams(), default_hand()
    top = ["open", "approach", "reach", "pinch", "settle_grip", "lift"]
    for name in ("grasp_flashlight", "grasp_red_block", "grasp_green_block"):
        steps = [s.name for s in build_task(name, params, hand)]
        assert steps[steps.index("open"):steps.index("lift") + 1] == top, (name, steps)
    stack = [s.name for s in build_task("stack_blocks", params, hand)]
    assert [f"red_block:{n}" for n in top] == stack[stack.index("red_block:open"):][:6]
    for name in ("grasp_bottle", "grasp_wine_glass"):
        steps = [s.name for s in build_task(name, params, hand)]
        assert "pinch" not in steps and {"preshape", "grasp", "feel_grip"} <= set(steps), steps


def test_every_named_task_builds():
    params = OperatorParams()
    for name in TASK_NAMES:
        assert len(build_task(name, params, default_hand())) > 6
    with pytest.raises(KeyError, match="grasp_bottle"):
        build_task("juggle", params, default_hand())


def test_side_power_grasp_lays_the_thumb_along_and_stays_clear_of_the_pinch_projection():
    hand = default_hand()
    grasp = power_grasp_pose(hand, OBJECTS["bottle"].diameter_m)
    assert np.allclose(grasp[:4], THUMB_ALONGSIDE_RAD)  # not opposed onto the bottle's top
    flex = [5, 9, 13, 17]  # mcp flexion of index … little: the fingers wrap
    assert np.all(grasp[flex] > 0.5)
    # anywhere on the closing motion the thumb tip stays farther from every fingertip than
    # the hybrid mapper's S1 pinch threshold, so no pinch is projected across the bottle
    enter_m = load_mapping("casia").weights.s1.enter_m
    q_open = hand.pose("open")
    for s in np.linspace(0.0, 1.0, 11):
        kp = hand.keypoints_m(q_open + s * (grasp - q_open))
        thumb = kp[TIP_KEYPOINTS["thumb"]]
        for finger in ("index", "middle", "ring", "little"):
            assert np.linalg.norm(kp[TIP_KEYPOINTS[finger]] - thumb) > enter_m + 0.02


def test_feel_grip_waits_for_three_fingers_pressing_then_goes_on_by_timeout():
    from common.sim.operator_tasks import FeelGrip

    op = SimOperator(build_task("grasp_bottle", OperatorParams(), default_hand()),
                     OperatorParams(), hand=default_hand())
    press = 2.0 * op.params.force_threshold_n

    def run(felt: np.ndarray, until_s: float) -> float | None:
        step = FeelGrip("feel_grip", timeout_s=3.0, settle_s=0.3)
        step.start(op, Observation(t_s=0.0))
        for t in np.arange(DT, until_s, DT):
            if step.update(op, Observation(t_s=float(t), felt_force_n=felt), DT):
                return float(t)
        return None

    # two fingers and the thumb are not enough: only the timeout ends the step
    assert run(np.array([press, press, press, 0.0, 0.0]), 2.9) is None
    assert run(np.array([press, press, press, 0.0, 0.0]), 3.2) == pytest.approx(3.0, abs=0.02)
    # three fingers (the thumb lies alongside, unfelt) pressing for settle_s
    assert run(np.array([0.0, press, press, press, 0.0]), 3.2) == pytest.approx(0.31, abs=0.02)


@pytest.mark.parametrize(("mode", "reason", "actions"), [
    ("hold", "arm: target late", ["arm"]),
    ("estop", "watchdog: no arm command for 0.5 s", ["reset", "arm"]),
    ("estop", "control/estop: pressed", []),
])
def test_operator_rearms_a_stalled_robot_but_not_a_pressed_estop(mode, reason, actions):
    op = SimOperator(build_task("grasp_bottle", OperatorParams(), default_hand()),
                     OperatorParams(), hand=default_hand())
    for t in np.arange(0.0, 0.5, DT):  # stopped for 0.5 s: past the operator's 0.3 s
        op._watch_robot(Observation(t_s=float(t), robot_mode=mode, robot_reason=reason))
    assert [ev.action for ev in op.events] == actions


def test_sim_capture_device_moves_the_operator_at_its_motion_rate_and_resamples_between():
    from services.capture.devices import SimOperatorConfig, SimOperatorDevice

    dev = SimOperatorDevice(SimOperatorConfig(motion_rate_hz=50.0))
    ticks = []
    tick = dev.operator.tick
    dev.operator.tick = lambda obs: ticks.append(obs.t_s) or tick(obs)
    readings = [dev.read(100.0 + k * DT) for k in range(20)]  # a 100 Hz capture for 0.2 s
    assert ticks == pytest.approx(np.arange(0.0, 0.2, 0.02))  # every other read moves it
    # the reads in between are fresh device samples (new glove noise), not copies
    assert not np.array_equal(readings[0].glove_fibres, readings[1].glove_fibres)


def test_top_pinch_targets_use_the_palm_centre_where_the_robot_model_has_it():
    """The operator aims the observed palm_center site; the pinch point is in the wrist (palm
    body) frame, so the offset between the two must be the model's."""
    from common.models.scene import load_scene_mujoco
    from common.sim.operator_tasks import PALM_CENTER_IN_WRIST_M

    model = load_scene_mujoco({})
    site = model.site("palm_center")
    assert model.body(int(site.bodyid[0])).name == "palm"
    np.testing.assert_allclose(site.pos, PALM_CENTER_IN_WRIST_M, atol=1e-9)
    np.testing.assert_allclose(site.quat, [1.0, 0.0, 0.0, 0.0], atol=1e-9)


def test_every_rigid_object_of_fig10_has_a_script_that_builds_and_lifts():
    """Fig. 10's rigid rate is over the ten objects: each needs an operator task the loop
    benchmark finds (``benchmarks.experiments.loop.rigid_tasks``) that builds and ends by
    lifting and holding."""
    from benchmarks.experiments.loop import rigid_tasks
    from common.models.scene import RIGID_OBJECTS

    params, hand = OperatorParams(), default_hand()
    tasks = rigid_tasks()
    assert sorted(tasks) == sorted(RIGID_OBJECTS)
    for name in RIGID_OBJECTS:
        assert tasks[name] in TASK_NAMES, (name, tasks[name])
        steps = [s.name for s in build_task(tasks[name], params, hand)]
        assert steps[-2:] == ["lift", "hold"], (name, steps)


def test_each_rigid_object_is_grasped_the_way_its_grasp_spec_says():
    """The route of a ``grasp_<object>`` script is its ``GRASP_SPECS`` entry's approach:
    top -> open with the thumb opposed, above, reach, pinch to the spec's human pose; side ->
    preshape, wrap, feel the grip. The spec must be of that object."""
    from common.human.preshape import open_thumb_opposed
    from common.models.scene import RIGID_OBJECTS
    from common.sim.grasp_specs import GRASP_SPECS
    from common.sim.operator_tasks import CloseHand, ShapeHand, grasp_spec_name

    params, hand = OperatorParams(), default_hand()
    top = ["open", "approach", "reach", "pinch", "settle_grip", "lift", "hold"]
    for name in RIGID_OBJECTS:
        spec = GRASP_SPECS[grasp_spec_name(name)]
        assert spec.obj == name, (name, spec)
        steps = build_task(f"grasp_{name}", params, hand, calibrate=False)
        names = [s.name for s in steps]
        if spec.approach == "top":
            assert names == top, (name, names)
            pinch = hand.pose(spec.human_pose)
            by_name = {s.name: s for s in steps}
            assert isinstance(by_name["pinch"], CloseHand)
            np.testing.assert_allclose(by_name["pinch"].q20_goal, pinch)
            opened = by_name["open"]
            assert isinstance(opened, ShapeHand)
            np.testing.assert_allclose(opened.q20_goal, open_thumb_opposed(hand, pinch))
        else:
            assert spec.approach == "side" and {"preshape", "grasp", "feel_grip"} <= set(names)
            assert "pinch" not in names, (name, names)


def test_the_reach_to_pinch_pose_is_the_open_hand_with_the_grasps_thumb_opposition():
    from common.human.preshape import open_thumb_opposed

    hand = default_hand()
    pinch, q_open = hand.pose("pinch_index"), hand.pose("open")
    q = open_thumb_opposed(hand, pinch)
    assert q[0] == pinch[0] and q[0] != q_open[0]
    np.testing.assert_array_equal(q[1:], q_open[1:])


def test_the_pinch_reach_aims_with_the_robot_palm_as_the_operator_sees_it():
    """The pinch point is ~20 cm from the palm centre: the loop left the palm 10-14° off the
    wanted frame and the fingers closed 3-5 cm beside the object. The reach therefore aims
    with the palm frame seen now (and keeps re-aiming); the approach above does not need to."""
    from common.rotations import quat_from_axis_angle, quat_to_matrix

    params, hand = OperatorParams(), default_hand()
    steps = {s.name: s for s in build_task("grasp_red_block", params, hand, calibrate=False)}
    op = SimOperator(list(steps.values()), params, hand=hand)
    block = np.array([0.55, 0.0, 0.03, 1.0, 0.0, 0.0, 0.0])
    table = np.array([0.33, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])

    def aims(step_name: str, turn_rad: float) -> np.ndarray:
        step = build_task("grasp_red_block", params, hand, calibrate=False)
        reach = {s.name: s for s in step}[step_name]
        wanted = steps["approach"].orient(op, Observation(t_s=0.0, objects={"red_block": block}))
        seen = quat_to_matrix(quat_from_axis_angle(np.array([0.0, 1.0, 0.0]),
                                                   np.array(turn_rad))) @ wanted
        obs = Observation(t_s=0.0, objects={"red_block": block, "table": table},
                          hand_pos_m=np.array([0.5, 0.0, 0.2]), hand_rot=seen)
        return np.asarray(reach.target(op, obs))

    assert steps["reach"].track
    moved = np.linalg.norm(aims("reach", np.radians(10.0)) - aims("reach", 0.0))
    assert 0.02 < moved < 0.05
    assert np.linalg.norm(aims("approach", np.radians(10.0)) - aims("approach", 0.0)) < 1e-9


def test_the_pinch_point_is_the_specs_point_of_the_object_turning_with_it():
    """The reach aims at the spec's grasp point: ``grasp_offset_m`` in the object's own
    horizontal frame (it turns with the object) at ``grasp_height_m`` above the table (not
    above the object's origin). The hammer is pinched 14 cm along and 3.5 cm beside it."""
    from common.rotations import quat_from_axis_angle
    from common.sim.grasp_specs import GRASP_SPECS

    params, hand = OperatorParams(), default_hand()
    steps = build_task("grasp_hammer", params, hand, calibrate=False)
    reach = {s.name: s for s in steps}["reach"]
    op = SimOperator(steps, params, hand=hand)
    offset = np.array([*GRASP_SPECS["hammer"].grasp_offset_m, 0.0])
    assert np.linalg.norm(offset) > 0.1

    def aim(yaw_rad: float, table_z_m: float = 0.0, object_z_m: float = 0.02) -> np.ndarray:
        hammer = np.r_[0.55, 0.05, object_z_m,
                       quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array(yaw_rad))]
        table = np.r_[0.33, 0.0, table_z_m, 1.0, 0.0, 0.0, 0.0]
        obs = Observation(t_s=0.0, objects={"hammer": hammer, "table": table},
                          hand_pos_m=np.array([0.5, 0.0, 0.2]), hand_rot=np.eye(3))
        return np.asarray(reach.target(op, obs))

    yaw = 0.7
    turn = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0],
                     [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(aim(yaw) - aim(0.0), (turn - np.eye(3)) @ offset, atol=1e-9)
    np.testing.assert_allclose(aim(0.0, table_z_m=0.01) - aim(0.0), [0.0, 0.0, 0.01], atol=1e-9)
    np.testing.assert_allclose(aim(0.0, object_z_m=0.03), aim(0.0), atol=1e-9)
