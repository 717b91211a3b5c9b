"""PID position and force control (seed 002) and its relay tuning, in-process on the hydroid_bench
plant (hydro_control.pid, hydro_control.tuning, experiment hydroid-pid).

Gains in V/mm and V/N (hydro_control.pid). Every bound is a stated multiple of the value observed
when the test was written (# observed …), so a regression in the controller or the plant shows.
"""
import math

import numpy as np
import pytest

from hydro_control import tuning
from hydro_control.base import GainError, Measurement
from hydro_control.experiments import hydroid_pid as X
from hydro_control.pid import PIDController, PIDForce, PIDPosition
from hydro_control.registry import load_gains, make_controller
from hydro_control.runner import run_closed_loop
from hydro_sim.plant import load_plant

BENCH_POSITION = {"position_kp": 3.46, "position_ki": 1.11, "position_kd": 0.0}   # seed §VI


def bench():
    return load_plant("hydroid_bench", dt=1e-3)


def step_reference(x0, step, t_step=0.0):
    return lambda t: np.array([[x0 + (step if t >= t_step else 0.0)], [0.0], [0.0]])


class Recorder:
    """Wraps a controller and keeps its unsaturated output v of every step."""

    def __init__(self, ctrl):
        self.ctrl, self.v = ctrl, []

    def update(self, m, reference=None, feedforward=None):
        u = self.ctrl.update(m, reference, feedforward)
        self.v.append(self.ctrl.last_unsaturated.copy())
        return u


# -- closed loop ---------------------------------------------------------------------------------
def test_position_step_converges_with_the_seed_bench_gains():
    plant = bench()
    x0 = float(plant.y[0])
    log = run_closed_loop(plant, PIDPosition(plant, BENCH_POSITION), step_reference(x0, 0.020, 0.1), 3000)
    m = X.step_metrics(log["t"], 1e3 * log["length"][:, 0], 1e3 * x0, 1e3 * (x0 + 0.020))
    assert abs(m["steady_state_error"]) < 0.2          # mm; observed 0.069
    assert m["overshoot_percent"] < 3.0                # observed 1.0 %
    assert abs(1e3 * (log["length"][-1, 0] - x0) - 20.0) < 0.2


def test_force_step_converges_with_the_seed_simulation_gains():
    plant = bench()
    f0 = plant.measured_force()
    ctrl = PIDForce(plant, load_gains("pid", "pid_force"), target=lambda t: 30.0 if t >= 0.1 else f0)
    log = run_closed_loop(plant, ctrl, lambda t: np.array([[plant.y[0]], [0.0], [0.0]]), 3000)
    force = plant.spring * (log["q"][:, 0] - plant.spring_zero)
    m = X.step_metrics(log["t"], force, f0, 30.0)
    assert abs(m["steady_state_error"]) < 0.05         # N; observed 0.014
    assert m["overshoot_percent"] < 5.0                # observed 1.7 %
    assert abs(plant.measured_force() - 30.0) < 0.05


def test_valve_command_never_beyond_the_input_range():
    plant = bench()
    x0 = float(plant.y[0])
    rec = Recorder(PIDPosition(plant, {"position_kp": 12.0, "position_ki": 90.0, "position_kd": 0.4}))
    log = run_closed_loop(plant, rec, step_reference(x0, 0.05), 2000)
    limit = float(plant.hyd.input_range[0])
    assert np.abs(np.asarray(rec.v)).max() > 10 * limit      # the law asks for far more (observed 600 V)
    assert np.abs(log["volts"]).max() <= limit
    assert np.isclose(np.abs(log["volts"]).max(), limit)


def test_anti_windup_limits_overshoot_under_saturation():
    """A 40 mm step saturates the valve for ≈ 1.1 s; with K_i = 5 V/(mm·s) the integrator winds up
    without anti-windup (observed overshoot 67 %) and not with conditional integration (1.4 %)."""
    overshoot = {}
    for aw in (True, False):
        plant = bench()
        x0 = float(plant.y[0])
        ctrl = PIDPosition(plant, {"position_kp": 3.46, "position_ki": 5.0, "position_kd": 0.0}, anti_windup=aw)
        log = run_closed_loop(plant, ctrl, step_reference(x0, 0.040), 4000)
        assert np.mean(np.abs(log["volts"][:, 0]) >= 15.0 - 1e-9) > 0.2
        overshoot[aw] = X.step_metrics(log["t"], 1e3 * log["length"][:, 0], 1e3 * x0, 1e3 * (x0 + 0.04),
                                       t_step=0.0)["overshoot_percent"]
    assert overshoot[True] < 4.0                                  # observed 1.4 %
    assert overshoot[False] > 10 * overshoot[True]                # observed 48×


# -- the derivative ---------------------------------------------------------------------------------
def synthetic(plant, length, t=0.0):
    """A Measurement of the bench at a given cylinder length (m), everything else from the plant."""
    m = Measurement.from_plant(plant)
    m.length = np.array([length])
    m.q = np.array([length - plant.hyd.params.retracted_length[0]])
    m.t = t
    return m


def test_derivative_on_the_measurement_with_a_first_order_filter():
    plant = bench()
    kd, tf, dt = 1.0, 0.02, 1e-3
    ctrl = PIDPosition(plant, {"position_kp": 0.0, "position_ki": 0.0, "position_kd": kd, "derivative_filter": tf})
    x = 0.05
    ctrl.update(synthetic(plant, x), np.array([[x], [0], [0]]))
    # a reference step gives no derivative kick (derivative of the measurement, not of the error)
    u = ctrl.update(synthetic(plant, x, dt), np.array([[x + 0.01], [0], [0]]))
    assert u[0] == 0.0
    # a measured ramp of 10 mm/s: D → −K_d·10 V with the filter's time constant T_f
    slope, out = 10.0, []
    for k in range(1, 201):
        out.append(ctrl.update(synthetic(plant, x + slope * 1e-3 * k * dt, (k + 1) * dt), None)[0])
    out = np.asarray(out)
    a = tf / (tf + dt)
    expected = -kd * slope * (1 - a ** np.arange(1, 201))          # backward-Euler filter, exact
    assert np.abs(out - expected).max() < 1e-9                     # observed 1e-13
    k_tf = int(round(tf / dt))
    assert abs(out[k_tf - 1] / (-kd * slope) - (1 - math.exp(-1))) < 0.01   # one T_f: 63 % (observed 0.006)
    # a 200 Hz measurement ripple (0.01 mm) is attenuated by ≈ 1/(ω T_f) against the raw difference
    ctrl.reset()
    w = 2 * np.pi * 200
    d = [ctrl.update(synthetic(plant, x + 1e-5 * np.sin(w * k * dt), k * dt), np.array([[x], [0], [0]]))[0]
         for k in range(400)]
    raw = kd * 1e-2 * w                     # |K_d·ẏ| of the ripple in V (ẏ in mm/s)
    assert np.abs(d[200:]).max() < 0.15 * raw                      # observed 0.037 (ideal 1/(ωT_f) = 0.040)


# -- bumpless switch -------------------------------------------------------------------------------
def run_with_switch(ctrl, plant, t_switch, steps, reference, make_fresh=False):
    """Closed loop that switches to force mode (40 N) at t_switch; make_fresh: a new PIDForce
    takes over instead (a hard switch) for comparison."""
    state = {"ctrl": ctrl, "done": False}

    class Switching:
        def update(self, m, reference=None, feedforward=None):
            if not state["done"] and m.t >= t_switch - 1e-12:
                state["done"] = True
                if make_fresh:
                    state["ctrl"] = PIDForce(plant, dict(ctrl.gains), target=40.0)
                else:
                    ctrl.switch_mode("force", 40.0)
            return state["ctrl"].update(m, reference, feedforward)
    return run_closed_loop(plant, Switching(), reference, steps)


def test_bumpless_switch_from_position_to_force():
    gains = {**BENCH_POSITION, **{k: v for k, v in load_gains("pid", "pid_force").items() if k.startswith("force_")}}
    jumps, final = {}, {}
    for fresh in (False, True):
        plant = bench()
        x0 = float(plant.y[0])
        ctrl = PIDPosition(plant, gains)
        log = run_with_switch(ctrl, plant, 2.0, 4000, step_reference(x0, 0.02), make_fresh=fresh)
        k = int(np.argmax(log["t"] >= 2.0 - 1e-12))
        jumps[fresh] = abs(log["volts"][k, 0] - log["volts"][k - 1, 0])
        final[fresh] = plant.measured_force()
        if not fresh:
            du = np.abs(np.diff(log["volts"][:, 0]))
            assert du[k:].max() < 2.0                  # V per step after it (B decays over T_b); observed 0.87
    assert jumps[False] < 1e-9                         # observed 3e-15 V
    assert jumps[True] > 10.0                          # a hard switch: observed 15 V (saturated)
    assert abs(final[False] - 40.0) < 0.2              # the force loop takes over (observed 0.07 N)


def test_bumpless_switch_back_to_position_holds():
    plant = bench()
    ctrl = PIDForce(plant, load_gains("pid", "pid_force"), target=30.0)
    run_closed_loop(plant, ctrl, lambda t: np.array([[plant.y[0]], [0], [0]]), 1500)
    u_before = ctrl.last_output.copy()
    x_switch = float(plant.y[0])
    ctrl.switch_mode("position")                       # no reference: hold the measured position
    u_after = ctrl.update(Measurement.from_plant(plant), None)
    assert abs(u_after[0] - u_before[0]) < 1e-9
    for _ in range(1500):
        plant.step(ctrl.update(Measurement.from_plant(plant), None))
    assert abs(plant.y[0] - x_switch) < 2e-4            # m; observed 4.2e-5


# -- gains -------------------------------------------------------------------------------------------
def test_bad_gain_refused_naming_the_key_and_old_value_kept():
    plant = bench()
    ctrl = PIDPosition(plant)
    with pytest.raises(GainError, match="position_kp"):
        ctrl.set_gains({"position_kp": -1.0})
    assert ctrl.gains["position_kp"] == 0.4
    with pytest.raises(GainError, match="force_ki"):
        ctrl.set_gains({"force_ki": float("nan")})
    with pytest.raises(GainError, match="kp_position"):
        PIDPosition(plant, {"kp_position": 1.0})
    with pytest.raises(GainError, match="derivative_filter"):
        PIDForce(plant, {"derivative_filter": 0.0})


def test_gains_files_hold_the_seed_gains_and_load_through_the_registry():
    plant = bench()
    assert load_gains("pid", "pid_position")["position_kp"] == 0.4
    assert load_gains("pid", "pid_force")["force_kp"] == 4.4
    assert load_gains("pid", "pid_position_bench")["position_ki"] == 1.11
    assert load_gains("pid", "pid_force_bench")["force_kp"] == 22.5
    pos = make_controller("pid_position", plant)
    force = make_controller("pid_force", plant)
    assert isinstance(pos, PIDPosition) and pos.mode == "position" and pos.gains["position_kd"] == 1.0
    assert isinstance(force, PIDForce) and force.mode == "force" and force.gains["force_ki"] == 0.02


def test_force_from_pressures_is_the_plants_hydraulic_force():
    """force_source='pressure' (serial arms): A_A·p_A − A_B·p_B via hydro_sim.actuator.actuator_force
    equals the force the plant integrates (its outputs' effort on a bench, the bank force on an arm)."""
    plant = bench()
    for _ in range(50):
        plant.step(np.array([2.0]))
    ctrl = PIDForce(plant, force_source="pressure", target=0.0)
    m = Measurement.from_plant(plant)
    assert ctrl.measured_force(m)[0] == pytest.approx(plant.outputs().effort[0], rel=1e-12)
    arm = load_plant("pbvs_arm5", dt=1e-3)
    for _ in range(20):
        arm.step(np.full(len(arm.hyd.specs), 1.0))
    ctrl = PIDForce(arm, target=0.0)
    assert ctrl.force_source == "pressure"
    m = Measurement.from_plant(arm)
    np.testing.assert_allclose(ctrl.measured_force(m), arm._hyd_force, rtol=1e-12, atol=1e-9)


# -- relay tuning ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def relay():
    plant = bench()
    plant.reset(0.05)
    return tuning.relay_experiment(plant, relay=3.0, duration=6.0, settle=2.0)


def test_relay_ultimate_period_matches_the_linear_phase_crossover(relay):
    """Independent estimate: the phase crossover of the bench's small-signal model (integrator, the
    valve record's driver lag and spool ω_n, ζ, the sample-and-hold's dt/2 and the sampled relay's
    dt/2) by scipy.signal; the period does not depend on the velocity gain."""
    plant = bench()
    w180, _ = tuning.phase_crossover(tuning.small_signal_model(plant, 1.0), delay=plant.dt)
    pu_linear = 2 * np.pi / w180
    assert relay.periods >= 10
    assert abs(relay.ultimate_period - pu_linear) / pu_linear < 0.06      # observed 0.019


def test_relay_ultimate_gain_brackets_the_stability_limit(relay):
    """The Ziegler–Nichols experiment: a P loop at 0.9·K_u decays, at 1.1·K_u grows (observed
    per-period amplitude ratios 0.74 and 1.12; the stability limit is at ≈ 1.03·K_u), and its period
    at K_u is the relay's P_u (observed 1.3 % apart)."""
    growth = {}
    for f in (0.9, 1.0, 1.1):
        plant = bench()
        plant.reset(0.05)
        period, growth[f] = tuning.sustained_oscillation(plant, f * relay.ultimate_gain)
        if f == 1.0:
            assert abs(period - relay.ultimate_period) / relay.ultimate_period < 0.04
    assert growth[0.9] < 0.9 and growth[1.1] > 1.05
    assert growth[0.9] < growth[1.0] < growth[1.1]


def test_tuning_rules():
    zn = tuning.pid_from_ultimate(20.0, 0.25, "zn", "pid")
    assert zn == pytest.approx({"position_kp": 12.0, "position_ki": 12.0 / 0.125, "position_kd": 12.0 * 0.25 / 8})
    tl = tuning.pid_from_ultimate(20.0, 0.25, "tyreus-luyben", "pi", mode="force")
    assert tl == pytest.approx({"force_kp": 6.25, "force_ki": 6.25 / 0.55, "force_kd": 0.0})
    with pytest.raises(ValueError, match="amigo"):
        tuning.pid_from_ultimate(20.0, 0.25, "amigo")


def test_tuned_gains_track_the_20mm_step(relay):
    plant = bench()
    x0 = float(plant.y[0])
    gains = tuning.pid_from_ultimate(relay.ultimate_gain, relay.ultimate_period, "tyreus-luyben", "pi")
    log = run_closed_loop(plant, PIDPosition(plant, gains), step_reference(x0, 0.02), 2000)
    m = X.step_metrics(log["t"], 1e3 * log["length"][:, 0], 1e3 * x0, 1e3 * (x0 + 0.02), t_step=0.0)
    assert abs(m["steady_state_error"]) < 0.01         # mm; observed 0.0005
    assert m["overshoot_percent"] < 8.0                # observed 4.0 %


# -- the experiment ----------------------------------------------------------------------------------
def test_experiment_short(tmp_path):
    runs = X.run(tmp_path, short=True)
    assert (tmp_path / "metrics.json").is_file() and (tmp_path / "table.md").is_file()
    for name in ("position.png", "force.png", "relay.png", "switch.png"):
        assert (tmp_path / name).stat().st_size > 1000
    pid_runs = [r for r in runs if r["controller"] in ("pid_position", "pid_force")]
    for r in pid_runs:
        for key in ("iae", "rms", "max_error", "rho", "saturation_fraction", "wall_time"):
            assert key in r
    assert {r["run"] for r in runs} >= {"position-sim", "force-sim", "tuned TL-PI", "relay position", "switch"}
    table = (tmp_path / "table.md").read_text()
    assert "Fig. 10" in table and "Tyreus–Luyben" in table


def test_hdhsm7_pid_gains_follow_their_stated_rule():
    """config/controllers/pid_position.yaml's hdhsm7 section is the loop-shaping rule its comment
    states — K_p = k1·ω_c/1000, K_i = K_p·ω_c/4, ω_c = 10 rad/s, k1 from the calibration on the
    plant — to the 3 significant digits written there (so a recalibrated plant shows up here)."""
    from hydro_control.calibration import calibrate
    from hydro_control.registry import read_gains_file
    from hydro_sim.plant import load_plant
    gains = read_gains_file("pid_position", "hdhsm7")
    k1 = calibrate(load_plant("hdhsm7"))["k1"]
    kp = k1 * 10.0 / 1000.0
    assert np.allclose(gains["position_kp"], kp, rtol=6e-3), (gains["position_kp"], kp)
    assert np.allclose(gains["position_ki"], kp * 10.0 / 4.0, rtol=6e-3)
