"""`teleop models ...`: inspect and picture the robot models.

    teleop models check [--json]     joints, limits, actuators; FK agreement Pinocchio/MuJoCo
    teleop models render --out DIR   PNG pictures (MuJoCo offscreen on the CPU)
    teleop models generate           rewrite the model files in common/models/assets/

Until the `teleop` CLI dispatches here: `python -m common.models.cli check --json`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="teleop models", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("check", help="print joints, limits, actuators, FK agreement")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument("--configs", type=int, default=200, help="random configurations for FK")
    r = sub.add_parser("render", help="write PNG pictures of the hand and the robot scene")
    r.add_argument("--out", required=True, help="output directory")
    sub.add_parser("generate", help="regenerate the MJCF/URDF files from the generators")
    return p


def _check(as_json: bool, n_configs: int) -> int:
    from common.models import robot
    from common.models.check import fk_agreement, model_summary

    fk = fk_agreement(n_configs)
    if as_json:
        print(json.dumps({
            "hand_joints": len(robot.HAND_JOINT_NAMES),
            "hand_actuators": len(robot.HAND_ACTUATOR_NAMES),
            "arm_joints": len(robot.ARM_JOINT_NAMES),
            "fk_max_err_m": fk.pos_err_m,
            "fk_max_rot_err": fk.rot_err,
            "fk_configs": fk.n_configs,
            "dip_pip_coupling": robot.DIP_PIP_COUPLING,
            "assets_current": robot.assets_are_current(),
        }))
        return 0
    s = model_summary()
    print(f"robot model file: {robot.ROBOT_MJCF} (hand alone: {robot.HAND_MJCF.name})")
    groups = (("arm: KUKA LBR iiwa 14 R820", set(robot.ARM_JOINT_NAMES)),
              ("hand: CASIA-like right hand", set(robot.HAND_JOINT_NAMES)))
    actuators = {a["joint"]: a for a in s["actuators"]}
    for title, members in groups:
        joints = [j for j in s["joints"] if j["name"] in members]
        n_act = sum(1 for j in joints if j["name"] in actuators)
        print(f"{title}: {len(joints)} joints, {n_act} position actuators")
        for j in joints:
            a = actuators.get(j["name"])
            servo = (f"kp {a['kp']:<7g} kv {a['kv']:<5g} |tau| <= {a['force_limit']:g} N m"
                     if a else "coupled: " + next(
                         f"{c['ratio']} * {c['leader']}" for f, c in s["couplings"].items()
                         if f == j["name"]))
            print(f"  {j['name']:<16} [{j['lower_rad']:+.3f}, {j['upper_rad']:+.3f}] rad"
                  f"  {j['max_vel_rad_s']:.2f} rad/s  {servo}")
    print(f"sites: {', '.join(s['sites'])}")
    print(f"mass: arm {s['mass_kg']['arm']:.1f} kg, hand {s['mass_kg']['hand']:.2f} kg")
    print(f"FK Pinocchio vs MuJoCo over {fk.n_configs} configs: max position error "
          f"{fk.pos_err_m:.2e} m, max rotation entry error {fk.rot_err:.2e}")
    if not robot.assets_are_current():
        print("WARNING: model files are stale; run `teleop models generate`")
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    if args.cmd == "check":
        return _check(args.json, args.configs)
    if args.cmd == "render":
        os.environ.setdefault("MUJOCO_GL", "egl")
        from common.models.render import render_all

        for path in render_all(args.out):
            print(path)
        return 0
    from common.models.robot import generate_assets

    for path in generate_assets():
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
