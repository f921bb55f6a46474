"""Task success criteria from scene poses: lift ≥ 5 cm for ≥ 5 s, unbroken."""

import numpy as np
import pytest

from common.messages import SceneState
from common.sim.tasks import TABLE_NAME, criterion_for

TABLE_Z = 0.75


def scene(t_s: float, **objects: tuple[float, float, float]) -> SceneState:
    names = [TABLE_NAME, *objects]
    poses = [[0.6, 0.0, TABLE_Z, 1, 0, 0, 0]]
    poses += [[*xyz, 1, 0, 0, 0] for xyz in objects.values()]
    return SceneState(names=names, poses=np.array(poses, dtype=float).ravel(),
                      t_ns=int(t_s * 1e9))


def feed(crit, heights, dt=0.1, x=0.6):
    for i, z in enumerate(heights):
        crit.update(scene(i * dt, bottle=(x, 0.0, z)))
    return crit.result()


def test_lift_held_five_seconds_succeeds():
    rest = TABLE_Z + 0.1
    res = feed(criterion_for("grasp_bottle"), [rest] * 5 + [rest + 0.08] * 52)
    assert res.success
    assert res.lift_height_m == pytest.approx(0.08)
    assert res.hold_s == pytest.approx(5.1)
    assert res.table_clearance_m == pytest.approx(0.18)


def test_too_short_or_too_low_fails():
    rest = TABLE_Z + 0.1
    assert not feed(criterion_for("grasp_bottle"), [rest] + [rest + 0.08] * 45).success
    assert not feed(criterion_for("grasp_bottle"), [rest] + [rest + 0.045] * 80).success


def test_a_drop_restarts_the_hold_clock():
    rest = TABLE_Z + 0.1
    heights = [rest] + [rest + 0.06] * 30 + [rest] + [rest + 0.06] * 30
    res = feed(criterion_for("grasp_bottle"), heights)
    assert not res.success
    assert res.hold_s == pytest.approx(2.9)


def test_missing_object_names_the_config_fix():
    crit = criterion_for("pinch_phone")
    with pytest.raises(KeyError, match="objects"):
        crit.update(scene(0.0, bottle=(0.6, 0.0, 0.8)))


def test_stack_needs_the_block_over_the_support():
    crit = criterion_for("stack_blocks")
    crit.update(scene(0.0, red_block=(0.5, 0.1, 0.775), green_block=(0.6, 0.0, 0.775)))
    for i in range(1, 30):  # held in the air beside the stack: no success
        crit.update(scene(i * 0.1, red_block=(0.5, 0.1, 0.83), green_block=(0.6, 0.0, 0.775)))
    assert not crit.result().success
    for i in range(30, 60):  # resting on top of green_block
        crit.update(scene(i * 0.1, red_block=(0.6, 0.005, 0.83), green_block=(0.6, 0.0, 0.775)))
    assert crit.result().success


def test_unknown_task_lists_the_tasks():
    with pytest.raises(KeyError, match="grasp_bottle"):
        criterion_for("juggle")


def test_grasp_of_any_object_is_its_lift_and_hold():
    crit = criterion_for("grasp_wine_glass")
    assert crit.spec.objects == ("wine_glass",) and crit.spec.target == "wine_glass"
    with pytest.raises(KeyError, match="grasp_<object>"):
        criterion_for("grasp_")
