"""Identify the computed-force constants k1, k2 (thesis eq. 2.59, §4.2) from plant experiments, no rclpy.

The thesis measured, per cylinder, the steady piston velocity for a range of valve inputs (Fig. 4.3:
"approximate linear relation … the ratio is reciprocal of constant k1") and then k2 from motion
with a load (Fig. 4.4, eq. 4.1: k2 = (u_v − k1·ẋ_p)/F_L). We repeat exactly that on the plant's
own hydraulics:

* **Where**: each leg on a single-cylinder bench (:class:`hydro_sim.plant.ActuatorBench`) built from
  the platform's actuator YAML (the same bore, rod, valve, friction, dead volumes, fluid and supply
  the platform plant uses), moving a mass (the piston part plus a third of platform and payload)
  against a constant load force. Why not on the platform itself: there every leg carries the
  platform's weight (≈ 190–250 N on platform3 with the 38.5 kg payload) and the three legs are
  coupled through it, so a *no-load* velocity does not exist and the load on a leg changes with the
  pose and the other legs' motion; on the bench "no load" is exactly zero and the load is a known,
  constant F_L. Neither mass nor gravity enters a steady velocity, so the bench's numbers are the
  leg's.
* **k1**: steady velocity v at valve volts u ∈ ±{2, 4, 6, 8, 10} V without load; k1 is the
  least-squares slope of u = k1·v through the origin over both directions (one k1 per cylinder, as
  in the thesis). The extend and retract slopes differ (area ratio A_B/A_A, and the two metering
  edges see different Δp): both are reported.
* **k2**: steady velocity with load forces F ∈ {100, 200, 300} N (the platform's leg-force range),
  the same volts; k2 = least squares of u − k1·v = k2·F (eq. 4.1) over all samples.

**On the machine**: the benches are built from the *machine's* description (``machine``: the
robot's description with its mismatch applied, hydro_sim.mismatch.machine_description) and read
through the machine's sensors (``sensors``: a set of its YAML, e.g. the thesis rig's
potentiometers), as the thesis calibrated its rig: the velocity is the measured piston travel over
the averaging window divided by its duration — never the simulator's exact state. The nominal
``model`` only gives the grid (volts, loads) and the bench's moving mass.

A k2 "at zero velocity" (the volts that hold a load at rest) is ≈ 0 on this plant: a critically
lapped valve with almost no leakage holds any load at u ≈ 0 (the chamber pressures adjust), so
the loaded-motion k2 — the load's effect on the pressure drops across the metering edges, Merritt's
K_p of eq. 2.56 — is the meaningful one, and it depends on the velocity (the linearisation of the
orifice law): the least-squares value is an average over the calibration grid.
"""
from __future__ import annotations

import copy
import json

import numpy as np

from hydro_sim.actuator import hydraulic_stiffness
from hydro_sim.model import load_model
from hydro_sim.plant import ActuatorBench
from hydro_sim.sensors import Machine

VOLTS = (2.0, 4.0, 6.0, 8.0, 10.0)
LOADS = (100.0, 200.0, 300.0)
KGF = 9.80665                            # N per kilogram-force (the thesis' k2 unit, docs/EQUATIONS.md)
SETTLE, WINDOW = 0.08, 0.12              # s: transient skipped, then the averaging window
BENCH_FREQUENCY = 50.0                   # Hz, a serial arm's bench: hydraulic natural frequency (4 periods settle)
# thesis ch. 4 (measured on the rig), for comparison only (comparison_table): k1 in V/(mm/s), k2 as printed "V/N"
THESIS_K1 = (0.0206, 0.0191, 0.0202)
THESIS_K2 = (0.0470, 0.0314, 0.0314)


def _description(model) -> dict:
    """The robot/platform description a plant model was built from."""
    owner = model.platform if hasattr(model, "platform") else model.robot
    return owner.description


def bench_mass(model, i: int, frequency: float = BENCH_FREQUENCY) -> float:
    """A bench mass (cylinder, kg) or inertia (motor, kg·m²) for actuator i of a serial arm: the one
    whose hydraulic natural frequency √(K_h/m) at mid-stroke is ``frequency`` Hz, so each run settles
    in a few cycles (a steady velocity does not depend on the mass, thesis Fig. 4.3)."""
    a = model.hyd.params[i]
    x = 0.5 * float(a.stroke) if a.kind == 0 else 0.0
    k_h = hydraulic_stiffness(a, x, float(model.hyd.fluid.bulk_modulus))
    return float(k_h / (2.0 * np.pi * frequency) ** 2)


def actuator_bench(model, i: int, load: float = 0.0, mass: float | None = None, x0: float = 0.05,
                   machine: dict | None = None):
    """A single-actuator bench of actuator i (0-based): the actuator YAML, fluid, supply and sensor
    sets of ``machine`` (a description; default the model's own), a moving mass (platform: the
    piston plus a third of the model's platform and payload; serial arm: :func:`bench_mass`) and a
    constant load force or torque opposing extension."""
    desc = _description(model) if machine is None else machine
    hyd = desc["hydraulics"]
    name = model.hyd.names[i]
    if mass is None:
        if hasattr(model, "platform"):
            p = model.platform
            total = sum(b[0] for b in p.bodies + p._payload(model.payload))
            mass = p.m_pis + total / 3.0
        else:
            mass = bench_mass(model, i)
    bench_desc = {
        "name": f"{desc.get('name', 'model')}-{name}-bench",
        "bench": {"mass": float(mass), "damping": 0.0, "spring": 0.0, "load_force": float(load),
                  "initial_position": float(x0)},
        "hydraulics": {"fluid": copy.deepcopy(hyd.get("fluid")), "supply": copy.deepcopy(hyd.get("supply")),
                       "actuators": {name: copy.deepcopy(hyd["actuators"][name])}},
    }
    if desc.get("sensors"):
        bench_desc["sensors"] = copy.deepcopy(desc["sensors"])
    return ActuatorBench(bench_desc, dt=model.dt)


def leg_bench(model, leg: int, load: float = 0.0, mass: float | None = None, x0: float = 0.05):
    """The platform leg's bench (:func:`actuator_bench`)."""
    return actuator_bench(model, leg, load, mass, x0)


def steady_velocity(bench, volts: float, x0: float, settle: float = SETTLE, window: float = WINDOW,
                    sensors: str | None = None) -> float:
    """Mean piston velocity over ``window`` after ``settle`` s at constant valve volts from rest at
    x0: the measured travel over the window / its duration, read through the bench's sensor set
    ``sensors`` (hydro_sim.sensors.Machine; None: exact positions)."""
    bench.reset(x0, 0.0)
    rig = Machine(bench, sensors)
    n_settle = int(round(settle / bench.dt))
    n_win = int(round(window / bench.dt))
    cmd = np.array([volts])
    start = None
    for k in range(n_settle + n_win):
        if k == n_settle:
            start = float(rig.measure().position[0])
        rig.set_valves(cmd)
        rig.step()
    return (float(rig.measure().position[0]) - start) / (n_win * bench.dt)


def default_grid(model, i: int):
    """(volts, loads) of actuator i: the platform legs the thesis' grid (±2 … 10 V, 100–300 N, the
    legs' force range); a serial arm's actuators 20 … 100 % of the valve's input range and loads of
    10/20/30 % of the stall effort A_A·p_s (cylinder, N) or D·p_s (motor, N·m)."""
    if hasattr(model, "platform"):
        return VOLTS, LOADS
    a = model.hyd.params[i]
    volts = tuple(float(a.input_range) * f for f in (0.2, 0.4, 0.6, 0.8, 1.0))
    stall = float(a.area_a if a.kind == 0 else a.displacement) * float(model.supply_pressure())
    return volts, tuple(stall * f for f in (0.1, 0.2, 0.3))


def calibrate_leg(model, leg: int, volts=None, loads=None, machine: dict | None = None,
                  sensors: str | None = None) -> dict:
    """k1, k2 of one actuator (a platform leg, or a serial arm's cylinder or motor) with the samples
    they were fitted to. A cylinder starts at 5 % (extending) or 95 % (retracting) of its stroke."""
    a = model.hyd.params[leg]
    cylinder = a.kind == 0
    stroke = float(a.stroke) if cylinder else 0.0
    grid_v, grid_f = default_grid(model, leg)
    volts = np.asarray(grid_v if volts is None else volts, dtype=float)
    loads = grid_f if loads is None else loads
    grid = np.concatenate([volts, -volts])

    def run(load):
        bench = actuator_bench(model, leg, load, machine=machine)
        return np.array([steady_velocity(bench, u, (0.05 if u > 0 else 0.95) * stroke, sensors=sensors)
                         for u in grid])

    v0 = run(0.0)
    k1 = float(grid @ v0 / (v0 @ v0))
    ext, ret = grid > 0, grid < 0
    k1_ext = float(grid[ext] @ v0[ext] / (v0[ext] @ v0[ext]))
    k1_ret = float(grid[ret] @ v0[ret] / (v0[ret] @ v0[ret]))
    us, vs, fs = [], [], []
    for f in loads:
        v = run(f)
        us.append(grid), vs.append(v), fs.append(np.full(grid.size, f))
    us, vs, fs = (np.concatenate(x) if x else np.zeros(0) for x in (us, vs, fs))
    resid = us - k1 * vs
    k2 = float(resid @ fs / (fs @ fs)) if len(loads) else 0.0
    return {"k1": k1, "k2": k2, "k1_extend": k1_ext, "k1_retract": k1_ret, "volts": grid, "velocity": v0,
            "loaded": {"volts": us, "velocity": vs, "load": fs}}


def calibrate(model, volts=None, loads=None, cache: bool = True, machine=None, sensors: str | None = None) -> dict:
    """k1 (V per m/s or rad/s) and k2 (V per N or N·m) per actuator (the platform's legs, or every
    cylinder and motor of a serial arm, each on its bench): arrays under 'k1', 'k2', the
    per-actuator details under 'legs'. ``machine``: the description (or (path, description)) of the
    machine the benches are built from (default the model's); ``sensors``: its sensor set the
    velocities are measured through. Results are cached per model object, machine and sensors."""
    if isinstance(machine, tuple):
        machine = machine[1]
    if not hasattr(model, "platform") and not hasattr(model, "robot"):
        raise TypeError(f"calibration: needs a platform or serial-arm plant, got {type(model).__name__}")
    # cached on the model object itself: a cache keyed by id(model) handed a new model the result of
    # a collected one whose id it reused (seen: a controller calibrated for another plant variant)
    store = model.__dict__.setdefault("_calibrations", {})
    key = (None if volts is None else tuple(volts), None if loads is None else tuple(loads),
           None if machine is None else json.dumps(machine, sort_keys=True, default=str), sensors)
    if cache and key in store:
        return store[key]
    legs = [calibrate_leg(model, i, volts, loads, machine, sensors) for i in range(len(model.hyd.specs))]
    out = {"k1": np.array([r["k1"] for r in legs]), "k2": np.array([r["k2"] for r in legs]), "legs": legs}
    if cache:
        store[key] = out
    return out


def comparison_table(result) -> str:
    """Markdown: calibrated k1, k2 beside the thesis' measured values (thesis units)."""
    rows = ["| cylinder | k1 ours V/(mm/s) | k1 extend / retract | k1 thesis | k2 ours V/N | k2 thesis as printed \"V/N\" "
            "| k2 thesis read as V/kgf, in V/N |",
            "|---|---|---|---|---|---|---|"]
    for i, r in enumerate(result["legs"]):
        rows.append(f"| {i + 1} | {r['k1'] / 1000:.4f} | {r['k1_extend'] / 1000:.4f} / {r['k1_retract'] / 1000:.4f} "
                    f"| {THESIS_K1[i]:.4f} | {r['k2']:.5f} | {THESIS_K2[i]:.4f} | {THESIS_K2[i] / KGF:.5f} |")
    rows += ["", "The thesis' k2 cannot be V/N: times its own leg loads (≈ 190–250 N with the 38.5 kg payload) "
             "it asks 6–12 V of a ±10 V valve for the load alone. Read as V per kgf (the thesis gives loads in "
             "kg) it is 0.0032–0.0048 V/N, what the orifice law gives for these valves (k2 ≈ u/(2·A·(p_s − p_L)) "
             "≈ 0.004 V/N at 5 V, 10 bar): docs/EQUATIONS.md, seed defects."]
    return "\n".join(rows)


if __name__ == "__main__":       # python -m hydro_control.calibration
    print(comparison_table(calibrate(load_model("platform3"))))
