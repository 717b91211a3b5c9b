"""adaptive — thesis ch. 6 (not implemented in the thesis): adaptive computed force on platform3 with
leg friction the controller does not know. No rclpy.

Plant: ``platform3`` (its YAML payload, 38.5 kg, 10 bar) with every leg's friction replaced by
``FRICTION`` (Coulomb 80 N, no Stribeck peak, viscous 1500 N·s/m: at 0.1 m/s ≈ 230 N against the
≈ 190–250 N of the platform's weight per leg and ≈ 800 N a leg can push at 10 bar), built from the
platform3 description with only the legs' actuator ``friction`` changed (as thesis_table45 builds
its valve variant). The controller's model is the same plant object family; its rigid-body
feedforward (hydro_dynamics PlatformFeedforward) knows nothing of friction; k1, k2 are calibrated on
the friction plant's legs (:mod:`hydro_control.calibration`) as an engineer would on the rig.

Trajectory ``multisine``: persistently exciting sines in (z, α, β) at 0.2, 0.4, 0.6, 0.8 Hz (one
common period of 5 s, so every window of 5 s sees the same motion), amplitudes chosen so the legs
need ≤ ≈ 0.1 m/s — platform3's YAML valves give ≈ 0.18 m/s at 10 V without load, and saturate on
T1/T4 (thesis_table45) — so the valves follow and the error is the friction's, not saturation's.

Runs (plant 1 ms, controller 1 ms), ``DURATION`` s each (``--short``: 10 s = two periods):
plain computed force (2.60 with the calibrated k1, k2 and the rigid feedforward), the adaptive law
with Γ = 0 (θ̂ ≡ 0: the same orifice valve inversion, no friction — so the adaptation's own share
of the improvement is visible), and the adaptive computed force from θ̂(0) = 0. Reported: the estimates θ̂ = [F_c, F_v, F_s − F_c]
per leg at the end beside the plant's values, IAE per cylinder over the first and the last window
(5 s, one period) for both controllers, metrics.json, table.md and PNGs (estimates vs time with
the true values; cylinder errors).
"""
from __future__ import annotations

import json
import math
import pathlib
import time

import numpy as np

from hydro_common.plotting import pyplot
from hydro_sim.model import load_model, variant_description
from hydro_sim.plant import load_plant

from . import progress, write_series
from ..adaptive import plant_friction_parameters
from ..calibration import calibrate
from ..computed_force import PlatformFeedforward
from ..metrics import tracking_metrics
from ..registry import load_gains, make_controller
from ..runner import run_closed_loop

NAME = "adaptive"
DESCRIPTION = "thesis ch. 6: adaptive computed force on platform3 with unknown leg friction; estimates vs truth, IAE before/after"

FRICTION = {"coulomb": 80.0, "static": 80.0, "stribeck_velocity": 0.01, "viscous": 1500.0}
Q0 = (0.65, 0.0, 0.0)
# (joint, amplitude, frequency Hz, phase rad): z in m, α, β in rad
MULTISINE = ((0, 0.025, 0.2, 0.0), (0, 0.006, 0.8, 1.0), (1, 0.035, 0.4, 0.0), (1, 0.01, 0.8, 2.0),
             (2, 0.035, 0.6, 0.5), (2, 0.012, 0.2, 1.5))
PERIOD = 5.0
DURATION, SHORT_DURATION = 60.0, 10.0
WINDOW = PERIOD
NO_ADAPTATION = {"gamma_coulomb": 0.0, "gamma_viscous": 0.0, "gamma_stribeck": 0.0}
#: run key → (registry name, gain overrides)
RUNS = {"computed_force": ("computed_force", {}),
        "orifice_no_adaptation": ("adaptive_computed_force", NO_ADAPTATION),
        "adaptive_computed_force": ("adaptive_computed_force", {})}
CONTROLLERS = tuple(RUNS)
LABELS = {"computed_force": "computed force (2.60, calibrated k1, k2; rigid F_ff)",
          "orifice_no_adaptation": "same law as adaptive, Γ = 0 (θ̂ = 0: rigid F_ff, orifice inversion)",
          "adaptive_computed_force": "adaptive computed force (θ̂(0) = 0)"}


def make_plant(friction=None, q0=Q0, name="platform3-friction"):
    """platform3 from its YAML with every leg's actuator friction set to ``friction`` (default
    FRICTION); friction=False: platform3 as it stands."""
    return load_plant(plant_description(friction, name), initial=q0)


def make_model(friction=None, q0=Q0, name="platform3-friction"):
    """The model of :func:`make_plant`'s plant (hydro_sim.model.load_model): what the controllers,
    the calibration and the feedforward get."""
    return load_model(plant_description(friction, name), initial=q0)


def plant_description(friction=None, name="platform3-friction"):
    """The robot argument of :func:`make_plant`: "platform3", or its (path, description) with the
    legs' friction set."""

    if friction is False:
        return "platform3"

    def set_friction(leg, spec):
        spec["friction"] = dict(FRICTION if friction is None else friction)
    return variant_description("platform3", set_friction, name)


def multisine(components=MULTISINE, q0=Q0):
    """t → rows (q, q̇, q̈, q⃛) × 3 of q0 + Σ a·sin(2πf·t + φ) − a·sin φ (starts at q0)."""
    q0 = np.asarray(q0, dtype=float)

    def ref(t):
        rows = np.zeros((4, 3))
        rows[0] = q0
        for j, a, f, ph in components:
            w = 2 * math.pi * f
            s, c = math.sin(w * t + ph), math.cos(w * t + ph)
            rows[0, j] += a * (s - math.sin(ph))
            rows[1, j] += a * w * c
            rows[2, j] -= a * w * w * s
            rows[3, j] -= a * w ** 3 * c
        return rows
    return ref


class Recorder:
    """A controller proxy for run_closed_loop that logs θ̂ after every update."""

    def __init__(self, controller):
        self.controller, self.theta, self.t = controller, [], []

    def update(self, m, ref, ff):
        out = self.controller.update(m, ref, ff)
        if hasattr(self.controller, "theta"):
            self.theta.append(self.controller.theta.copy())
            self.t.append(m.t)
        return out


def window_iae(log, t0, t1):
    """IAE per cylinder (m·s) over t0 ≤ t < t1."""
    t = log["t"]
    keep = (t >= t0 - 1e-9) & (t < t1 - 1e-9)
    dt = t[1] - t[0]
    return (np.abs(log["length"][keep] - log["length_ref"][keep]).sum(axis=0) * dt).tolist()


def run_one(key, duration, model, calibration, gains=None, plant=None, every=1):
    """One closed-loop run of RUNS[key] (gains overriding) → (metrics dict, log, recorder)."""

    name, overrides = RUNS[key]
    plant = plant if plant is not None else make_plant()
    merged = dict(load_gains(name, robot="platform3"), **overrides, **(gains or {}))
    controller = make_controller(name, model, merged, dt=every * plant.dt, calibration=calibration)
    rec = Recorder(controller)
    ref = multisine()
    steps = int(round(duration / plant.dt))
    t0 = time.perf_counter()
    log = run_closed_loop(plant, rec, ref, steps, feedforward=PlatformFeedforward(model), every=every)
    wall = time.perf_counter() - t0
    rates = np.array([model.actuator_lengths(ref(t)[0], ref(t)[1])[1] for t in log["t"]])
    m = tracking_metrics(log["t"], log["length"], log["length_ref"], rates, log["volts"], plant.hyd.input_range)
    window = min(WINDOW, duration / 2)
    truth = plant_friction_parameters(plant)
    r = {"controller": name, "run": key, "label": LABELS[key], "trajectory": "multisine", "plant": "platform3-friction", "friction": FRICTION,
         "control_period_ms": every * plant.dt * 1e3, "duration_s": duration,
         "iae": m["iae"], "rms": m["rms"], "max_error": m["max_error"], "rho": m["rho"],
         "saturation_fraction": m["saturation_fraction"],
         "window_s": window,
         "iae_first_window_mm_s": [1e3 * x for x in window_iae(log, 0.0, window)],
         "iae_last_window_mm_s": [1e3 * x for x in window_iae(log, duration - window, duration)],
         "max_leg_rate_m_s": float(np.abs(rates).max()),
         "true_theta": truth.tolist(),
         "k1": np.atleast_1d(controller.gains["k1"]).tolist(), "k2": np.atleast_1d(controller.gains["k2"]).tolist(),
         "wall_time": wall,
         "units": {"iae": "m·s", "rms": "m", "max_error": "m", "rho": "s", "theta": "[N, N·s/m, N]"}}
    if rec.theta:
        th = np.asarray(rec.theta)
        r["final_theta"] = th[-1].tolist()
        r["theta_relative_error"] = (np.abs(th[-1, :, :2] - truth[:, :2]) / truth[:, :2]).tolist()
        r["theta_mean_last_window"] = th[np.asarray(rec.t) >= duration - window].mean(axis=0).tolist()
    return r, log, rec


def run(out: pathlib.Path, short: bool = False) -> list[dict]:

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    duration = SHORT_DURATION if short else DURATION
    model = make_model()
    cal = calibrate(model)
    runs, logs, recs = [], {}, {}
    for i, key in enumerate(CONTROLLERS):
        progress(i, len(CONTROLLERS), key)
        r, log, rec = run_one(key, duration, model, cal)
        runs.append(r)
        logs[key], recs[key] = log, rec
        write_series(out / "series" / f"{key}.csv", log)
    progress(len(CONTROLLERS), len(CONTROLLERS), "done")
    (out / "metrics.json").write_text(json.dumps(runs, indent=1))
    (out / "table.md").write_text(table(runs, duration))
    plots(out, logs, recs, runs)
    return runs


def table(runs, duration) -> str:
    by = {r["run"]: r for r in runs}
    a = by["adaptive_computed_force"]
    truth, final = np.asarray(a["true_theta"]), np.asarray(a["final_theta"])
    lines = [f"# adaptive — adaptive computed force on platform3 with unknown leg friction ({duration:g} s)", "",
             f"Plant friction per leg: Coulomb {FRICTION['coulomb']:g} N, static {FRICTION['static']:g} N, "
             f"viscous {FRICTION['viscous']:g} N·s/m; the controllers' feedforward is rigid-body only; "
             f"max leg rate of the reference {a['max_leg_rate_m_s'] * 1e3:.0f} mm/s. The thesis has no numbers "
             "(ch. 6 was not implemented).", "",
             "## Estimates at the end vs the plant's values", "",
             "| leg | F_c est / true (N) | F_v est / true (N·s/m) | F_s − F_c est / true (N) |", "|---|---|---|---|"]
    for i in range(len(truth)):
        lines.append(f"| {i + 1} | {final[i, 0]:.1f} / {truth[i, 0]:.1f} | {final[i, 1]:.0f} / {truth[i, 1]:.0f} | "
                     f"{final[i, 2]:.1f} / {truth[i, 2]:.1f} |")
    lines += ["", f"## IAE per cylinder (mm·s), first vs last window ({a['window_s']:g} s)", "",
              "| controller | IAE first window 1 / 2 / 3 | IAE last window 1 / 2 / 3 | Σ last / Σ first | saturated |",
              "|---|---|---|---|---|"]
    for r in runs:
        f, l_ = r["iae_first_window_mm_s"], r["iae_last_window_mm_s"]
        lines.append(f"| {r['label']} | " + " / ".join(f"{x:.2f}" for x in f) + " | "
                     + " / ".join(f"{x:.2f}" for x in l_) + f" | {sum(l_) / sum(f):.2f} | "
                     f"{100 * np.mean(r['saturation_fraction']):.1f} % |")
    last = {k: sum(v["iae_last_window_mm_s"]) for k, v in by.items()}
    lines += ["", f"Last window: ΣIAE adaptive / ΣIAE computed force = {last['adaptive_computed_force'] / last['computed_force']:.2f}; "
              f"adaptive / the same law without adaptation = {last['adaptive_computed_force'] / last['orifice_no_adaptation']:.2f} "
              "(the first ratio also contains the better valve model, the second is the adaptation's own share).", "",
              "Relative error of the final estimates (F_c, F_v per leg): "
              + "; ".join(f"leg {i + 1}: {100 * e[0]:.0f} %, {100 * e[1]:.0f} %" for i, e in enumerate(a["theta_relative_error"]))
              + ". The Stribeck amplitude is not adapted by default (γ = 0, the plant has none)."]
    return "\n".join(lines) + "\n"


def plots(out, logs, recs, runs):
    plt = pyplot()
    rec = recs["adaptive_computed_force"]
    truth = np.asarray([r for r in runs if r["run"] == "adaptive_computed_force"][0]["true_theta"])
    th, t = np.asarray(rec.theta), np.asarray(rec.t)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    names = ("F_c (N)", "F_v (N·s/m)", "F_s − F_c (N)")
    for j in range(3):
        for i in range(th.shape[1]):
            line, = axes[j].plot(t, th[:, i, j], lw=0.9, label=f"leg {i + 1} estimate")
            axes[j].axhline(truth[i, j], color=line.get_color(), ls="--", lw=1.0)
        axes[j].set_ylabel(names[j])
    axes[0].legend(fontsize=7, loc="lower right")
    axes[0].set_title("adaptive computed force: estimates (solid) vs the plant's values (dashed)")
    axes[2].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out / "estimates.png", dpi=90)
    plt.close(fig)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for name, log in logs.items():
        for i in range(3):
            axes[i].plot(log["t"], 1e3 * (log["length"][:, i] - log["length_ref"][:, i]), lw=0.8, label=LABELS[name])
            axes[i].set_ylabel(f"cyl {i + 1} error (mm)")
    axes[0].legend(fontsize=7, loc="upper right")
    axes[2].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out / "errors.png", dpi=90)
    plt.close(fig)
