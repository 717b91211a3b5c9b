"""hydro experiment pbvs-closed-loop — seed 003 §5.1–5.2, the full loop: the simulated eye-in-hand
camera → PBVS (ArUco, velocity-limited interpolation, well-constrained IK, B-spline) → backstepping
controller → pbvs_arm5 plant, 1 kHz control, 20 Hz vision. Two runs: a static target (the arm
starts 0.2 m from its goal; steady-state error), and a target moving on a 0.1 m circle at 0.1 m/s
(dynamic error). ``--transport dds`` runs the same as four node processes in lockstep (plant,
camera, PBVS, controller; hydro_bringup.pbvs_transport) — equal sample by sample.

Metrics: ``steady_error_mm`` (mean distance of the gripper from its goal over the last 2 s of the
static run; ``steady_ripple_mm`` its peak-to-peak), ``dynamic_error_mm`` (mean distance after the
first 3 s of the moving run), ``max_volts`` (the seed: within ±10 V), ``max_jerk_deg_s3`` (joint 1
of the plan), the real-time factor.
"""
from __future__ import annotations

import json
import math
import pathlib

import numpy as np

from hydro_common.plotting import pyplot

from ..pbvs_runs import run_closed_loop

NAME = "pbvs-closed-loop"
DESCRIPTION = "seed 003 §5: camera → PBVS → backstepping → plant (static, then a 0.1 m/s target)"
TRANSPORT = "pbvs"            # hydro experiment --transport dds: hydro_bringup.pbvs_transport
MOVING = {"target": {"circle_radius": 0.1, "angular_rate": 1.0, "noise": 0.0}}   # 0.1 m/s
RUNS = (("static", "static", 8.0, None, 2.0), ("moving", "wc2", 12.0, MOVING, 3.0))


def metrics(label: str, motion: str, log: dict, settle: float, transport: str) -> dict:
    t, d = log["t"], log["distance"] * 1e3
    speed = np.linalg.norm(np.diff(log["target"], axis=0), axis=1) / np.diff(t)
    jerk = np.abs(log["q_d"][:, 3, 0]) * 180 / math.pi
    out = {"run": label, "motion": motion, "planner": "bspline", "transport": transport,
           "target_speed_m_s": float(np.max(speed)) if len(speed) else 0.0,
           "start_distance_mm": float(d[0]), "max_volts": float(np.max(np.abs(log["volts"]))),
           "max_jerk_deg_s3": float(np.max(jerk)), "sim_time": float(t[-1] + (t[1] - t[0]))}
    if label == "static":
        last = t >= t[-1] - settle
        out.update(steady_error_mm=float(np.mean(d[last])), steady_ripple_mm=float(np.ptp(d[last])),
                   dynamic_error_mm=None)
    else:
        moving = t >= settle
        out.update(dynamic_error_mm=float(np.mean(d[moving])), dynamic_max_mm=float(np.max(d[moving])),
                   steady_error_mm=None)
    if "wall_time" in log:
        out["wall_time"] = float(log["wall_time"])
        out["real_time_factor"] = out["sim_time"] / float(log["wall_time"])
        out["vision_share"] = float(log["vision_time"]) / float(log["wall_time"])
    return out


def run(out: pathlib.Path, short: bool = False, transport=None) -> list[dict]:
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs, logs = [], {}
    for label, motion, duration, overrides, settle in RUNS:
        if short:
            duration, settle = min(duration, 3.0), 1.0
        if transport is None:
            log = run_closed_loop(motion, duration, overrides=overrides)
        else:
            log = transport(motion, duration, overrides=overrides, log_dir=out / f"{label}_logs")
        logs[label] = log
        runs.append(metrics(label, motion, log, settle, "in-process" if transport is None else "dds"))
    (out / "metrics.json").write_text(json.dumps(runs, indent=1))
    (out / "table.md").write_text(table(runs))
    plot(out, logs)
    return runs


def table(runs: list[dict]) -> str:
    s, m = runs[0], runs[1]
    rows = ["# pbvs-closed-loop: camera → PBVS → backstepping → pbvs_arm5 (seed 003 §5.2)", "",
            "| quantity | hydro | seed 003 (its rig) |", "|---|---:|---|",
            f"| steady-state error, static target (mean over the last s) | {s['steady_error_mm']:.3f} mm "
            f"(ripple {s['steady_ripple_mm']:.3f} mm) | perturbation ≈ 1 mm |",
            f"| dynamic error, target at {m['target_speed_m_s']:.2f} m/s | {m['dynamic_error_mm']:.1f} mm "
            f"(max {m['dynamic_max_mm']:.1f}) | centimetre level at > 0.1 m/s |",
            f"| largest valve voltage | {max(s['max_volts'], m['max_volts']):.2f} V | within ±10 V |",
            f"| joint-1 jerk of the plan, max | {max(s['max_jerk_deg_s3'], m['max_jerk_deg_s3']):.0f} °/s³ | — |"]
    if "real_time_factor" in s:
        rows.append(f"| in-process speed | {s['real_time_factor']:.1f}× real time (camera + detection "
                    f"{100 * s['vision_share']:.0f} % of it) | — |")
    return "\n".join(rows) + "\n"


def plot(out: pathlib.Path, logs: dict) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(12, 9))
    for col, (label, log) in enumerate(logs.items()):
        t = log["t"]
        axes[0, col].plot(t, log["distance"] * 1e3)
        axes[0, col].set(ylabel="gripper to goal (mm)", yscale="log", title=f"{label} target")
        for j in range(4):
            axes[1, col].plot(t, np.degrees(log["q"][:, j] - log["q_d"][:, 0, j]), label=f"joint {j + 1}")
        axes[1, col].set(ylabel="q − q_d (°)")
        axes[1, col].legend(fontsize=7)
        axes[2, col].plot(t, log["volts"])
        axes[2, col].set(xlabel="t (s)", ylabel="valve input (V)")
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    fig.suptitle("PBVS closed loop (Fig. 10, 12, 13 of seed 003)")
    fig.tight_layout()
    fig.savefig(out / "closed_loop.png", dpi=110)
    plt.close(fig)
