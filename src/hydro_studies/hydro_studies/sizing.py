"""``hydro-size`` — hydraulic actuator sizing from the inverse dynamics along a trajectory (no rclpy).

For every actuator: actuator effort F(t) (thrust through the joint's transmission, or the motor
torque behind its reducer) and actuator speed (l̇ = ratio·q̇, ω_motor = N·q̇). Rule used:

* the load may use ``margin``·P_s of the supply pressure (default 2/3: the valve keeps 1/3 of P_s
  for metering, Merritt's maximum-power point); the other chamber is taken at tank pressure;
* cylinder: A_A ≥ max push / (margin·P_s), A_B = A_A − A_rod ≥ max pull / (margin·P_s); the
  suggested bore is the smallest of the ISO 3320 main series that suffices, the rod the ISO 3320
  rod whose area ratio A_A/A_B is closest to 2 while the annulus still suffices (next bore if none);
* motor: displacement D ≥ max |torque| / (margin·P_s) (m³/rad; printed in cm³/rev);
* flow: Q = A_A·l̇ extending, A_B·|l̇| retracting (with the suggested sizes), D·|ω| for motors;
  hydraulic power drawn from a constant-pressure supply P_s·Q, and mechanical power F·l̇.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from hydro_dynamics.parallel import PLATFORM_TRAJECTORIES, load_platform, platform_trajectory
from hydro_dynamics.robot import load_robot
from hydro_dynamics.trajectory import drive_trajectory
from hydro_common.cli_args import quantity
from hydro_common.errors import ModelError

ISO3320_BORES_MM = (8, 10, 12, 16, 20, 25, 32, 40, 50, 63, 80, 100, 125, 160, 200, 250, 320, 400, 500)
ISO3320_RODS_MM = (4, 5, 6, 8, 10, 12, 14, 16, 18, 20, 22, 25, 28, 32, 36, 40, 45, 50, 56, 63, 70, 80, 90,
                   100, 110, 125, 140, 160, 180, 200, 220, 250, 280, 320, 360)


#: Pa, the supply pressures of hydraulic machines (1–1000 bar): outside, a unit was forgotten or wrong
PLAUSIBLE_SUPPLY = (1e5, 1e8)


def parse_pressure(text: str) -> float:
    """'250bar', '25MPa', '2.5e7' (Pa) → Pa; a value outside :data:`PLAUSIBLE_SUPPLY` is refused
    naming the unit it was read in (``10`` is 10 Pa, not 10 bar)."""
    m = re.fullmatch(r"\s*([0-9.eE+-]+)\s*(bar|MPa|kPa|Pa|psi)?\s*", str(text))
    try:
        number = float(m.group(1)) if m else None
    except ValueError:
        number = None
    if number is None:
        raise ValueError(f"cannot read pressure {text!r} (a number and its unit: bar, MPa, kPa, Pa or psi, "
                         "e.g. 250bar, 25MPa, 2.5e7 Pa)")
    scale = {"bar": 1e5, "MPa": 1e6, "kPa": 1e3, "Pa": 1.0, "psi": 6894.757, None: 1.0}[m.group(2)]
    value = number * scale
    if not value > 0:
        raise ValueError(f"supply pressure must be positive, got {text!r}")
    lo, hi = PLAUSIBLE_SUPPLY
    if not lo <= value <= hi:
        unit = m.group(2) or "Pa (a number without a unit is Pa)"
        raise ValueError(f"supply pressure {number:g} {unit} = {value / 1e5:g} bar is implausible for a hydraulic "
                         f"supply: give {lo / 1e5:g}–{hi / 1e5:g} bar with the unit, e.g. 250bar or 25MPa")
    return value


def choose_cylinder(area_push: float, area_pull: float):
    """(bore, rod) in mm from ISO 3320 for the required piston and annulus areas (m²)."""
    for bore in ISO3320_BORES_MM:
        a_a = np.pi * (bore * 1e-3) ** 2 / 4
        if a_a < area_push:
            continue
        best = None
        for rod in ISO3320_RODS_MM:
            if rod >= bore:
                break
            a_b = a_a - np.pi * (rod * 1e-3) ** 2 / 4
            if a_b < area_pull:
                continue
            score = abs(a_a / a_b - 2.0)
            if best is None or score < best[0]:
                best = (score, rod)
        if best is not None:
            return bore, best[1]
    raise ValueError(f"no ISO 3320 cylinder up to {ISO3320_BORES_MM[-1]} mm bore gives "
                     f"{area_push:.3g} m² push / {area_pull:.3g} m² pull area")


def size_actuator(name, kind, t, effort, speed, supply, margin):
    """One row of the sizing table; effort (N or N·m) and speed (m/s or rad/s) along t."""
    usable = margin * supply
    row = {"name": name, "kind": kind, "peak": float(np.max(np.abs(effort))),
           "rms": float(np.sqrt(np.mean(effort**2))), "mech_power": effort * speed}
    if kind == "cylinder":
        push, pull = max(float(np.max(effort)), 0.0), max(float(-np.min(effort)), 0.0)
        area_push, area_pull = push / usable, pull / usable
        bore, rod = choose_cylinder(area_push, area_pull)
        a_a = np.pi * (bore * 1e-3) ** 2 / 4
        a_b = a_a - np.pi * (rod * 1e-3) ** 2 / 4
        flow = np.where(speed > 0, a_a * speed, -a_b * speed)
        row.update(push=push, pull=pull, area_push=area_push, area_pull=area_pull, bore=bore, rod=rod,
                   area_ratio=a_a / a_b)
    else:
        displacement = row["peak"] / usable               # m³/rad
        flow = displacement * np.abs(speed)
        row.update(displacement=displacement)
    row.update(peak_flow=float(np.max(flow)), hyd_power=supply * flow)
    row["peak_hyd_power"], row["mean_hyd_power"] = float(np.max(row["hyd_power"])), float(np.mean(row["hyd_power"]))
    row["peak_mech_power"] = float(np.max(np.abs(row["mech_power"])))
    row["mean_mech_power"] = float(np.mean(row["mech_power"]))
    return row


def size_serial(robot_name: str, trajectory: str, supply: float, margin: float, dt: float = 0.01):
    robot = load_robot(robot_name)
    spec = robot.description.get("drives", {}).get(trajectory)
    if spec is None:
        raise KeyError(f"robot {robot_name} has no trajectory {trajectory!r} "
                       f"(drives: {sorted(robot.description.get('drives', {}))})")
    t = np.arange(0.0, float(spec["duration"]) + 0.5 * dt, dt)
    q, qd, qdd = drive_trajectory(robot, trajectory, t)
    tau = robot.inverse_dynamics_batch(q, qd, qdd)
    rows = []
    for j, act in enumerate(robot.actuators):
        ratio = np.array([act.transmission.ratio(x) for x in q[:, j]]) * np.ones(len(t))
        effort = tau[:, j] / ratio
        speed = qd[:, j] * ratio
        kind = "cylinder" if act.kind == "cylinder" else "motor"
        rows.append(size_actuator(f"{act.name} ({act.joint})", kind, t, effort, speed, supply, margin))
    return rows


def size_platform(trajectory: str, supply: float, margin: float, dt: float = 0.01, duration: float = 10.0):
    plat = load_platform("platform3")
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    q, qd, qdd, _ = platform_trajectory(trajectory, t)
    forces = np.array([plat.inverse_dynamics(*x) for x in zip(q, qd, qdd)])
    speeds = np.array([plat.leg_velocities(x, v) for x, v in zip(q, qd)])
    return [size_actuator(f"leg {i + 1}", "cylinder", t, forces[:, i], speeds[:, i], supply, margin)
            for i in range(3)]


def table(rows, supply, margin) -> str:
    out = [f"supply {supply / 1e5:.1f} bar, usable load pressure {margin * supply / 1e5:.1f} bar "
           f"(margin {margin:.3f})", "",
           "| actuator | peak effort | RMS effort | push / pull | required area push / pull or displacement "
           "| ISO 3320 bore / rod (area ratio) | peak flow (L/min) | hydraulic power peak / mean (kW) "
           "| mechanical power peak / mean (kW) |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if r["kind"] == "cylinder":
            unit = "N"
            pp = f"{r['push']:.4g} / {r['pull']:.4g} N"
            req = f"{r['area_push'] * 1e4:.3g} / {r['area_pull'] * 1e4:.3g} cm²"
            iso = f"Ø{r['bore']} / Ø{r['rod']} mm ({r['area_ratio']:.2f})"
        else:
            unit = "N·m"
            pp = "motor"
            req = f"{r['displacement'] * 2 * np.pi * 1e6:.4g} cm³/rev"
            iso = "—"
        out.append(f"| {r['name']} | {r['peak']:.4g} {unit} | {r['rms']:.4g} {unit} | {pp} | {req} | {iso} "
                   f"| {r['peak_flow'] * 6e4:.3g} | {r['peak_hyd_power'] / 1e3:.3g} / {r['mean_hyd_power'] / 1e3:.3g} "
                   f"| {r['peak_mech_power'] / 1e3:.3g} / {r['mean_mech_power'] / 1e3:.3g} |")
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="hydro-size", description=__doc__.split("\n\n")[0])
    parser.add_argument("robot", help="hdhsm7 (or another serial robot with drives) or platform3")
    parser.add_argument("trajectory", help="a drive set of the robot's YAML (seed000) or T1..T4 / all for platform3")
    parser.add_argument("--supply-pressure", required=True,
                        help="a number and its unit: bar, MPa, kPa, Pa or psi, e.g. 250bar or 25MPa (a bare number "
                             "is Pa); 1–1000 bar")
    parser.add_argument("--margin", type=quantity("fraction", 0, 1, open_lo=True), default=2.0 / 3.0,
                        help="usable fraction of the supply pressure, a number in (0, 1] (default: 2/3)")
    parser.add_argument("--out", type=Path, help="folder for sizing.md and sizing.csv")
    args = parser.parse_args(argv)
    try:
        supply = parse_pressure(args.supply_pressure)
        if not 0 < args.margin <= 1:
            raise ValueError("--margin must be in (0, 1]")
        if args.robot == "platform3":
            names = PLATFORM_TRAJECTORIES if args.trajectory == "all" else [args.trajectory]
            sections = [(n, size_platform(n, supply, args.margin)) for n in names]
        else:
            sections = [(args.trajectory, size_serial(args.robot, args.trajectory, supply, args.margin))]
    except (ValueError, KeyError, ModelError) as exc:
        print(f"hydro-size: error: {exc.args[0] if isinstance(exc, KeyError) else exc}", file=sys.stderr)
        return 2
    text = "\n\n".join(f"## {args.robot}, trajectory {name}\n\n{table(rows, supply, args.margin)}"
                       for name, rows in sections)
    print(text)
    if args.out:
        try:
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            print(f"hydro-size: error: --out: {exc}", file=sys.stderr)
            return 2
        (args.out / "sizing.md").write_text(text + "\n")
        with open(args.out / "sizing.csv", "w") as fh:
            fh.write("trajectory,actuator,kind,peak,rms,bore_mm,rod_mm,displacement_cm3_rev,peak_flow_lpm,"
                     "peak_hyd_kw,mean_hyd_kw\n")
            for name, rows in sections:
                for r in rows:
                    fh.write(f"{name},{r['name']},{r['kind']},{r['peak']:.6g},{r['rms']:.6g},{r.get('bore', '')},"
                             f"{r.get('rod', '')},"
                             f"{r['displacement'] * 2 * np.pi * 1e6 if 'displacement' in r else '':}"
                             f",{r['peak_flow'] * 6e4:.6g},{r['peak_hyd_power'] / 1e3:.6g},"
                             f"{r['mean_hyd_power'] / 1e3:.6g}\n")
        print(f"\nwrote {args.out / 'sizing.md'}, {args.out / 'sizing.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
