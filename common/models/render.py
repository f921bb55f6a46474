"""CPU pictures of the models with MuJoCo's offscreen renderer (shadows off).

Set `MUJOCO_GL=egl` (or `osmesa`, Debian `libosmesa6`) before MuJoCo creates a GL context;
`render_all` does so itself when the variable is unset.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from common.models.poses import HAND_POSE_NAMES, hand_pose
from common.models.robot import HAND_JOINT_NAMES, mj_qpos_index
from common.models.scene import _add_environment

IMAGE_W, IMAGE_H = 640, 480


def _renderer(model, width: int, height: int):
    import mujoco

    try:
        r = mujoco.Renderer(model, height, width)
    except mujoco.FatalError as e:  # no GL platform picked when mujoco was first imported
        raise RuntimeError(
            "MuJoCo could not create an offscreen GL context; start Python with MUJOCO_GL=egl "
            "(or MUJOCO_GL=osmesa with Debian's libosmesa6) in the environment") from e
    r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    return r


def _save_png(img: np.ndarray, path: Path) -> Path:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(img).save(path, optimize=True)
    return path


def hand_pose_images(width: int = IMAGE_W // 2, height: int = IMAGE_H // 2,
                     poses: tuple[str, ...] = HAND_POSE_NAMES, camera: str = "three_quarter"
                     ) -> dict[str, np.ndarray]:
    """RGB images (H, W, 3) of the upright hand alone in each named pose; `camera` is
    "three_quarter" or "palm_view"."""
    import mujoco

    from common.models.scene import load_scene_mujoco

    model = load_scene_mujoco(robot="hand")
    data = mujoco.MjData(model)
    qi = mj_qpos_index(model, HAND_JOINT_NAMES)
    out = {}
    with _renderer(model, width, height) as r:
        for name in poses:
            data.qpos[:] = 0.0
            data.qpos[qi] = hand_pose(name)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)  # cameras are placed here, not in mj_kinematics
            r.update_scene(data, camera)
            out[name] = r.render().copy()
    return out


def robot_scene_image(width: int = IMAGE_W, height: int = IMAGE_H, objects=None,
                      arm_q_rad=(0.0, 0.264, 0.0, -1.538, 0.0, 1.332, 3.0),
                      camera: str = "overview", hand_pose_name: str = "open") -> np.ndarray:
    """RGB image of the arm + hand at the table with `objects` (None: all). The default arm
    pose holds the palm centre 0.42 m above the table in front of the bottle, fingers down."""
    import mujoco

    from common.models.robot import ARM_JOINT_NAMES
    from common.models.scene import load_scene_mujoco

    model = load_scene_mujoco(objects)
    data = mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    data.qpos[mj_qpos_index(model, ARM_JOINT_NAMES)] = arm_q_rad
    data.qpos[mj_qpos_index(model, HAND_JOINT_NAMES)] = hand_pose(hand_pose_name)
    mujoco.mj_forward(model, data)
    with _renderer(model, width, height) as r:
        r.update_scene(data, camera)
        return r.render().copy()


def power_grasp_image(width: int = IMAGE_W, height: int = IMAGE_H) -> np.ndarray:
    """RGB image of the hand (palm down) holding a 0.06 m, 0.25 kg bar in a simulated power
    grasp after the bar's support has dropped away (what test_models checks)."""
    import mujoco

    from common.models.robot import HAND_ACTUATOR_NAMES, HAND_MJCF, mj_actuator_index

    r, x = 0.03, 0.16
    z = -0.021 - 0.003 - r
    doc = ET.fromstring(HAND_MJCF.read_text())
    world = _add_environment(doc, table=False)
    world.append(ET.fromstring(
        f'<body name="pedestal" mocap="true" pos="{x} 0 {z - r - 0.01}">'
        '<geom type="box" size="0.008 0.03 0.01" rgba="0.55 0.45 0.35 1"/></body>'))
    world.append(ET.fromstring(
        f'<body name="bar" pos="{x} 0 {z}"><freejoint/><geom type="cylinder" '
        f'size="{r} 0.09" quat="0.7071068 0.7071068 0 0" mass="0.25" condim="4" '
        'rgba="0.2 0.5 0.85 1"/></body>'))
    xml = ET.tostring(doc, encoding="unicode")
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    act = mj_actuator_index(model, HAND_ACTUATOR_NAMES)
    q = hand_pose("power")
    target = np.array([q[HAND_JOINT_NAMES.index(n)] for n in HAND_ACTUATOR_NAMES])
    n = int(1.0 / model.opt.timestep)
    for k in range(3 * n):
        if k < n:
            data.ctrl[act] = target * min(1.0, 2.0 * k / n)
        elif k < 2 * n:
            data.mocap_pos[0, 2] -= 0.1 / n
        mujoco.mj_step(model, data)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = (0.12, 0.0, -0.04)
    cam.distance, cam.azimuth, cam.elevation = 0.45, -60.0, 15.0
    with _renderer(model, width, height) as rend:
        rend.update_scene(data, cam)
        return rend.render().copy()


def grid(images: list[np.ndarray], cols: int) -> np.ndarray:
    """Tile equally sized images row by row."""
    h, w, _ = images[0].shape
    rows = (len(images) + cols - 1) // cols
    canvas = np.full((rows * h, cols * w, 3), 255, dtype=np.uint8)
    for k, img in enumerate(images):
        r, c = divmod(k, cols)
        canvas[r * h:(r + 1) * h, c * w:(c + 1) * w] = img
    return canvas


def render_all(out_dir: str | Path) -> list[Path]:
    """Write hand_poses.png (3x2 grid, 960x480), hand_open.png, robot_scene.png,
    robot_workspace.png and hand_power_grasp.png (640x480 each) to `out_dir`; returns the
    paths."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    out = Path(out_dir)
    poses = hand_pose_images()
    paths = [_save_png(grid([poses[n] for n in HAND_POSE_NAMES], cols=3),
                       out / "hand_poses.png")]
    big = hand_pose_images(IMAGE_W, IMAGE_H, poses=("open",), camera="palm_view")
    paths.append(_save_png(big["open"], out / "hand_open.png"))
    paths.append(_save_png(robot_scene_image(), out / "robot_scene.png"))
    paths.append(_save_png(robot_scene_image(camera="workspace", hand_pose_name="power"),
                           out / "robot_workspace.png"))
    paths.append(_save_png(power_grasp_image(), out / "hand_power_grasp.png"))
    return paths
