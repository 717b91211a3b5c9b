"""Seed 003 §5.3: the B-spline PBVS planner against the interaction-matrix baseline (eq. 48), the
joints following the plan exactly ("comparison simulations excluding the backstepping
controller"), in working condition I or II, with and without the seed's calibration errors
(joint offsets −3°, −10°, 17°, −17°; camera 10 mm and 10°). Shared by pbvs_wc1 and pbvs_wc2.

Metrics per run (metrics.json): ``dynamic_error_mm`` — mean distance of the gripper from the
true goal (0.5 m above the true target) while the target moves (after the first 3 s, the approach
from the start pose); ``steady_error_mm`` — mean over the last 2 s of a target at rest (wc1);
``servo_dynamic_mm`` / ``servo_steady_mm`` — the same for the distance the planner sees (its own
gripper against the goal it believes), which the calibration errors do not bias;
``max_jerk_deg_s3`` — joint 1's largest |jerk| by third differences of q_d at the control rate
(the seed: "approximately obtained by difference"), over the whole run, and
``max_jerk_tracking_deg_s3`` after the approach.

Two speed limits: the config's v_max (0.2 m/s, what the closed loop needs to follow a 0.1 m/s
target) and 0.03 m/s — the regime the seed's numbers point to (its Fig. 8 shows path speeds of
0.012–0.024 m/s; with v_max just below the circle's 31 mm/s the interpolation lags the target by
≈ 30 mm, the seed's dynamic error, and filters its 1 mm noise below ±500 °/s³ of jerk). The seed
does not state v_max: this is an inference from its results, said as such in the table.
"""
from __future__ import annotations

import json
import math
import pathlib

import numpy as np

from hydro_common.plotting import pyplot
from hydro_dynamics.eye_in_hand import load_vision_config

from ..pbvs_runs import jerk_by_differences, run_planner

APPROACH = 3.0        # s: the approach from the start pose, left out of the dynamic error
SEED_V_MAX = 0.03     # m/s: the speed limit the seed's results imply (module docstring)


def metrics(run: dict, planner: str, motion: str, errors: bool, moving_until: float, dt: float,
            v_max: float) -> dict:
    t, d, servo = run["t"], run["distance"] * 1e3, run["believed"] * 1e3
    moving = (t >= APPROACH) & (t <= moving_until)
    rest = t >= t[-1] - 2.0 if moving_until < t[-1] - 2.0 else None
    jerk = np.abs(jerk_by_differences(run["q_d"][:, 0, 0], dt)) * 180 / math.pi
    out = {"planner": planner, "motion": motion, "calibration_error": errors, "v_max": v_max,
           "dynamic_error_mm": float(np.mean(d[moving])), "servo_dynamic_mm": float(np.nanmean(servo[moving])),
           "steady_error_mm": None if rest is None else float(np.mean(d[rest])),
           "servo_steady_mm": None if rest is None else float(np.nanmean(servo[rest])),
           "max_jerk_deg_s3": float(np.nanmax(jerk)),
           "max_jerk_tracking_deg_s3": float(np.nanmax(jerk[t >= APPROACH])),
           "start_distance_mm": float(d[0]), "lost_frames": int(run["lost_frames"]),
           "wall_time": float(run["wall_time"]), "sim_time": float(t[-1])}
    return out


def run_conditions(name: str, out: pathlib.Path, motions, duration: float, moving_until, short: bool,
                   seed_rows: dict) -> list[dict]:
    """Every (motion, planner, calibration) combination: metrics.json, a table, the seed's figures."""
    out.mkdir(parents=True, exist_ok=True)
    dt = 1e-3
    overrides = None
    if short:                       # CI: a 6 s run, the target resting after 3 s
        duration, overrides = 6.0, {"target": {"hold_time": 3.0}}
    default_v = float(load_vision_config("pbvs_arm5").planner["v_max"])
    runs, logs = [], {}
    for v_max in (default_v, SEED_V_MAX):
        for motion in motions:
            until = (overrides or {}).get("target", {}).get("hold_time", moving_until(motion, duration))
            if motion == "wc2":
                until = duration
            for errors in (True, False):
                for planner in ("bspline", "baseline"):
                    variant = {**(overrides or {}), "planner": {"v_max": v_max}}
                    run = run_planner(planner, motion, duration, dt, errors, overrides=variant)
                    runs.append(metrics(run, planner, motion, errors, until, dt, v_max))
                    logs[(motion, planner, errors, v_max)] = run
    (out / "metrics.json").write_text(json.dumps(runs, indent=1))
    (out / "table.md").write_text(table(name, runs, seed_rows))
    plot(out, logs)
    return runs


def table(name: str, runs: list[dict], seed_rows: dict) -> str:
    lines = [f"# {name}: B-spline PBVS planner vs the interaction-matrix baseline (seed 003 §5.3)", "",
             "| v_max m/s | motion | calibration errors | planner | dynamic error mm (seed) | steady error mm | servo dynamic / steady mm "
             "| max joint-1 jerk °/s³ (seed) | after the approach °/s³ |",
             "|---:|---|---|---|---:|---:|---:|---:|---:|"]
    for r in runs:
        seed = seed_rows.get((r["motion"], r["planner"]), ("—", "—"))
        steady = "—" if r["steady_error_mm"] is None else f"{r['steady_error_mm']:.2f}"
        servo = f"{r['servo_dynamic_mm']:.1f} / " + ("—" if r["servo_steady_mm"] is None else f"{r['servo_steady_mm']:.2f}")
        lines.append(f"| {r['v_max']:g} | {r['motion']} | {'yes' if r['calibration_error'] else 'no'} | {r['planner']} | "
                     f"{r['dynamic_error_mm']:.1f} ({seed[0]}) | {steady} | {servo} | {r['max_jerk_deg_s3']:.0f} ({seed[1]}) | "
                     f"{r['max_jerk_tracking_deg_s3']:.0f} |")
    lines += ["", "Distances are to the true goal (0.5 m above the true target); 'servo' is what the planner "
              "sees (its gripper against its believed goal). Jerk by third differences of q_d at 1 kHz. "
              f"v_max = {SEED_V_MAX:g} m/s is inferred from the seed's results (it states none)."]
    return "\n".join(lines) + "\n"


def plot(out: pathlib.Path, logs: dict) -> None:
    for v_max in sorted({k[3] for k in logs}):
        _plot(out, {k[:3]: v for k, v in logs.items() if k[3] == v_max}, f"v{v_max:g}")


def _plot(out: pathlib.Path, logs: dict, suffix: str) -> None:
    plt = pyplot()
    for motion in sorted({k[0] for k in logs}):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for (m, planner, errors), run in logs.items():
            if m != motion:
                continue
            style = "-" if planner == "bspline" else "--"
            label = f"{planner}{' (calibration errors)' if errors else ''}"
            axes[0].plot(run["t"], run["distance"] * 1e3, style, label=label)
            if errors:
                axes[1].plot(run["gripper"][:, 0], run["gripper"][:, 1], style, label=f"gripper, {planner}")
        run = logs[(motion, "bspline", True)]
        axes[1].plot(run["goal"][:, 0], run["goal"][:, 1], "k:", label="goal (target + 0.5 m)")
        axes[0].set(xlabel="t (s)", ylabel="gripper to goal (mm)", yscale="log", title=f"{motion}: distance (Fig. 15/18)")
        axes[1].set(xlabel="x (m)", ylabel="y (m)", title=f"{motion}: gripper paths (Fig. 14/17)", aspect="equal")
        for ax in axes:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / f"{motion}_{suffix}_distance.png", dpi=110)
        plt.close(fig)
        fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
        for planner in ("bspline", "baseline"):
            run = logs[(motion, planner, True)]
            q = run["q_d"][:, 0, 0]
            dt = run["t"][1] - run["t"][0]
            rows = [q, np.gradient(q, dt), np.gradient(np.gradient(q, dt), dt), jerk_by_differences(q, dt)]
            for ax, row, label in zip(axes, rows, ("q₁ (°)", "q̇₁ (°/s)", "q̈₁ (°/s²)", "q⃛₁ (°/s³)")):
                ax.plot(run["t"], np.degrees(row), "-" if planner == "bspline" else "--", label=planner)
                ax.set_ylabel(label)
                ax.grid(True, alpha=0.3)
        axes[3].set_yscale("symlog", linthresh=500)
        axes[0].legend()
        axes[-1].set_xlabel("t (s)")
        fig.suptitle(f"{motion}, {suffix}: joint 1 of the plan, calibration errors (Fig. 16/18)")
        fig.tight_layout()
        fig.savefig(out / f"{motion}_{suffix}_joint1.png", dpi=110)
        plt.close(fig)
