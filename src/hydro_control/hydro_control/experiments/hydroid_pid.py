"""hydroid-pid — seed 002 (HYDROïD): PID position and force control of the servo cylinder on its
Table I bench (``hydroid_bench``: 20 kg, c = 3000 N·s/m, K = 1000 N/m, force through the spring),
with the seed's gains and then with gains tuned by relay feedback on the plant. No rclpy.

Runs (plant and controller at 1 ms, lockstep, in-process; the piston starts at rest at x = 10 mm,
spring force 10 N):

* position step +20 mm with the seed's simulation gains (K_p 0.4, K_i 0.08, K_d 1) and +30 mm with
  its bench gains (K_p 3.46, K_i 1.11);
* force step 10 → 30 N and a force sine 10 + 5·sin(2π·0.25 t) N with the simulation force gains
  (K_p 4.4, K_i 0.02) and with the bench force gains (K_p 22.5, K_i 0.0196);
* relay feedback (hydro_control.tuning) on position and on force → Tyreus–Luyben PI (and
  Ziegler–Nichols PID for comparison) → the same steps;
* a bumpless position → force switch.

Gain units: V per mm and V per N (hydro_control.pid's docstring: the only reading in which the seed's
numbers work on its own Table I bench). The seed gives figures, not numbers: its table column says
what the text claims for the run.
"""
from __future__ import annotations

import json
import pathlib
import time

import numpy as np

from hydro_common.plotting import pyplot
from hydro_sim.plant import load_plant

from ..metrics import tracking_metrics
from ..pid import PIDForce, PIDPosition
from ..registry import load_gains
from ..runner import run_closed_loop
from . import progress, write_series
from ..tuning import pid_from_ultimate, relay_experiment

NAME = "hydroid-pid"
DESCRIPTION = "seed 002: PID position (20 mm step) and force control on the HYDROïD bench, seed gains vs relay-tuned"

ROBOT = "hydroid_bench"
DT = 1e-3
T_STEP = 0.1                 # s: when the step is applied
# what the seed says of each run (Fig. 10, 12, 17, 18; no numbers are printed)
SEED = {
    "position-sim": "Fig. 10: 20 mm step 'tracked with minimum errors' (no numbers)",
    "position-bench": "Fig. 17 (hardware, 30 mm): 'no steady state error', 'a small delay'",
    "force-sim": "Fig. 12: force tracked (no numbers)",
    "force-bench": "Fig. 18 (hardware, 4 kg on a pulley track, no spring): 'no steady state error', "
                   "a short overshoot when the current flips",
}


def make_plant():
    return load_plant(ROBOT, dt=DT)


def step_metrics(t, y, y0, target, t_step=T_STEP, band=0.02) -> dict:
    """Rise time (10 → 90 % of the step, interpolated), overshoot (% of the step), steady-state
    error (target − mean of the last 10 % of the run, in y's units) and the 2 % settling time."""
    t, y = np.asarray(t), np.asarray(y)
    after = t >= t_step
    ta, ya = t[after], y[after]
    size = target - y0
    s = np.sign(size) if size != 0 else 1.0
    frac = s * (ya - y0) / abs(size)

    def crossing(level):
        idx = np.flatnonzero(frac >= level)
        if idx.size == 0:
            return float("nan")
        k = idx[0]
        if k == 0:
            return float(ta[0])
        return float(ta[k - 1] + (ta[k] - ta[k - 1]) * (level - frac[k - 1]) / (frac[k] - frac[k - 1]))

    tail = ya[int(0.9 * len(ya)):]
    outside = np.flatnonzero(np.abs(ya - target) > band * abs(size))
    settle = float(ta[outside[-1] + 1] - t_step) if outside.size and outside[-1] + 1 < len(ta) else (
        float("nan") if outside.size else 0.0)
    return {"rise_time": crossing(0.9) - crossing(0.1),
            "overshoot_percent": float(max(0.0, 100.0 * (s * (ya - target)).max() / abs(size))),
            "steady_state_error": float(target - tail.mean()),
            "settling_time_2pct": settle}


def _force(plant, log):
    return plant.spring * (log["q"][:, 0] - plant.spring_zero)


def run_position(label, gains, step, duration, plant=None):
    plant = plant or make_plant()
    x0 = float(plant.y[0])
    ctrl = PIDPosition(plant.model, gains, dt=DT)

    def reference(t):
        return np.array([[x0 + (step if t >= T_STEP else 0.0)], [0.0], [0.0]])
    start = time.perf_counter()
    log = run_closed_loop(plant, ctrl, reference, int(round(duration / DT)))
    wall = time.perf_counter() - start
    m = tracking_metrics(log["t"], log["length"], log["length_ref"], log["qd"], log["volts"], plant.hyd.input_range)
    sm = step_metrics(log["t"], 1e3 * log["length"][:, 0], 1e3 * x0, 1e3 * (x0 + step))
    run = {"controller": "pid_position", "run": label, "trajectory": f"step {1e3 * step:g} mm",
           "gains": _plain(ctrl.gains), **m, **sm, "max_volts": float(np.abs(log["volts"]).max()),
           "wall_time": wall, "seed": SEED.get(label.split(" ")[0], ""),
           "units": {"iae": "m·s", "rms": "m", "max_error": "m", "rho": "s", "rise_time": "s",
                     "steady_state_error": "mm", "settling_time_2pct": "s"}}
    return run, log


def run_force(label, gains, reference_kind, duration, plant=None):
    plant = plant or make_plant()
    x0 = float(plant.y[0])
    f0 = plant.spring * (x0 - plant.spring_zero)
    if reference_kind == "step":
        target = lambda t: 30.0 if t >= T_STEP else f0            # noqa: E731
        trajectory = f"force step {f0:g} → 30 N"
    else:
        # from the start force, peak rate 2π·0.25·5 ≈ 7.9 N/s ≈ 4 V (the valve gives ≈ 30 N/s at 15 V)
        target = lambda t: f0 + 5.0 * np.sin(2 * np.pi * 0.25 * t)   # noqa: E731
        trajectory = f"force sine {f0:g} ± 5 N, 0.25 Hz"
    ctrl = PIDForce(plant.model, gains, dt=DT, target=target)
    hold = np.array([[x0], [0.0], [0.0]])
    start = time.perf_counter()
    log = run_closed_loop(plant, ctrl, lambda t: hold, int(round(duration / DT)))
    wall = time.perf_counter() - start
    force = _force(plant, log)
    desired = np.array([target(t) for t in log["t"]])
    log["force"], log["force_ref"] = force, desired
    m = tracking_metrics(log["t"], force[:, None], desired[:, None], log["qd"], log["volts"], plant.hyd.input_range)
    run = {"controller": "pid_force", "run": label, "trajectory": trajectory, "gains": _plain(ctrl.gains), **m,
           "max_volts": float(np.abs(log["volts"]).max()), "wall_time": wall,
           "seed": SEED.get(label.split(" ")[0], ""),
           "units": {"iae": "N·s", "rms": "N", "max_error": "N", "rho": "N·s/m", "rise_time": "s",
                     "steady_state_error": "N", "settling_time_2pct": "s"}}
    if reference_kind == "step":
        run.update(step_metrics(log["t"], force, f0, 30.0))
    return run, log


def run_switch(duration, plant=None):
    """Position hold at 30 mm (after a 20 mm step), then at t_s a switch to force mode with a 40 N
    demand: the output jump at the switch against the largest step-to-step change elsewhere."""
    plant = plant or make_plant()
    x0 = float(plant.y[0])
    gains = {**load_gains("pid", "pid_position_bench"), **{k: v for k, v in load_gains("pid", "pid_force").items()
                                                    if k.startswith("force_")}}
    ctrl = PIDPosition(plant.model, gains, dt=DT)
    t_switch = 0.6 * duration
    ref = np.array([[x0 + 0.02], [0.0], [0.0]])
    steps = int(round(duration / DT))

    class Switching:
        def __init__(self):
            self.done = False

        def update(self, m, reference=None, feedforward=None):
            if not self.done and m.t >= t_switch - 1e-12:
                ctrl.switch_mode("force", 40.0)
                self.done = True
            return ctrl.update(m, reference, feedforward)
    log = run_closed_loop(plant, Switching(), lambda t: ref, steps)
    k = int(np.argmax(log["t"] >= t_switch - 1e-12))
    du = np.abs(np.diff(log["volts"][:, 0]))
    run = {"controller": "pid_position→pid_force", "run": "switch", "trajectory": "hold 30 mm, then 40 N",
           "switch_time": float(log["t"][k]), "output_jump_at_switch": float(du[k - 1]),
           "largest_output_change_after_switch": float(du[k:].max()),
           "force_at_end": float(_force(plant, log)[-1]), "seed": "§V-A: 'the control scheme needs to be "
           "dynamically changed between two operations' (no figure)"}
    log["force"] = _force(plant, log)
    return run, log


def _plain(gains):
    return {k: (np.asarray(v).tolist()) for k, v in gains.items()}


def run(out: pathlib.Path, short: bool = False) -> list[dict]:

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    long_, mid = (2.0, 1.2) if short else (20.0, 5.0)
    relay_time, relay_settle = (2.5, 1.0) if short else (6.0, 2.0)
    sim_pos, bench_pos = load_gains("pid", "pid_position"), load_gains("pid", "pid_position_bench")
    sim_force, bench_force = load_gains("pid", "pid_force"), load_gains("pid", "pid_force_bench")
    runs, logs, relays = [], {}, {}
    plan = 12
    i = 0

    def add(key, result):
        nonlocal i
        runs.append(result[0])
        logs[key] = result[1]
        write_series(out / "series" / f"{key}.csv", result[1])
        i += 1
        progress(i, plan, key)

    add("position-sim", run_position("position-sim", sim_pos, 0.020, long_))
    add("position-bench", run_position("position-bench gains", bench_pos, 0.030, mid))
    add("position-bench-20", run_position("position-bench gains", bench_pos, 0.020, mid))
    add("force-sim-step", run_force("force-sim", sim_force, "step", mid))
    add("force-sim-sine", run_force("force-sim", sim_force, "sine", mid))
    add("force-bench-step", run_force("force-bench gains", bench_force, "step", mid))
    # relay tuning, from the bench at rest
    tuned = {}
    for mode in ("position", "force"):
        plant = make_plant()
        r = relay_experiment(plant, mode=mode, relay=3.0, duration=relay_time, settle=relay_settle)
        relays[mode] = r
        tuned[mode] = {rule: pid_from_ultimate(r.ultimate_gain, r.ultimate_period, rule, kind, mode)
                       for rule, kind in (("tyreus-luyben", "pi"), ("zn", "pid"))}
        runs.append({"controller": "relay", "run": f"relay {mode}", "trajectory": f"relay ±{r.relay:g} V",
                     "ultimate_gain": r.ultimate_gain, "ultimate_period": r.ultimate_period,
                     "amplitude": r.amplitude, "periods": r.periods,
                     "tuned": {k: _plain(v) for k, v in tuned[mode].items()},
                     "units": {"ultimate_gain": "V/mm" if mode == "position" else "V/N", "ultimate_period": "s",
                               "amplitude": "mm" if mode == "position" else "N"},
                     "seed": "§V-A: gains 'using Ziegler Nichols tuning method' (no K_u, P_u given)"})
        i += 1
        progress(i, plan, f"relay {mode}")
    add("position-tl", run_position("tuned TL-PI", tuned["position"]["tyreus-luyben"], 0.020, mid))
    add("position-zn", run_position("tuned ZN-PID", tuned["position"]["zn"], 0.020, mid))
    add("force-tl-step", run_force("tuned TL-PI", {**sim_force, **tuned["force"]["tyreus-luyben"]}, "step", mid))
    add("switch", run_switch(2 * mid if not short else mid))
    progress(plan, plan, "done")
    (out / "metrics.json").write_text(json.dumps(runs, indent=1, default=float))
    (out / "table.md").write_text(table(runs, short))
    plots(out, logs, relays)
    return runs


def _f(x, fmt="{:.3g}"):
    return "–" if x is None or (isinstance(x, float) and not np.isfinite(x)) else fmt.format(x)


def table(runs, short=False) -> str:
    lines = [f"# hydroid-pid — seed 002 on the simulated Table I bench{' (short run)' if short else ''}", "",
             "Gains in V/mm (position) and V/N (force); 1 N of force error = 1 mm of position error on the",
             "K = 1000 N/m spring. Rise time 10–90 %, overshoot in % of the step, steady-state error = target −",
             "mean of the last 10 % of the run.", "",
             "| run | controller | reference | K_p | K_i | K_d | rise (s) | overshoot (%) | ss error | "
             "settling 2 % (s) | RMS error | saturation | seed says |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in runs:
        if r["controller"] not in ("pid_position", "pid_force"):
            continue
        mode = "position" if r["controller"] == "pid_position" else "force"
        g = r["gains"]
        unit = "mm" if mode == "position" else "N"
        rms = r["rms"][0] * (1e3 if mode == "position" else 1.0)
        lines.append(f"| {r['run']} | {r['controller']} | {r['trajectory']} | {_f(g[f'{mode}_kp'])} | "
                     f"{_f(g[f'{mode}_ki'])} | {_f(g[f'{mode}_kd'])} | {_f(r.get('rise_time'))} | "
                     f"{_f(r.get('overshoot_percent'), '{:.1f}')} | "
                     f"{_f(r.get('steady_state_error'), '{:.3f}')} {unit if 'steady_state_error' in r else ''} | "
                     f"{_f(r.get('settling_time_2pct'))} | {rms:.3g} {unit} | "
                     f"{100 * r['saturation_fraction'][0]:.0f} % | {r['seed']} |")
    lines += ["", "## Relay feedback (Åström–Hägglund) and the tuned gains", "",
              "| loop | relay d (V) | K_u | P_u (s) | amplitude | Tyreus–Luyben PI (K_p, K_i) | ZN PID (K_p, K_i, K_d) |",
              "|---|---:|---:|---:|---:|---|---|"]
    for r in runs:
        if r["controller"] != "relay":
            continue
        mode = r["run"].split()[1]
        tl, zn = r["tuned"]["tyreus-luyben"], r["tuned"]["zn"]
        lines.append(f"| {mode} | {r['trajectory'].split('±')[1]} | {r['ultimate_gain']:.3g} {r['units']['ultimate_gain']} | "
                     f"{r['ultimate_period']:.3f} | {r['amplitude']:.3g} {r['units']['amplitude']} | "
                     f"{tl[f'{mode}_kp']:.3g}, {tl[f'{mode}_ki']:.3g} | "
                     f"{zn[f'{mode}_kp']:.3g}, {zn[f'{mode}_ki']:.3g}, {zn[f'{mode}_kd']:.3g} |")
    for r in runs:
        if r["run"] == "switch":
            lines += ["", "## Bumpless position → force switch", "",
                      f"Switch at t = {r['switch_time']:.3f} s: output change at the switch "
                      f"{r['output_jump_at_switch']:.2e} V, largest step-to-step change after it "
                      f"{r['largest_output_change_after_switch']:.3g} V; force at the end {r['force_at_end']:.2f} N "
                      f"(demand 40 N)."]
    return "\n".join(lines) + "\n"


def plots(out, logs, relays):
    plt = pyplot()

    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=False)
    for key, style in (("position-sim", "-"), ("position-bench-20", "-"), ("position-tl", "-"), ("position-zn", "-")):
        if key in logs:
            log = logs[key]
            axes[0].plot(log["t"], 1e3 * log["length"][:, 0], style, lw=1, label=key)
            axes[1].plot(log["t"], log["volts"][:, 0], style, lw=0.8, label=key)
    if "position-sim" in logs:
        axes[0].plot(logs["position-sim"]["t"], 1e3 * logs["position-sim"]["length_ref"][:, 0], "k--", lw=1,
                     label="reference")
    axes[0].set_ylabel("piston x (mm)")
    axes[1].set_ylabel("valve (V)")
    axes[1].set_xlabel("t (s)")
    axes[0].legend(fontsize=7)
    axes[0].set_title("hydroid_bench: PID position, 20 mm step")
    fig.tight_layout()
    fig.savefig(out / "position.png", dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(9, 7))
    for ax, keys in ((axes[0], ("force-sim-step", "force-bench-step", "force-tl-step")), (axes[1], ("force-sim-sine",))):
        for key in keys:
            if key in logs:
                ax.plot(logs[key]["t"], logs[key]["force"], lw=1, label=key)
        if keys[0] in logs:
            ax.plot(logs[keys[0]]["t"], logs[keys[0]]["force_ref"], "k--", lw=1, label="reference")
        ax.set_ylabel("spring force (N)")
        ax.legend(fontsize=7)
    axes[1].set_xlabel("t (s)")
    axes[0].set_title("hydroid_bench: PID force")
    fig.tight_layout()
    fig.savefig(out / "force.png", dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(len(relays), 1, figsize=(9, 3 * len(relays)), squeeze=False)
    for ax, (mode, r) in zip(axes[:, 0], relays.items()):
        ax.plot(r.t, r.y - r.y[0], lw=1, label=f"{mode} − start ({'mm' if mode == 'position' else 'N'})")
        ax.plot(r.t, r.u / r.relay * r.amplitude, lw=0.6, label="relay (scaled)")
        ax.set_title(f"relay {mode}: K_u = {r.ultimate_gain:.3g}, P_u = {r.ultimate_period:.3f} s")
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out / "relay.png", dpi=90)
    plt.close(fig)

    if "switch" in logs:
        log = logs["switch"]
        fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        axes[0].plot(log["t"], log["force"], lw=1)
        axes[0].set_ylabel("spring force (N)")
        axes[1].plot(log["t"], log["volts"][:, 0], lw=1)
        axes[1].set_ylabel("valve (V)")
        axes[1].set_xlabel("t (s)")
        axes[0].set_title("bumpless switch: position hold → force 40 N")
        fig.tight_layout()
        fig.savefig(out / "switch.png", dpi=90)
        plt.close(fig)
