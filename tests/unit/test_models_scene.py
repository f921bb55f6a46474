"""Task scene: objects present on demand, in reach, graspable masses, poses reported."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np
import pytest

from common import models
from common.models import scene


def _body_subtree_mass(m: mujoco.MjModel, name: str) -> float:
    return float(m.body_subtreemass[m.body(name).id])


def test_only_the_requested_objects_are_present():
    m = scene.load_scene_mujoco(["bottle"])
    assert scene.scene_object_names(m) == ["bottle"]
    assert m.joint("bottle_free").type == mujoco.mjtJoint.mjJNT_FREE
    assert scene.scene_object_names(scene.load_scene_mujoco(())) == []
    assert scene.scene_object_names(scene.load_scene_mujoco()) == list(scene.ALL_OBJECTS)
    with pytest.raises(KeyError, match="objects are"):
        scene.load_scene_mujoco(["unicorn"])


def test_robot_joints_keep_their_addresses_in_the_scene():
    bare = models.load_robot_mujoco()
    m = scene.load_scene_mujoco()
    np.testing.assert_array_equal(models.mj_qpos_index(m), models.mj_qpos_index(bare))
    np.testing.assert_array_equal(models.mj_dof_index(m), models.mj_dof_index(bare))
    assert m.nu == bare.nu


def test_objects_rest_on_the_table_in_reach_and_are_light():
    m = scene.load_scene_mujoco()
    d = mujoco.MjData(m)
    for _ in range(int(1.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos))
    poses = scene.ObjectPoses(m).read(d)
    assert sorted(poses) == sorted(scene.ALL_OBJECTS)
    shoulder = np.array([0.0, 0.0, 0.36])  # iiwa A2 axis
    for name, (p, q) in poses.items():
        assert 0.0 <= p[2] < 0.2, name  # on the table, not fallen off or through it
        assert np.linalg.norm(p - shoulder) < 0.85, name  # within the arm's reach
        assert math.hypot(p[0], p[1]) > 0.3, name  # clear of the arm's base
        assert abs(np.linalg.norm(q) - 1.0) < 1e-9
        mass = _body_subtree_mass(m, name) if name not in scene.DEFORMABLE_OBJECTS else None
        if mass is not None:
            assert 0.05 <= mass <= 0.3, (name, mass)
    # nothing moved much after settling (no object launched by an initial overlap)
    for name, (x, y, _) in zip(scene.ALL_OBJECTS, scene.PLACEMENT_SLOTS_M, strict=False):
        assert np.linalg.norm(poses[name][0][:2] - (x, y)) < 0.03, name


def test_objects_do_not_overlap_each_other_at_start():
    m = scene.load_scene_mujoco()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    table = {m.geom("table_top").id, m.geom("floor").id}
    # (flex contacts carry geom -1; the flex objects stand alone on their slots)
    touching = [(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[:d.ncon]
                if min(c.geom1, c.geom2) >= 0 and c.geom1 not in table and c.geom2 not in table]
    assert touching == []


def test_deformable_objects_deform_under_load_and_report_their_centroid():
    m = scene.load_scene_mujoco({"box": (0.6, 0.0, 0.0)})
    d = mujoco.MjData(m)
    reader = scene.ObjectPoses(m)
    mujoco.mj_forward(m, d)
    p0, _ = reader.read(d)["box"]
    np.testing.assert_allclose(p0[:2], [0.6, 0.0], atol=1e-6)
    for _ in range(300):
        mujoco.mj_step(m, d)
    fid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_FLEX, "box_flex")
    a, n = m.flex_vertadr[fid], m.flex_vertnum[fid]
    height_rest = np.ptp(d.flexvert_xpos[a:a + n, 2])
    # press the top down with a force on the node bodies above the centre
    top = [b for b in range(m.nbody) if m.body(b).name.startswith("box_flex_")
           and d.xpos[b, 2] > p0[2]]
    assert top
    for b in top:
        d.xfrc_applied[b, 2] = -10.0
    for _ in range(300):
        mujoco.mj_step(m, d)
    height_loaded = np.ptp(d.flexvert_xpos[a:a + n, 2])
    assert height_loaded < 0.97 * height_rest
    p, q = reader.read(d)["box"]
    np.testing.assert_allclose(p[:2], [0.6, 0.0], atol=0.01)


def test_single_object_scene_is_cheap_to_step():
    m = scene.load_scene_mujoco(["bottle"])
    d = mujoco.MjData(m)
    n = 500
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    per_step_ms = (time.perf_counter() - t0) / n * 1e3
    assert per_step_ms < 1.0  # ~0.13 ms measured on the 2-core machine


def test_placement_slots_are_apart_and_in_front():
    slots = np.array([s[:2] for s in scene.PLACEMENT_SLOTS_M])
    assert len(slots) >= len(scene.ALL_OBJECTS)
    assert np.all(slots[:, 0] > 0.1)
    dists = np.linalg.norm(slots[:, None] - slots[None], axis=-1) + np.eye(len(slots))
    assert dists.min() > 0.13
