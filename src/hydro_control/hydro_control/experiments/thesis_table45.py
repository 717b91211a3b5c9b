"""thesis-table45 — seed 001 ch. 4: velocity, velocity + computed force, velocity + MCCPM and computed
force + MCCPM on the platform with the 38.5 kg load over T1–T4, and the fifth trajectory ``surface``
(the §3.3 machining path over a bicubic Hermite surface) with the ch. 6 milling force as a load
disturbance no controller knows (hydro_dynamics.milling.MillingLoad, ASSUMED cutting data; the
thesis has no numbers for it); IAE per cylinder (mm·s) beside Table 4.5, and the contour error.
No rclpy.

Setup: ``platform3`` (its YAML payload, 38.5 kg), plant period 1 ms, the controller updated every
10 ms (the thesis' sampling, ``every=10``) and every 1 ms; k1, k2 calibrated on the plant's legs
(:mod:`hydro_control.calibration`), K_p = 20, the MCCPM gains of config/controllers/mccpm.yaml. The
run length of the thesis' experiments is not given; we run 10 s (T2/T3's z ramp then spans
600–700 mm) from rest at the reference's initial pose.

Plant variants: ``platform3`` as its YAML stands, and ``platform3-thesis-valves`` with the (ASSUMED)
valve rated flow scaled so the calibrated no-load k1 matches the thesis' measured ≈ 0.02 V/(mm/s)
(≈ 500 mm/s at 10 V). T1 and T4 need ≈ 0.32 m/s of leg rate; the YAML valves give ≈ 0.18 m/s at
10 V, so on platform3 as it stands T1/T4 saturate most of the time whatever the controller does —
the variant asks what the controllers do where the valves can follow, as on the thesis' rig.

Contour error: the distance of the actual leg-length point P_a(t) from the desired path {P_d(s)}
(projection onto the polyline of the reference sampled at 1 ms, searched within ±0.3 s), i.e. the
geometric quantity MCCPM's E_r (eq. 3.4) approximates; reported as its integral (mm·s), RMS and max.

Table 4.5(a) (experiment 1: velocity vs velocity + computed force) did not survive in the seed's
text; only Table 4.5(b) (velocity + MCCPM vs velocity + computed force + MCCPM) has numbers.
"""
from __future__ import annotations

import fnmatch
import json
import pathlib
import time

import numpy as np

from hydro_common.plotting import pyplot
from hydro_dynamics.parallel import platform_trajectory
from hydro_sim.mismatch import describe, machine_description, parse
from hydro_sim.model import load_model, variant_description
from hydro_sim.plant import load_plant

from . import progress, write_series
from ..calibration import calibrate, comparison_table
from ..metrics import tracking_metrics
from ..registry import load_gains
from ..runner import load_machine, run_in_process, RunSpec

NAME = "thesis-table45"
DESCRIPTION = "seed 001 Table 4.5: velocity / computed force / MCCPM on platform3 (38.5 kg), T1–T4, IAE per cylinder"

STRATEGIES = ("velocity", "computed_force", "velocity+mccpm", "computed_force+mccpm")
LABELS = {"velocity": "velocity", "computed_force": "velocity + computed force",
          "velocity+mccpm": "velocity + MCCPM", "computed_force+mccpm": "velocity + computed force + MCCPM"}
#: T3 is not run: it is the same trajectory as T2 in the surviving text (docs/EQUATIONS.md, "T2 and T3")
TRAJECTORIES = ("T1", "T2", "T4", "surface")
#: the machining path carries the ch. 6 milling force as a load disturbance (hydro_sim.disturbances)
DISTURBANCE = {"surface": "milling"}
# Table 4.5(b), IAE mm·s per cylinder 1/2/3, by the THESIS' trajectory number
THESIS_ROWS = {
    ("velocity+mccpm", 1): (71.9277, 144.0352, 64.3222),
    ("computed_force+mccpm", 1): (33.8746, 33.7042, 41.3258),
    ("velocity+mccpm", 2): (82.0107, 182.5960, 88.5417),
    ("computed_force+mccpm", 2): (75.8850, 74.4454, 78.5547),
    ("velocity+mccpm", 3): (43.2597, 34.4584, 24.5886),
    ("computed_force+mccpm", 3): (28.2688, 36.7982, 45.8500),
    ("velocity+mccpm", 4): (183.4489, 181.3060, 91.3014),
    ("computed_force+mccpm", 4): (74.4102, 89.7602, 81.6863),
}
#: our trajectory → the thesis' chapter-4 trajectory number whose Table 4.5 row it is (the
#: captions' off-by-one reading, docs/EQUATIONS.md "T2 and T3"): our T1 (the circle z = 650 mm,
#: π/15, 1.2π — ch. 2's Trajectory 1) is Fig. 4.7(b)'s "Trajectory 2"; our T2 (ramp + slow β sine,
#: ch. 2's Trajectory 2) is Fig. 4.6(c)'s "Trajectory 3"; T4 is T4. The thesis' Trajectory 1
#: did not survive (Table 4.4 is lost).
THESIS_NUMBER = {"T1": 2, "T2": 3, "T4": 4}
THESIS = {(strategy, ours): THESIS_ROWS[(strategy, number)]
          for ours, number in THESIS_NUMBER.items() for strategy in ("velocity+mccpm", "computed_force+mccpm")}
THESIS_K1_MM = 0.02                 # V/(mm/s), the rig's k1 (mean of 0.0206, 0.0191, 0.0202)
DURATION, SHORT_DURATION = 10.0, 2.0
CONTOUR_WINDOW = 0.3                # s: the desired-path search window of the contour error


# -- plants -----------------------------------------------------------------------------------------
def make_plant(variant: str = "platform3", q0=(0.65, 0.0, 0.0), valve_scale: float | None = None):
    """platform3 from its YAML, or with every leg's valve rated flow × valve_scale."""
    return load_plant(robot_argument(variant, valve_scale), initial=q0)


def make_model(variant: str = "platform3", q0=(0.65, 0.0, 0.0), valve_scale: float | None = None):
    """The nominal model of :func:`make_plant`'s plant (hydro_sim.model.load_model): what the
    controllers, the calibration's grid and the metrics get."""
    return load_model(robot_argument(variant, valve_scale), initial=q0)


def reference_function(name: str):

    def ref(t):
        return np.vstack([r[0] for r in platform_trajectory(name, t)])
    return ref


# -- contour error ----------------------------------------------------------------------------------
def contour_distance(actual, desired, dt, window=CONTOUR_WINDOW):
    """Per sample: distance of actual[k] from the polyline desired[k−w … k+w] (w = window/dt)."""
    actual, desired = np.asarray(actual, float), np.asarray(desired, float)
    n, w = len(actual), max(1, int(round(window / dt)))
    a, b = desired[:-1], desired[1:]
    seg = b - a
    seg2 = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-30)
    out = np.empty(n)
    for k in range(n):
        lo, hi = max(0, k - w), min(n - 1, k + w)
        if hi <= lo:
            out[k] = np.linalg.norm(actual[k] - desired[k])
            continue
        d = actual[k] - a[lo:hi]
        s = np.clip(np.einsum("ij,ij->i", d, seg[lo:hi]) / seg2[lo:hi], 0.0, 1.0)
        r = d - s[:, None] * seg[lo:hi]
        out[k] = np.sqrt(np.einsum("ij,ij->i", r, r).min())
    return out


# -- one run --------------------------------------------------------------------------------------
def robot_argument(variant: str = "platform3", valve_scale: float | None = None):
    """The RunSpec ``robot`` of a plant variant: the name, or the (path, description) pair."""
    if valve_scale is None:
        return "platform3"

    def scale_valve(leg, spec):
        spec["valve"]["rated_flow"] = float(spec["valve"]["rated_flow"]) * valve_scale
    return variant_description("platform3", scale_valve, variant)


def machine_of(variant="platform3", valve_scale=None, mismatch=None):
    """(path, description) of the machine of a plant variant: the variant with ``mismatch`` applied."""
    return machine_description(robot_argument(variant, valve_scale) if valve_scale is not None else variant, mismatch)


def run_spec(strategy, trajectory, every, duration, variant="platform3", valve_scale=None, calibration=None,
             model=None, dt=1e-3, mismatch=None, sensors="ideal", seed=0):
    """The :class:`hydro_control.runner.RunSpec` of one run: the strategy's gains files with k1, k2
    from ``calibration`` (identified on the machine: the plant variant with ``mismatch``, through its
    ``sensors``), from rest at the reference's start."""

    q0 = reference_function(trajectory)(0.0)[0]
    model = model if model is not None else make_model(variant, q0, valve_scale)
    if calibration is None:
        calibration = calibrate(model, machine=machine_of(variant, valve_scale, mismatch), sensors=sensors)
    gains = load_gains(strategy, model=model, calibration=calibration)
    return RunSpec(robot=robot_argument(variant, valve_scale), controller=strategy, gains=gains,
                   trajectory=trajectory, steps=int(round(duration / dt)), initial=tuple(float(x) for x in q0),
                   every=every, dt=dt, disturbance=DISTURBANCE.get(trajectory), mismatch=mismatch or None,
                   sensors=sensors or "ideal", seed=int(seed))


def run_one(strategy, trajectory, every, duration, variant="platform3", valve_scale=None, calibration=None,
            model=None, transport=None, mismatch=None, sensors="ideal", seed=0):
    """One run (metrics, log). ``transport(spec, plant, model) -> log``: in-process by default
    (:func:`hydro_control.runner.run_in_process`); ``hydro experiment --transport dds`` passes the
    four-process one (hydro_bringup.transport.run_dds)."""

    ref = reference_function(trajectory)
    q0 = ref(0.0)[0]
    model = model if model is not None else make_model(variant, q0, valve_scale)
    spec = run_spec(strategy, trajectory, every, duration, variant, valve_scale, calibration, model,
                    mismatch=mismatch, sensors=sensors, seed=seed)
    machine = load_machine(spec) if transport is None else None
    t0 = time.perf_counter()
    log = (transport or run_in_process)(spec, machine, model)
    wall = time.perf_counter() - t0
    rates = np.array([model.actuator_lengths(q, qd)[1] for q, qd in
                      zip(log["q_ref"], [ref(t)[1] for t in log["t"]])])
    # the machine's true cylinder lengths (the ground truth; with ideal sensors the measured ones)
    m = tracking_metrics(log["t"], log["length_true"], log["length_ref"], rates, log["volts"], model.hyd.input_range,
                         kinds=["prismatic"] * 3)
    contour = contour_distance(log["length_true"], log["length_ref"], model.dt)
    run = {"controller": strategy, "trajectory": trajectory, "plant": variant, "disturbance": spec.disturbance,
           "mismatch": describe(parse(mismatch)), "sensors": sensors or "ideal", "seed": int(seed),
           "control_period_ms": every * model.dt * 1e3, "duration_s": duration,
           "iae": m["iae"], "rms": m["rms"], "max_error": m["max_error"], "rho": m["rho"],
           "rho_settled": m["rho_settled"]["prismatic"], "settle_s": m["settle_s"],
           "saturation_fraction": m["saturation_fraction"],
           "iae_mm_s": [1e3 * x for x in m["iae"]],
           "contour_iae_mm_s": float(1e3 * contour.sum() * model.dt),
           "contour_rms_mm": float(1e3 * np.sqrt(np.mean(contour ** 2))),
           "contour_max_mm": float(1e3 * contour.max()),
           "thesis_iae_mm_s": list(THESIS.get((strategy, trajectory), ())) or None,
           "thesis_trajectory": THESIS_NUMBER.get(trajectory),
           "k1": np.atleast_1d(spec.gains["k1"]).tolist(),
           "k2": np.atleast_1d(spec.gains.get("k2", 0.0)).tolist(),
           "wall_time": wall, "transport": "in-process" if transport is None else getattr(transport, "name", "custom"),
           "units": {"iae": "m·s", "rms": "m", "max_error": "m", "rho": "s", "rho_settled": "m per m/s",
                     "iae_mm_s": "mm·s"}}
    return run, log


def run(out: pathlib.Path, short: bool = False, transport=None, only: str | None = None, mismatch=None,
        sensors: str | None = None, seed: int = 0) -> list[dict]:
    """All runs (``short``: T1 only, 2 s). ``only``: a glob over the run labels
    ``<plant>/<T>/<Ts ms>/<controller>`` (e.g. ``'platform3/T1/10/*mccpm'``; matching none is a
    LookupError listing them). ``mismatch`` (hydro_sim.mismatch) and ``sensors`` (a set of
    platform3.yaml, e.g. ``rig``): the realistic rig — the machine differs from the model the
    controllers get, k1/k2 are calibrated on the machine through its sensors, the metrics are of
    the machine's true lengths. Each run's time series goes to ``out/series/<label>.csv``."""


    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sensors = sensors or "ideal"
    duration = SHORT_DURATION if short else DURATION
    trajectories = ("T1",) if short else TRAJECTORIES
    base = make_model("platform3")
    # the variant is a design of the model (valves sized so the nominal k1 is the rig's), so its
    # scale comes from the nominal calibration; the gains then come from the machine's
    scale = float(np.mean(calibrate(base)["k1"])) / 1000.0 / THESIS_K1_MM      # our k1 / the rig's (V/(mm/s))
    models = {}
    for variant, vs in (("platform3", None), ("platform3-thesis-valves", scale)):
        model = base if vs is None else make_model(variant, valve_scale=vs)
        models[variant] = (model, calibrate(model, machine=machine_of(variant, vs, mismatch), sensors=sensors), vs)
    cal_tables = {v: comparison_table(m[1]) for v, m in models.items()}
    plan = [(v, tr, every, strat) for v in models for tr in trajectories for every in (10, 1) for strat in STRATEGIES]
    labels = [f"{p[0]}/{p[1]}/{p[2]}/{p[3]}" for p in plan]
    if only:
        plan = [p for p, label in zip(plan, labels) if fnmatch.fnmatch(label, only)]
        if not plan:
            raise LookupError(f"--only {only!r} matches no run; the runs are:\n  " + "\n  ".join(labels))
    runs, logs = [], {}
    started = time.perf_counter()
    for i, (variant, traj, every, strat) in enumerate(plan):
        progress(i, len(plan), f"{variant} {traj} {every} ms {strat}", started)
        model, cal, scale = models[variant]
        r, log = run_one(strat, traj, every, duration, variant, scale, cal, model, transport, mismatch, sensors, seed)
        if scale is not None:
            r["valve_rated_flow_scale"] = scale
        runs.append(r)
        logs[(variant, traj, every, strat)] = log
        write_series(out / "series" / f"{variant}_{traj}_{every}ms_{strat.replace('+', '_')}.csv", log)
    progress(len(plan), len(plan), "done", started)
    (out / "metrics.json").write_text(json.dumps(runs, indent=1))
    md = table(runs, cal_tables, duration)
    (out / "table.md").write_text(md)
    plots(out, logs, trajectories)
    return runs


def table(runs, cal_tables, duration) -> str:
    rig = f"mismatch {runs[0]['mismatch']}, sensors {runs[0]['sensors']}" if runs else ""
    lines = [f"# thesis-table45 — seed 001 Table 4.5 on the simulated platform ({duration:g} s per run; {rig})", ""]
    for variant, t in cal_tables.items():
        lines += [f"## Calibrated k1, k2 ({variant}) beside the thesis' measured values", "", t, ""]
    lines += ["## IAE per cylinder (mm·s), contour error, valve saturation", "",
              "The thesis column is Table 4.5(b)'s row of the thesis' trajectory number in brackets "
              "(our T1 = its Trajectory 2, our T2 = its 3: docs/EQUATIONS.md); ratio = ours / the rig's per cylinder.", "",
              "| plant | T | Ts ms | controller | IAE cyl 1 / 2 / 3 | thesis 4.5(b) | ratio ours/rig | contour ∫ mm·s | contour max mm | ρ | saturated |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        th = r["thesis_iae_mm_s"]
        ratio = " / ".join(f"{a / b:.2f}" for a, b in zip(r["iae_mm_s"], th)) if th else "—"
        th = f"[{r.get('thesis_trajectory')}] " + " / ".join(f"{x:.2f}" for x in th) if th else "—"
        rho = r.get("rho_settled", r["rho"])
        lines.append(f"| {r['plant']} | {r['trajectory']} | {r['control_period_ms']:g} | {LABELS[r['controller']]} | "
                     + " / ".join(f"{x:.2f}" for x in r["iae_mm_s"]) + f" | {th} | {ratio} | {r['contour_iae_mm_s']:.2f} | "
                     f"{r['contour_max_mm']:.2f} | {rho:.2e} | {100 * np.mean(r['saturation_fraction']):.0f} % |")
    lines += ["", "## The thesis' claims", ""]
    lines += claims(runs)
    return "\n".join(lines) + "\n"


def claims(runs) -> list[str]:
    """Computed force vs without (IAE summed over cylinders), MCCPM vs without (contour ∫)."""
    by = {(r["plant"], r["trajectory"], r["control_period_ms"], r["controller"]): r for r in runs}
    out = ["| plant | T | Ts ms | ΣIAE velocity → + computed force | ΣIAE vel+MCCPM → CF+MCCPM | contour ∫ velocity → + MCCPM | contour ∫ CF → CF + MCCPM |",
           "|---|---|---|---|---|---|---|"]
    keys = sorted({k[:3] for k in by})
    held = []
    for k in keys:
        g = {s: by.get(k + (s,)) for s in STRATEGIES}
        if any(v is None for v in g.values()):
            continue
        s = {n: sum(v["iae_mm_s"]) for n, v in g.items()}
        c = {n: v["contour_iae_mm_s"] for n, v in g.items()}

        def ch(a, b):
            return f"{a:.1f} → {b:.1f} ({100 * (b - a) / a:+.0f} %)" if a > 0 else f"{a:.1f} → {b:.1f}"
        out.append(f"| {k[0]} | {k[1]} | {k[2]:g} | {ch(s['velocity'], s['computed_force'])} | "
                   f"{ch(s['velocity+mccpm'], s['computed_force+mccpm'])} | {ch(c['velocity'], c['velocity+mccpm'])} | "
                   f"{ch(c['computed_force'], c['computed_force+mccpm'])} |")
        held.append((s["computed_force"] < s["velocity"], s["computed_force+mccpm"] < s["velocity+mccpm"],
                     c["velocity+mccpm"] < c["velocity"], c["computed_force+mccpm"] < c["computed_force"]))
    if held:
        names = ("computed force lowers the summed IAE of velocity control (thesis Table 4.5(a), §4.6)",
                 "computed force lowers the summed IAE of velocity + MCCPM (Table 4.5(b))",
                 "MCCPM lowers the contour error of velocity control (ch. 3)",
                 "MCCPM lowers the contour error of computed force (ch. 3)")
        out += ["", "Which of the thesis' claims hold here (plant × trajectory × control period groups):", ""]
        for i, name in enumerate(names):
            n = sum(h[i] for h in held)
            out.append(f"- {name}: {'holds' if n == len(held) else 'holds in'} {n} of {len(held)}")
    return out


def plots(out, logs, trajectories):
    plt = pyplot()
    for variant in sorted({k[0] for k in logs}):
        for traj in trajectories:
            if not any((variant, traj, 10, strat) in logs for strat in STRATEGIES):
                continue                                  # not run (--only)
            fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
            first = True
            for strat in STRATEGIES:
                log = logs.get((variant, traj, 10, strat))
                if log is None:
                    continue
                t = log["t"]
                for i in range(3):
                    if first:
                        axes[i].plot(t, 1e3 * log["length_ref"][:, i], "k--", lw=1.2, label="reference")
                    axes[i].plot(t, 1e3 * log["length"][:, i], lw=0.9, label=LABELS[strat])
                    axes[i].set_ylabel(f"cylinder {i + 1} (mm)")
                axes[3].plot(t, 1e3 * contour_distance(log["length"], log["length_ref"], t[1] - t[0]), lw=0.9,
                             label=LABELS[strat])
                first = False
            axes[3].set_ylabel("contour error (mm)")
            axes[3].set_xlabel("t (s)")
            axes[0].legend(fontsize=7, loc="upper right")
            axes[0].set_title(f"{variant}, {traj}, 38.5 kg, Ts = 10 ms")
            fig.tight_layout()
            fig.savefig(out / f"{variant}_{traj}.png", dpi=90)
            plt.close(fig)
