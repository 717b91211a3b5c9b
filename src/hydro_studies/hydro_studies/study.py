"""``hydro-study`` — reproducible studies from the seeds (no rclpy).

``hydro-study hdhsm --out DIR``: seed 000 §6 — the seven drives of Table 2 over 0–6 s on
``hdhsm7``; joint forces/torques by NERM and by Lagrange, the cylinder D2 thrust through the
linkage, and the end-effector position; CSV, PNG plots and a summary table.
``hydro-study ur5 --out DIR``: seed 004 — FK check, torques along Cartesian paths (study_ur5).
``hydro-study platform --out DIR``: seed 001 Fig. 2.4–2.5 — leg lengths and forces on T1, T2.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from hydro_dynamics.robot import load_robot
from hydro_dynamics.trajectory import drive_trajectory

from hydro_common.cli_args import quantity
from hydro_common.plotting import pyplot

from . import study_platform, study_ur5


def hdhsm_study(dt: float = 0.01, robot_name: str = "hdhsm7") -> dict:
    """Inverse dynamics of the seed-000 drive set; arrays keyed by name."""
    robot = load_robot(robot_name)
    spec = robot.description["drives"]["seed000"]
    t = np.arange(0.0, float(spec["duration"]) + 0.5 * dt, dt)
    q, qd, qdd = drive_trajectory(robot, "seed000", t)
    tau_nerm = np.array([robot.inverse_dynamics(*x) for x in zip(q, qd, qdd)])
    tau_lag = np.array([robot.inverse_dynamics(*x, method="lagrange") for x in zip(q, qd, qdd)])
    effort = np.array([robot.actuator_efforts(qk, tk) for qk, tk in zip(q, tau_nerm)])
    ee = np.array([robot.ee_pose(qk)[:3, 3] for qk in q])
    d2 = robot.actuator("D2")
    j2 = robot.joint_names.index(d2.joint)
    length = d2.transmission.linkage.length(q[:, j2])
    return {"robot": robot, "t": t, "q": q, "qd": qd, "qdd": qdd, "tau_nerm": tau_nerm,
            "tau_lagrange": tau_lag, "actuator_effort": effort, "ee": ee,
            "d2_length": length, "d2_thrust": effort[:, j2]}


def _unit(robot, j):
    return "N" if robot.chain.joints[j].kind == "prismatic" else "N·m"


def summary_table(res: dict) -> str:
    robot, tau, lag = res["robot"], res["tau_nerm"], res["tau_lagrange"]
    rows = ["| joint | type | peak abs (NERM) | RMS (NERM) | peak abs (Lagrange) | max abs NERM − Lagrange |",
            "|---|---|---:|---:|---:|---:|"]
    for j, name in enumerate(robot.joint_names):
        u = _unit(robot, j)
        rows.append(f"| {name} | {robot.chain.joints[j].kind} | {np.max(np.abs(tau[:, j])):.6g} {u} "
                    f"| {np.sqrt(np.mean(tau[:, j] ** 2)):.6g} {u} | {np.max(np.abs(lag[:, j])):.6g} {u} "
                    f"| {np.max(np.abs(tau[:, j] - lag[:, j])):.3g} {u} |")
    f = res["d2_thrust"]
    rows.append(f"| D2 thrust | cylinder | {np.max(np.abs(f)):.6g} N | {np.sqrt(np.mean(f ** 2)):.6g} N "
                f"| | |")
    e0, e1 = res["ee"][0], res["ee"][-1]
    rows.append("")
    rows.append(f"end effector (L8 origin) at t = 0: {np.array2string(e0, precision=4)} m; at t = "
                f"{res['t'][-1]:.1f} s: {np.array2string(e1, precision=4)} m; D2 length "
                f"{res['d2_length'][0]:.4f} → {res['d2_length'][-1]:.4f} m")
    rel = np.max(np.abs(tau - lag)) / np.max(np.abs(tau))
    rows.append(f"NERM vs Lagrange over {len(res['t'])} samples: max difference / peak = {rel:.2e}")
    return "\n".join(rows)


def write_hdhsm(res: dict, out: Path) -> list[Path]:
    plt = pyplot()

    out.mkdir(parents=True, exist_ok=True)
    robot, t = res["robot"], res["t"]
    names = robot.joint_names
    header = (["t"] + [f"q_{n}" for n in names] + [f"tau_nerm_{n}" for n in names]
              + [f"tau_lagrange_{n}" for n in names] + ["d2_length", "d2_thrust", "ee_x", "ee_y", "ee_z"])
    table = np.column_stack([t, res["q"], res["tau_nerm"], res["tau_lagrange"], res["d2_length"],
                             res["d2_thrust"], res["ee"]])
    csv = out / "hdhsm_inverse_dynamics.csv"
    np.savetxt(csv, table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
    (out / "summary.md").write_text(summary_table(res) + "\n")
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    groups = [("joint torques (N·m)", [0, 3, 5, 6]), ("joint 2 torque (N·m)", [1]),
              ("prismatic joint forces (N)", [2, 4])]
    for ax, (title, idx) in zip(axes.flat, groups):
        for j in idx:
            ax.plot(t, res["tau_nerm"][:, j] / 1e3, label=f"{names[j]} NERM")
            ax.plot(t, res["tau_lagrange"][:, j] / 1e3, "--", label=f"{names[j]} Lagrange")
        ax.set_title(title.replace("(N", "(kN")), ax.set_xlabel("t (s)")
        ax.legend(fontsize=7), ax.grid(True)
    ax = axes.flat[3]
    ax.plot(t, res["d2_thrust"] / 1e3, label="D2 thrust (kN)")
    ax.set_title("cylinder D2 thrust (kN)"), ax.set_xlabel("t (s)"), ax.grid(True), ax.legend()
    fig.tight_layout()
    torques_png = out / "hdhsm_joint_forces.png"
    fig.savefig(torques_png, dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, axis in enumerate("xyz"):
        ax.plot(t, res["ee"][:, k], label=axis)
    ax.set_title("end-effector position (m), seed 000 Fig. 4"), ax.set_xlabel("t (s)")
    ax.grid(True), ax.legend()
    ee_png = out / "hdhsm_ee_position.png"
    fig.tight_layout()
    fig.savefig(ee_png, dpi=110)
    plt.close(fig)
    return [csv, out / "summary.md", torques_png, ee_png]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="hydro-study", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="study", required=True)
    p = sub.add_parser("hdhsm", help="seed 000: NERM vs Lagrange along the Table 2 drives on hdhsm7")
    p.add_argument("--out", type=Path, default=Path("results/hdhsm"), help="output folder")
    p.add_argument("--dt", type=quantity("s", 0, 1, open_lo=True), default=0.01, help="sample period (s)")
    p = sub.add_parser("ur5", help="seed 004: UR5 FK check and joint torques along Cartesian paths")
    p.add_argument("--out", type=Path, default=Path("results/ur5"), help="output folder")
    p.add_argument("--dt", type=quantity("s", 0, 1, open_lo=True), default=0.001, help="sample period (s)")
    p.add_argument("--lagrange-stride", type=quantity("count", 1, integer=True), default=1,
                   help="evaluate the Lagrange formulation on every N-th sample")
    p.add_argument("--speed", type=quantity("times", 0, 100, open_lo=True), default=1.0,
                   help="multiply the circle's angular speed (1 = one revolution in 5 s)")
    p = sub.add_parser("platform", help="seed 001: platform leg lengths and forces on T1, T2")
    p.add_argument("--out", type=Path, default=Path("results/platform"), help="output folder")
    p.add_argument("--dt", type=quantity("s", 0, 1, open_lo=True), default=0.01, help="sample period (s)")
    args = parser.parse_args(argv)
    try:
        return _run(parser, args)
    except OSError as exc:                   # an --out that cannot be written: one line
        print(f"hydro-study: error: {exc}", file=sys.stderr)
        return 2


def _run(parser, args) -> int:
    if not args.dt > 0:
        parser.error("--dt must be positive")
    if args.study == "ur5":
        if args.lagrange_stride < 1:
            parser.error("--lagrange-stride must be ≥ 1")
        if not args.speed > 0:
            parser.error("--speed must be positive")
        cases = study_ur5.ur5_study(args.dt, args.lagrange_stride, args.speed)
        files = study_ur5.write(cases, args.out)
        print(study_ur5.__doc__.strip().split("\n\n")[1].replace("\n", " ") + "\n")
        print(study_ur5.summary(cases))
        print("\nwrote " + ", ".join(str(f) for f in files))
    elif args.study == "platform":
        res = study_platform.platform_study(dt=args.dt)
        files = study_platform.write(res, args.out)
        print(study_platform.summary(res))
        print("\nwrote " + ", ".join(str(f) for f in files))
    elif args.study == "hdhsm":
        res = hdhsm_study(args.dt)
        files = write_hdhsm(res, args.out)
        print(f"seed 000 drives (Table 2) on {res['robot'].name}, 0–{res['t'][-1]:.0f} s, dt = {args.dt} s\n")
        print(summary_table(res))
        print("\nwrote " + ", ".join(str(f) for f in files))
    return 0


if __name__ == "__main__":
    sys.exit(main())
