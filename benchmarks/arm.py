"""Arm mapping benchmark: eq 5–8 on a smooth operator arm trajectory, with a DLS IK peer.

A simulated operator (``common.human.arm``) moves the right arm smoothly around a working
posture for ``--frames`` frames at ``--rate-hz``; three IMUs with random mounting offsets
read the link orientations. The arm mapper calibrates, engages, and maps every frame
(eq 5–7 → workspace bound → eq 8 with NLopt SLSQP). The peer solves the *same* targets on
the *same* Pinocchio model with the damped-least-squares closed-loop IK that
Bunny-VisionPro uses (``log6`` error, ``Jlog6``-corrected frame Jacobian,
``dq = Jᵀ(JJᵀ + λI)⁻¹e``, integrate, clamp to the limits at the end), warm-started from
its own previous solution. The peer's defaults are Pinocchio's IK example values
(dt 0.1, λ 1e-12, eps 1e-4, ≤ 100 iterations); ``peer_fullstep_*`` repeats it with dt 1.

    python -m benchmarks.arm --json      # or: teleop bench arm --json

Times are wall clock per solve on a machine others may share: ``load_avg_1m`` is reported,
and ``ik_cpu_p*_ms`` / ``step_cpu_p*_ms`` (this thread's CPU time for the IK solve / a whole
mapper step, eq 5–8) show what they cost without preemption by other processes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence

import numpy as np

from common.human.arm import ArmShape, HumanArm
from common.mapping.arm import ArmIK, ArmMapper, ArmMapperParams, load_slave_arm
from common.rotations import quat_normalize, quat_to_matrix

#: Working posture [rad]: upper arm forward and out, elbow bent, forearm forward.
WORK_POSE_RAD = np.array([0.35, 0.15, 0.0, 1.45, 0.0, 0.0, 0.0])
#: Robot pose at engagement [rad]: palm ≈ 0.65 m ahead, 0.3 m above the shoulder, fingers
#: forward, thumb up (a handshake, like the operator's working posture), joints mid-range.
ROBOT_ENGAGE_Q_RAD = np.array([0.0, 0.1, 0.0, -1.8, 0.0, np.pi / 2 - 1.9, np.pi / 2, 0.0, 0.0])
_AMP_RAD = np.array([0.30, 0.20, 0.30, 0.35, 0.60, 0.35, 0.20])
_FREQ_HZ = np.array([0.11, 0.07, 0.13, 0.17, 0.19, 0.23, 0.29])


def operator_trajectory(frames: int, rate_hz: float) -> np.ndarray:
    """``(frames, 7)`` smooth human arm joint angles [rad] (sums of slow sinusoids)."""
    t = np.arange(frames)[:, None] / rate_hz
    ramp = np.minimum(1.0, t / 2.0)  # start at the working posture, build up in 2 s
    return WORK_POSE_RAD + ramp * _AMP_RAD * np.sin(2 * np.pi * _FREQ_HZ * t)


class DlsPeer:
    """Bunny-VisionPro's closed-loop IK: DLS on the SE(3) log error, clamp at the end."""

    def __init__(self, arm, dt: float = 0.1, damping: float = 1e-12, eps: float = 1e-4,
                 max_iter: int = 100) -> None:  # fmt: skip
        import pinocchio as pin

        self.pin = pin
        self.model = arm.model
        self.data = self.model.createData()
        self.fid = arm.frame_id
        self.lower, self.upper = arm.lower_rad, arm.upper_rad
        self.dt, self.damping, self.eps, self.max_iter = dt, damping, eps, max_iter
        self._eye6 = np.eye(6)

    def solve(self, pos_m: np.ndarray, R: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, int]:
        pin = self.pin
        target = pin.SE3(R, pos_m)
        q = q0.copy()
        it = 0
        for it in range(1, self.max_iter + 1):  # noqa: B007 - the count is reported
            pin.forwardKinematics(self.model, self.data, q)
            M = pin.updateFramePlacement(self.model, self.data, self.fid)
            iMd = M.actInv(target)
            err = pin.log6(iMd).vector
            if np.linalg.norm(err) < self.eps:
                break
            J = pin.computeFrameJacobian(self.model, self.data, q, self.fid)  # LOCAL
            J = -pin.Jlog6(iMd.inverse()) @ J
            v = -J.T @ np.linalg.solve(J @ J.T + self.damping * self._eye6, err)
            q = pin.integrate(self.model, q, v * self.dt)
        return np.clip(q, self.lower, self.upper), it


def _stats(times_s, pos_err_m, rot_err_rad, prefix: str) -> dict:
    t = np.asarray(times_s) * 1e3
    return {
        f"{prefix}ik_p50_ms": float(np.percentile(t, 50)),
        f"{prefix}ik_p99_ms": float(np.percentile(t, 99)),
        f"{prefix}ik_max_ms": float(np.max(t)),
        f"{prefix}pos_err_mm_p99": float(np.percentile(pos_err_m, 99) * 1e3),
        f"{prefix}rot_err_deg_p99": float(np.degrees(np.percentile(rot_err_rad, 99))),
    }


def _run_mapper(params: ArmMapperParams, arm_model, imu: np.ndarray, calib_imu: np.ndarray):
    mapper = ArmMapper(params, ArmIK(arm_model, params.ik_params()))
    mapper.calibrate(calib_imu)
    mapper.step(imu[0])
    mapper.engage(q_robot_rad=ROBOT_ENGAGE_Q_RAD)
    out = {"t": [], "cpu": [], "ik_cpu": [], "pos": [], "rot": [], "targets": [], "status": [],
           "q": []}  # fmt: skip
    q_start = mapper.q_rad.copy()
    for sample in imu:
        c0 = time.thread_time()
        r = mapper.step(sample)
        out["cpu"].append(time.thread_time() - c0)
        out["ik_cpu"].append(mapper.ik.last_cpu_time_s)
        out["t"].append(r.solve_time_s)
        out["pos"].append(r.pos_err_m)
        out["rot"].append(r.rot_err_rad)
        out["targets"].append((r.target_pos_m, quat_to_matrix(r.target_quat)))
        out["status"].append(r.status)
        out["q"].append(r.q_rad)
    return out, q_start, mapper


def _run_peer(peer: DlsPeer, ik: ArmIK, targets, q_start: np.ndarray) -> dict:
    q = q_start.copy()
    times, pos, rot, iters = [], [], [], []
    for p, R in targets:
        t0 = time.perf_counter()
        q, it = peer.solve(p, R, q)
        times.append(time.perf_counter() - t0)
        pe, re = ik.errors(q, p, R)
        pos.append(pe)
        rot.append(re)
        iters.append(it)
    return {"t": times, "pos": pos, "rot": rot, "iters": iters}


def run(argv: Sequence[str] = ()) -> dict:
    """Run the benchmark; returns the figures as a flat dict (see module docstring)."""
    ap = argparse.ArgumentParser(prog="teleop bench arm", description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=1200)
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-variants", action="store_true",
                    help="skip the paper-cost and no-predictor variants")  # fmt: skip
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(list(argv))
    if args.frames < 10:
        ap.error("--frames must be at least 10")

    rng = np.random.default_rng(args.seed)
    shape = ArmShape()
    human = HumanArm(shape)
    mounts = quat_normalize(rng.normal(size=(3, 4)))
    q7 = operator_trajectory(args.frames, args.rate_hz)
    imu = np.stack([human.imu_readings(human.link_quats(q), mounts) for q in q7])
    calib_imu = human.imu_readings(human.link_quats(np.zeros(7)), mounts)

    arm_model = load_slave_arm("palm_center")
    params = ArmMapperParams(arm_shape=shape)
    ours, q_start, mapper = _run_mapper(params, arm_model, imu, calib_imu)
    ik = mapper.ik
    q_traj = np.asarray(ours["q"])
    result: dict = {
        "frames": args.frames,
        "rate_hz": args.rate_hz,
        **_stats(ours["t"], ours["pos"], ours["rot"], ""),
        "ik_cpu_p50_ms": float(np.percentile(ours["ik_cpu"], 50) * 1e3),
        "ik_cpu_p99_ms": float(np.percentile(ours["ik_cpu"], 99) * 1e3),
        "step_cpu_p50_ms": float(np.percentile(ours["cpu"], 50) * 1e3),
        "step_cpu_p99_ms": float(np.percentile(ours["cpu"], 99) * 1e3),
        "status_ok": sum(s == "ok" for s in ours["status"]),
        "status_clamped": sum(s == "clamped" for s in ours["status"]),
        "status_unreachable": sum(s == "unreachable" for s in ours["status"]),
        "fallbacks": mapper.counters["fallbacks"],
        "max_joint_step_rad": float(np.max(np.abs(np.diff(q_traj, axis=0)))),
        "target_path_m": float(np.sum(np.linalg.norm(
            np.diff([p for p, _ in ours["targets"]], axis=0), axis=1))),
    }  # fmt: skip

    peer = _run_peer(DlsPeer(arm_model), ik, ours["targets"], q_start)
    result.update(_stats(peer["t"], peer["pos"], peer["rot"], "peer_"))
    result["peer_iters_mean"] = float(np.mean(peer["iters"]))
    result["speedup_p50"] = result["peer_ik_p50_ms"] / result["ik_p50_ms"]
    full = _run_peer(DlsPeer(arm_model, dt=1.0, damping=1e-6), ik, ours["targets"], q_start)
    result.update(_stats(full["t"], full["pos"], full["rot"], "peer_fullstep_"))
    result["peer_fullstep_iters_mean"] = float(np.mean(full["iters"]))

    if not args.no_variants:
        for name, over in (
            ("paper_cost_", {"orientation_cost": "paper"}),
            ("no_predictor_", {"predictor_steps": 0}),
        ):
            var, _, _ = _run_mapper(params.model_copy(update=over), arm_model, imu, calib_imu)
            result.update(_stats(var["t"], var["pos"], var["rot"], name))

    result["goals_met"] = bool(
        result["ik_p99_ms"] <= 1.0
        and result["pos_err_mm_p99"] <= 1.0
        and result["rot_err_deg_p99"] <= 1.0
    )
    result["load_avg_1m"] = os.getloadavg()[0]
    result["cpus"] = os.cpu_count()
    return result


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry: a table, or with ``--json`` exactly one JSON object on stdout."""
    argv = list(sys.argv[1:] if argv is None else argv)
    result = run(argv)
    if "--json" in argv:
        print(json.dumps(result))
        return 0
    print(f"arm mapping benchmark: {result['frames']} frames at {result['rate_hz']:.0f} Hz "
          f"(load {result['load_avg_1m']:.2f} on {result['cpus']} cpus)")  # fmt: skip
    print(f"{'solver':<28}{'p50 ms':>9}{'p99 ms':>9}{'pos p99 mm':>12}{'rot p99 deg':>13}")
    for label, prefix in (
        ("eq 8 SLSQP (ours)", ""),
        ("  paper (1-|<>|)^2 cost", "paper_cost_"),
        ("  no Gauss-Newton predictor", "no_predictor_"),
        ("DLS peer (dt 0.1)", "peer_"),
        ("DLS peer (dt 1)", "peer_fullstep_"),
    ):
        if f"{prefix}ik_p50_ms" in result:
            print(f"{label:<28}{result[prefix + 'ik_p50_ms']:>9.3f}"
                  f"{result[prefix + 'ik_p99_ms']:>9.3f}"
                  f"{result[prefix + 'pos_err_mm_p99']:>12.4f}"
                  f"{result[prefix + 'rot_err_deg_p99']:>13.4f}")  # fmt: skip
    print(f"ours, CPU time only: solve p50 {result['ik_cpu_p50_ms']:.3f} p99 "
          f"{result['ik_cpu_p99_ms']:.3f} ms; whole step p50 {result['step_cpu_p50_ms']:.3f} "
          f"p99 {result['step_cpu_p99_ms']:.3f} ms")  # fmt: skip
    print(f"speedup_p50 {result['speedup_p50']:.2f}x; status ok/clamped/unreachable "
          f"{result['status_ok']}/{result['status_clamped']}/{result['status_unreachable']}; "
          f"fallbacks {result['fallbacks']}; goals met: {result['goals_met']}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
