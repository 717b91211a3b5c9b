"""Experiment ``hdhsm-tracking`` (issue 11, item 3): hdhsm7 with its 3 t load (the fixed link L8 of
config/robots/hdhsm7.yaml) on the seed-000 drives, closed loop on the plant, and an
ideal-actuator run (the seed's RecurDyn check).

Runs (one metrics object each):

* ``ideal_actuator_open_loop`` / ``ideal_actuator`` — the inverse-dynamics torques
  τ = RNEA(q_d, q̇_d, q̈_d) of the drives fed straight into the rigid-body model (Pinocchio ABA on
  the robot model, no hydraulics), RK4 with τ at the stages; the second adds a vanishing stabiliser
  (:func:`ideal_actuator_run`) because the loaded arm is open-loop unstable. Goal: ≤ 1e-4 rad/m.
* ``backstepping`` — :class:`hydro_control.backstepping.BacksteppingController` with the gains of
  config/controllers/backstepping.yaml (section hdhsm7).
* ``pid_position`` — :class:`hydro_control.pid.PIDPosition` per actuator with the hdhsm7 gains of
  config/controllers/pid_position.yaml (K_p = k1·ω_c, K_i = K_p·ω_c/4, ω_c = 10 rad/s: the seed-002
  bench gains saturate every valve of this arm).
* ``computed_force`` — :class:`hydro_control.computed_force.ComputedForceControl` in actuator space
  with k1, k2 calibrated on each actuator's bench and the NERM feedforward
  (:func:`hydro_dynamics.feedforward.load_feedforward`) as F_L.

The drives' jerk q⃛_d (the backstepping law needs it) is ANALYTIC: the STEP cubic has constant
jerk −12·h1/(t1 − t0)³ inside (t0, t1) (one-sided at the ends: the Dirac parts of q⃛ at the
acceleration jumps are not representable and left out); through D2's triangle linkage by the chain
rule θ⃛ = (l⃛ − l‴(θ)θ̇³ − 3l″(θ)θ̇θ̈)/l′(θ) with l‴ from l² = a² + b² − 2ab cos φ.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from hydro_common.plotting import pyplot
from hydro_dynamics.feedforward import load_feedforward
from hydro_dynamics.robot import load_robot
from hydro_dynamics.trajectory import drive_trajectory
from hydro_sim.mismatch import describe, machine_description, parse
from hydro_sim.model import load_model
from hydro_sim.plant import load_plant
from hydro_sim.sensors import joint_kinds, Machine

from . import progress, write_series
from ..calibration import calibrate
from ..metrics import tracking_metrics
from ..registry import load_gains, make_controller
from ..runner import run_closed_loop

NAME = "hdhsm-tracking"
DESCRIPTION = "hdhsm7 + 3 t load on the seed-000 drives: PID, computed force + NERM, backstepping, ideal actuator"
ROBOT = "hdhsm7"
DRIVES = "seed000"


# -- reference ---------------------------------------------------------------------------------------
def drive_reference(robot, t):
    """(4, nq) rows q_d, q̇_d, q̈_d, q⃛_d of the seed-000 drives at time t (scalar)."""
    q, qd, qdd = (a[0] for a in drive_trajectory(robot, DRIVES, np.array([t])))
    return np.vstack([q, qd, qdd, drive_jerk(robot, t, q, qd, qdd)])


def drive_jerk(robot, t, q, qd, qdd):
    """Analytic q⃛_d of the drives (module docstring)."""
    spec = robot.description["drives"][DRIVES]
    t0, t1 = float(spec["t0"]), float(spec["t1"])
    jerk = np.zeros(robot.nq)
    if not t0 <= t < t1:
        return jerk
    span = t1 - t0
    for key, h1 in spec["h1"].items():
        j3 = -12.0 * float(h1) / span ** 3
        if key in robot.joint_names:
            jerk[robot.joint_names.index(key)] = j3
            continue
        act = robot.actuator(key)
        lk = act.transmission.linkage
        j = robot.joint_names.index(act.joint)
        th, w, acc = q[j], qd[j], qdd[j]
        phi = th + lk.phi0
        ln = float(lk.length(th))
        l1 = float(lk.arm(th))
        l2 = float(lk.arm_derivative(th))
        l3 = (-lk.a * lk.b * np.sin(phi) - 3.0 * l1 * l2) / ln
        jerk[j] = (j3 - l3 * w ** 3 - 3.0 * l2 * w * acc) / l1
    return jerk


# -- runs -----------------------------------------------------------------------------------------------
def _backstepping(model, dt, calibration=None):
    return make_controller("backstepping", model, load_gains("backstepping", robot=ROBOT), dt), None


def _pid(model, dt, calibration=None):
    return make_controller("pid_position", model, dt=dt), None


def _computed_force(model, dt, calibration=None):
    controller = make_controller("computed_force", model, load_gains("computed_force", robot=ROBOT), dt,
                                 calibration=calibration)
    return controller, load_feedforward(ROBOT, "nerm").compute


#: controller name → make(model, dt, calibration) -> (controller, feedforward(ref) or None): the
#: controller on the nominal model, gains from the controllers' files in config/controllers (their
#: ``robots: hdhsm7`` sections), k1/k2 from ``calibration`` (identified on the machine).
CONTROLLERS = {
    "pid_position": _pid,
    "computed_force": _computed_force,
    "backstepping": _backstepping,
}


def ideal_actuator_run(robot, t_end: float, dt: float = 1e-3, omega: float = 0.0):
    """Inverse-dynamics torques of the drives straight into the rigid-body model (ABA), RK4 with the
    torque evaluated at the stages (the STEP's acceleration jumps at t0, t1 lie on step boundaries;
    the stages take them from inside the step). ``omega`` > 0 adds a joint-space stabiliser
    M(q)(−ω²e − 2ωė) on top of the feedforward: the open-loop arm with the 3 t load is unstable
    (round-off and RK4 truncation grow ~e^{6t}, see the report), so the pure feedforward run cannot
    hold 1e-4 over 6 s in double precision; the stabiliser's torque stays a vanishing fraction of the
    feedforward (returned), so the drives are still reproduced by the inverse-dynamics torques.
    Returns (t, q, q_d, q̇, max |τ_stab| / max |τ_ff| per joint)."""
    model, data = robot.model, robot.model.createData()
    n = robot.nq
    peak_ff, peak_fb = np.zeros(n), np.zeros(n)

    def f(t, y, record=False):
        ref = drive_reference(robot, t)
        tau = pin.rnea(model, data, ref[0], ref[1], ref[2])
        if omega > 0:
            e, ed = y[:n] - ref[0], y[n:] - ref[1]
            fb = pin.crba(model, data, y[:n])
            fb = (np.triu(fb) + np.triu(fb, 1).T) @ (-omega ** 2 * e - 2.0 * omega * ed)
            if record:             # at the accepted states (the stages' predictors are O(h²) off)
                np.maximum(peak_ff, np.abs(tau), out=peak_ff)
                np.maximum(peak_fb, np.abs(fb), out=peak_fb)
            tau = tau + fb
        return np.concatenate([y[n:], pin.aba(model, data, y[:n], y[n:], tau)])

    steps = int(round(t_end / dt))
    y = np.zeros(2 * n)
    ref0 = drive_reference(robot, 0.0)
    y[:n], y[n:] = ref0[0], ref0[1]
    ts, qs, qds, vs = [], [], [], []
    eps = 1e-12 * dt
    for k in range(steps + 1):
        t = k * dt
        ts.append(t), qs.append(y[:n].copy()), qds.append(drive_reference(robot, t)[0]), vs.append(y[n:].copy())
        if k == steps:
            break
        k1 = f(t + eps, y, True)
        k2 = f(t + 0.5 * dt, y + 0.5 * dt * k1)
        k3 = f(t + 0.5 * dt, y + 0.5 * dt * k2)
        k4 = f(t + dt - eps, y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(ts), np.array(qs), np.array(qds), np.array(vs), peak_fb / np.maximum(peak_ff, 1e-300)


def closed_loop_run(name: str, t_end: float, dt: float = 1e-3, mismatch=None, sensors: str | None = None,
                    seed: int = 0):
    """One controller of :data:`CONTROLLERS` on the hdhsm7 machine (the plant with ``mismatch``,
    behind its ``sensors``), the controller on the nominal model; returns (metrics, log). Metrics
    are of the machine's true joints; the supply pressure (the pump's line) is logged as ``p_supply``."""
    model = load_model(ROBOT, dt=dt)
    machine_desc = machine_description(ROBOT, mismatch)
    machine = Machine(load_plant(machine_desc, dt=dt), sensors, seed, description=machine_desc[1])
    calibration = calibrate(model, machine=machine_desc, sensors=sensors) if name == "computed_force" else None
    controller, feedforward = CONTROLLERS[name](model, dt, calibration)
    robot = model.robot
    rows = controller.reference_rows

    def reference(t):
        return drive_reference(robot, t)[:rows]

    supply = []
    start = time.perf_counter()
    log = run_closed_loop(machine, controller, reference, int(round(t_end / dt)), feedforward,
                          monitor=lambda plant: supply.append(plant.supply_pressure()), model=model)
    wall = time.perf_counter() - start
    log["p_supply"] = np.array(supply)
    met = tracking_metrics(log["t"], log["q_true"], log["q_ref"], log["qd_true"], log["volts"], model.hyd.input_range,
                           kinds=joint_kinds(model), settle=min(1.0, 0.2 * t_end))
    met["saturation_time"] = [float(s * t_end) for s in met["saturation_fraction"]]
    p = log["p_supply"]
    met.update(controller=name, trajectory=DRIVES, wall_time=wall, joints=list(robot.joint_names),
               mismatch=describe(parse(mismatch)), sensors=sensors or "ideal", seed=int(seed),
               supply_pressure_bar={"mean": float(p.mean() / 1e5), "min": float(p.min() / 1e5),
                                    "below_200_bar": float(np.mean(p < 2.0e7))})
    return met, log


def run(out: Path, short: bool = False, mismatch=None, sensors: str | None = None, seed: int = 0) -> list[dict]:
    """The ideal-actuator runs and the three controllers; ``mismatch``/``sensors``: the realistic
    rig for the closed-loop runs (``--mismatch typical --sensors rig``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_end = 1.0 if short else float(load_robot(ROBOT).description["drives"][DRIVES]["duration"])
    runs, logs = [], {}
    robot = load_robot(ROBOT)
    for label, omega in (("ideal_actuator_open_loop", 0.0), ("ideal_actuator", 20.0)):
        start = time.perf_counter()
        t, q, q_d, v, fb = ideal_actuator_run(robot, t_end, omega=omega)
        ideal = tracking_metrics(t, q, q_d, v)
        ideal.update(controller=label, trajectory=DRIVES, wall_time=time.perf_counter() - start,
                     joints=list(robot.joint_names), goal_max_error=1e-4, stabiliser_omega=omega,
                     stabiliser_torque_fraction=fb.tolist(), reproduces=bool(max(ideal["max_error"]) <= 1e-4))
        runs.append(ideal)
        logs[label] = (t, q, q_d)
    started = time.perf_counter()
    for i, name in enumerate(CONTROLLERS):
        progress(i, len(CONTROLLERS), name, started)
        met, log = closed_loop_run(name, t_end, mismatch=mismatch, sensors=sensors, seed=seed)
        runs.append(met)
        logs[name] = (log["t"], log["q_true"], log["q_ref"])
        write_series(out / "series" / f"{name}.csv", log)
    progress(len(CONTROLLERS), len(CONTROLLERS), "done", started)
    (out / "metrics.json").write_text(json.dumps(runs, indent=2))
    (out / "table.md").write_text(table(runs))
    _plots(out, logs, robot.joint_names)
    return runs


SEED_NOTE = {
    "ideal_actuator_open_loop": "pure feedforward: the loaded arm is open-loop unstable (error grows ~e^{6t})",
    "ideal_actuator": "seed 000: RecurDyn reproduces the drives from the NERM torques (no error figure printed)",
    "pid_position": "no closed-loop figure in seed 000 (its drives are open-loop inverse dynamics)",
    "computed_force": "as PID; thesis ch. 4 (platform): computed force lowers the error under load",
    "backstepping": "seed 003 (5-DOF lab arm): < 1° in the stable stage, ±10 V never saturated",
}


def table(runs) -> str:
    rig = next((f"mismatch {r['mismatch']}, sensors {r['sensors']}" for r in runs if "sensors" in r), "")
    lines = [f"closed-loop runs: {rig}; ρ settled: after the first 1 s (0.2 s of a --short run), per joint type", "",
             "| run | RMS error per joint (rad or m) | max error | ρ | ρ settled revolute rad/(rad/s) / prismatic m/(m/s) | valve saturation time (s) | supply bar mean / min | seed |",
             "|---|---|---|---:|---|---|---|---|"]
    for r in runs:
        fmt = lambda xs: ", ".join(f"{x:.2e}" for x in xs)  # noqa: E731
        sat = fmt(r["saturation_time"]) if "saturation_time" in r else "—"
        sup = r.get("supply_pressure_bar")
        sup = f"{sup['mean']:.0f} / {sup['min']:.0f}" if sup else "—"
        rs = r.get("rho_settled")
        rs = f"{rs.get('revolute', float('nan')):.2e} / {rs.get('prismatic', float('nan')):.2e}" if rs else "—"
        lines.append(f"| {r['controller']} | {fmt(r['rms'])} | {fmt(r['max_error'])} | {r['rho']:.2e} | {rs} | {sat} | "
                     f"{sup} | {SEED_NOTE.get(r['controller'], '')} |")
    return "\n".join(lines) + "\n"


def _plots(out: Path, logs: dict, joints) -> None:
    plt = pyplot()
    for name, (t, q, q_ref) in logs.items():
        fig, axes = plt.subplots(len(joints), 1, figsize=(7, 1.6 * len(joints)), sharex=True)
        for j, ax in enumerate(axes):
            ax.plot(t, np.asarray(q_ref)[:, j], "k--", lw=1, label="reference")
            ax.plot(t, np.asarray(q)[:, j], lw=1, label=name)
            ax.set_ylabel(joints[j])
        axes[0].legend(loc="upper right", fontsize=7)
        axes[-1].set_xlabel("t (s)")
        fig.tight_layout()
        fig.savefig(out / f"{name}.png", dpi=80)
        plt.close(fig)
