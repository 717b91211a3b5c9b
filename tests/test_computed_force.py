"""Velocity / computed-force control, MCCPM and the k1/k2 calibration on the platform3 plant (issue 11).

In-process closed loops (hydro_control.runner) against the compiled platform plant with its 38.5 kg
YAML payload. Two plants: ``platform3`` as its YAML stands, and the experiment's
``platform3-thesis-valves`` (valve rated flow scaled so the calibrated k1 is the thesis' ≈ 0.02
V/(mm/s)): T1 needs ≈ 0.32 m/s of leg rate, the YAML valves give ≈ 0.18 m/s at 10 V, so T1 can only
be tracked on the second one. Bounds are stated as multiples of the observed values (# observed).
"""
import math

import numpy as np
import pytest
import yaml

from hydro_control.base import GainError, Measurement
from hydro_control.calibration import calibrate, leg_bench, steady_velocity
from hydro_control.computed_force import ComputedForceControl, PlatformFeedforward, VelocityControl
from hydro_control.experiments import thesis_table45 as X
from hydro_control.mccpm import ComputedForceMCCPM, contour_error
from hydro_control.registry import load_gains, make_controller
from hydro_control.runner import run_closed_loop


@pytest.fixture(scope="module")
def base():
    model = X.make_plant("platform3")
    return model, calibrate(model)


@pytest.fixture(scope="module")
def thesis_valves(base):
    scale = float(np.mean(base[1]["k1"])) / 1000.0 / X.THESIS_K1_MM
    model = X.make_plant("platform3-thesis-valves", valve_scale=scale)
    return model, calibrate(model), scale


def run(strategy, trajectory, duration, plant, every=10):
    model, cal = plant[0], plant[1]
    scale = plant[2] if len(plant) > 2 else None
    variant = "platform3-thesis-valves" if scale else "platform3"
    return X.run_one(strategy, trajectory, every, duration, variant, scale, cal, model)


def late_error(log, after):
    """max |l_d − l| per cylinder over t ≥ after (m)."""
    keep = log["t"] >= after
    return np.abs(log["length_ref"][keep] - log["length"][keep]).max(axis=0)


# -- closed-loop tracking -----------------------------------------------------------------------------
def test_t2_tracking_converges(base):
    """T2 (slow, ≤ 86 mm/s of leg rate), platform3 as it stands, Ts = 10 ms: after the start-up
    transient (1 s) every cylinder stays within 2 mm of its reference, with no valve saturation."""
    for strategy in ("velocity", "computed_force"):
        r, log = run(strategy, "T2", 4.0, base)
        err = late_error(log, 1.0)
        assert np.all(err < 2e-3), (strategy, err)           # observed ≤ 0.39 mm
        assert max(r["saturation_fraction"]) == 0.0


def test_t1_tracking_converges_where_the_valves_can_follow(base, thesis_valves):
    """T1 (0.32 m/s leg rate): on the thesis-valves plant computed force keeps every cylinder within
    5 mm after 1 s; on platform3 as it stands the valves saturate most of the time (> 50 %) and the
    error is an order larger — the plant's valve size, not the law."""
    r, log = run("computed_force", "T1", 3.0, thesis_valves)
    err = late_error(log, 1.0)
    assert np.all(err < 5e-3), err                          # observed ≈ 1.4 mm
    assert max(r["saturation_fraction"]) < 0.01
    r0, log0 = run("computed_force", "T1", 3.0, base)
    assert min(r0["saturation_fraction"]) > 0.5              # observed 0.88
    assert np.all(late_error(log0, 1.0) > 10 * err)


def test_computed_force_beats_velocity_control_under_load(thesis_valves):
    """The thesis' claim (Table 4.5(a) lost; §4.6): with the 38.5 kg load, adding k2·F_L lowers the
    IAE of every cylinder on T1. Required: ΣIAE(computed force) < 0.8 ΣIAE(velocity)."""
    rv, _ = run("velocity", "T1", 2.0, thesis_valves)
    rc, _ = run("computed_force", "T1", 2.0, thesis_valves)
    assert all(c < v for c, v in zip(rc["iae"], rv["iae"])), (rc["iae"], rv["iae"])
    assert sum(rc["iae"]) < 0.8 * sum(rv["iae"])             # observed ratio 0.59


def test_mccpm_lowers_the_contour_error(thesis_valves, base):
    """MCCPM (Kv, Kiv of mccpm.yaml) on top of either law lowers the contour error's integral on T1
    (thesis-valves plant, required < 0.6×, observed 0.28× and 0.37×) and on T2 (platform3, required
    < 0.8×, observed 0.18× and 0.14×)."""
    for plain, combined in (("velocity", "velocity+mccpm"), ("computed_force", "computed_force+mccpm")):
        a, _ = run(plain, "T1", 2.0, thesis_valves)
        b, _ = run(combined, "T1", 2.0, thesis_valves)
        assert b["contour_iae_mm_s"] < 0.6 * a["contour_iae_mm_s"], (plain, a["contour_iae_mm_s"], b["contour_iae_mm_s"])
        a, _ = run(plain, "T2", 3.0, base)
        b, _ = run(combined, "T2", 3.0, base)
        assert b["contour_iae_mm_s"] < 0.8 * a["contour_iae_mm_s"], (plain, a["contour_iae_mm_s"], b["contour_iae_mm_s"])


def test_contour_error_is_the_part_of_e_across_the_path():
    """E_r = E − (E·V̂)V̂: orthogonal to V̂ = (Ṗ_a + Ṗ_d)/‖·‖, E_r = E for E ⟂ V̂, 0 for E ∥ V̂, and
    the whole E when the direction is undefined."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        e, va, vd = rng.normal(size=(3, 3))
        er = contour_error(e, va, vd)
        v_hat = (va + vd) / np.linalg.norm(va + vd)
        assert abs(er @ v_hat) < 1e-14
        assert np.linalg.norm(e - er - (e @ v_hat) * v_hat) < 1e-14
    assert np.allclose(contour_error([0, 0, 1e-3], [1, 0, 0], [1, 0, 0]), [0, 0, 1e-3], rtol=0, atol=1e-18)
    assert np.allclose(contour_error([2e-3, 0, 0], [1, 0, 0], [1, 0, 0]), 0.0, rtol=0, atol=1e-18)
    assert np.allclose(contour_error([1e-3, 2e-3, 0], [0, 0, 0], [0, 0, 0]), [1e-3, 2e-3, 0], rtol=0, atol=1e-18)


# -- calibration -------------------------------------------------------------------------------------
def closed_form_velocity(a_a, a_b, k, g_s, u, coulomb, viscous):
    """Steady velocity of a critically lapped valve + cylinder against its own friction F = F_c + b|v|
    (turbulent edges, no leakage): extending v = k u √((g_s A_A − F)/(A_A³ + A_B³)), retracting
    |v| = k |u| √((g_s A_B − F)/(A_A³ + A_B³)) (tests/test_hydraulics.py's law with the friction as
    the load, solved by fixed-point iteration)."""
    v = 0.0
    area = a_a if u > 0 else a_b
    for _ in range(200):
        f = coulomb + viscous * abs(v)
        v = k * abs(u) * math.sqrt((g_s * area - f) / (a_a**3 + a_b**3))
    return math.copysign(v, u)


def orifice_velocity(a_a, a_b, k, p_s, p_t, p_atm, u, coulomb, viscous, p_tr, leak):
    """The same steady balance with the plant's orifice law Q = k·x·Δp/(Δp² + p_tr²)^¼ (laminar near
    Δp = 0) and the internal leakage C·(p_A − p_B): three equations (two metering edges, the force
    balance) in v, p_A, p_B, solved by scipy's fsolve."""
    from scipy.optimize import fsolve

    def q(dp):
        return k * abs(u) * dp / (dp * dp + p_tr * p_tr) ** 0.25

    def eqs(x):
        v, pa, pb = x[0], x[1] * 1e5, x[2] * 1e5
        leak_ab = leak * (pa - pb)
        force = (pa - p_atm) * a_a - (pb - p_atm) * a_b
        if u > 0:                       # P → A, B → T
            return [(q(p_s - pa) - a_a * v - leak_ab) * 1e5, (q(pb - p_t) - a_b * v - leak_ab) * 1e5,
                    (force - coulomb - viscous * v) / 100]
        return [(q(p_s - pb) + a_b * v + leak_ab) * 1e5, (q(pa - p_t) + a_a * v + leak_ab) * 1e5,
                (force + coulomb - viscous * v) / 100]

    v0 = closed_form_velocity(a_a, a_b, k, p_s - p_t, u, coulomb, viscous)
    x0 = [v0, 0.5 * (p_s + p_t) / 1e5, 0.5 * (p_s + p_t) / 1e5]
    sol, info, ok, msg = fsolve(eqs, x0, full_output=True, xtol=1e-13)
    assert ok == 1, msg
    return sol[0]


def test_calibration_recovers_k1_against_the_closed_form(base):
    """The calibrated no-load velocities (±2 … ±10 V) against the square-root closed form within
    2.5 % (observed ≤ 1.8 %, at 2 V retracting: there the edges' Δp ≈ 2 bar is near the orifice law's
    laminar transition of 0.5 bar, which the closed form ignores) and against the same balance with
    the plant's orifice law and internal leakage within 0.2 % (observed 0.05 %: the leakage
    C·Δp is 3 % of the flow at 2 V, the laminar term 1 %); k1 fitted to the closed-form velocities
    at the same volts equals the calibrated k1 within 1 % (observed 0.45 %)."""
    model, cal = base
    a = model.hyd.params[0]
    spec = model.platform.description["hydraulics"]["actuators"]["leg1"]
    k = float(spec["valve"]["rated_flow"]) / math.sqrt(float(spec["valve"]["rated_pressure_drop"]))
    g_s = model.hyd.supply.pressure - model.hyd.fluid.tank_pressure
    fc, fv = float(spec["friction"]["coulomb"]), float(spec["friction"]["viscous"])
    leg = cal["legs"][0]
    u, v = leg["volts"], leg["velocity"]
    v_cf = np.array([closed_form_velocity(a.area_a, a.area_b, k, g_s, x / a.input_range, fc, fv) for x in u])
    assert np.all(np.abs(v / v_cf - 1) < 2.5e-2), v / v_cf - 1
    fl = model.hyd.fluid
    v_lam = np.array([orifice_velocity(a.area_a, a.area_b, k, model.hyd.supply.pressure, fl.tank_pressure,
                                       fl.atmospheric_pressure, x / a.input_range, fc, fv, fl.laminar_transition,
                                       float(spec["leakage"]["internal"])) for x in u])
    assert np.all(np.abs(v / v_lam - 1) < 2e-3), v / v_lam - 1
    k1_cf = float(u @ v_cf / (v_cf @ v_cf))
    assert cal["k1"][0] == pytest.approx(k1_cf, rel=1e-2)
    assert np.allclose(cal["k1"], cal["k1"][0], rtol=1e-12)          # three identical legs


def test_k2_explains_the_loaded_velocity(base):
    """k2 from loaded motion (eq. 4.1) is positive and the fit u ≈ k1·v + k2·F explains the loaded
    samples better than k1·v alone (residual RMS below 0.8×; observed 0.59× — what is left is the
    extend/retract asymmetry of k1 and the velocity dependence of the load's effect)."""
    model, cal = base
    leg = cal["legs"][0]
    d = leg["loaded"]
    assert cal["k2"][0] > 0
    r0 = d["volts"] - leg["k1"] * d["velocity"]
    r1 = r0 - leg["k2"] * d["load"]
    assert np.sqrt(np.mean(r1**2)) < 0.8 * np.sqrt(np.mean(r0**2))


def test_a_load_slows_the_leg_on_the_bench(base):
    """The bench reproduces the load's effect the calibration relies on: 200 N against extension
    lowers the steady velocity at 6 V."""
    model, _ = base
    free = steady_velocity(leg_bench(model, 0, 0.0), 6.0, 0.02)
    loaded = steady_velocity(leg_bench(model, 0, 200.0), 6.0, 0.02)
    assert 0 < loaded < 0.95 * free


# -- saturation, gains -----------------------------------------------------------------------------
def test_saturation_and_anti_windup(base):
    """A 0.1 m step of the reference: the command never leaves ±10 V (it reaches the limit), and the
    MCCPM integral stays within v_int_max / Kiv while saturated."""
    model, cal = base
    plant = X.make_plant("platform3", q0=(0.6, 0.0, 0.0))
    ctrl = make_controller("computed_force+mccpm", model, dt=0.01, calibration=cal)
    target = np.array([[0.70, 0.05, -0.05], [0, 0, 0], [0, 0, 0]])
    log = run_closed_loop(plant, ctrl, lambda t: target, 1500, feedforward=PlatformFeedforward(model), every=10)
    volts = log["volts"]
    assert np.all(np.abs(volts) <= 10.0 + 1e-12)
    assert np.abs(volts).max() == pytest.approx(10.0)
    bound = ctrl.gains["v_int_max"] / ctrl.gains["Kiv"]
    assert np.all(np.abs(ctrl.integral) <= bound + 1e-15)
    # it still arrives: within 1 mm of the target lengths at the end (observed 0.01 mm)
    assert np.all(np.abs(log["length"][-1] - log["length_ref"][-1]) < 1e-3)


def test_bad_gain_refused_with_its_name(base, tmp_path):
    model, cal = base
    ctrl = make_controller("computed_force+mccpm", model, calibration=cal)
    old = dict(ctrl.gains)
    for key, value in (("Kp", -1.0), ("k2", float("nan")), ("Kiv", [1.0, 2.0]), ("K_p", 20.0)):
        with pytest.raises(GainError, match=key):
            ctrl.set_gains({key: value})
        assert ctrl.gains.keys() == old.keys()
        assert all(np.all(ctrl.gains[k] == old[k]) for k in old)
    bad = tmp_path / "cf.yaml"
    bad.write_text(yaml.safe_dump({"gains": {"k1": "banana", "Kp": 20.0}}))
    with pytest.raises(GainError, match="k1"):
        load_gains("computed_force", bad, model=model, calibration=cal)
    with pytest.raises(GainError, match="Kv"):
        make_controller("velocity+mccpm", model, {"Kv": -3.0}, calibration=cal)


def test_computed_force_needs_its_feedforward(base):
    model, cal = base
    ctrl = ComputedForceControl(model, {"k1": cal["k1"], "k2": cal["k2"]})
    m = Measurement.from_plant(model)
    ref = np.vstack([model.y[:3], np.zeros(3), np.zeros(3)])
    with pytest.raises(ValueError, match="feedforward"):
        ctrl.update(m, ref, None)
    ff = PlatformFeedforward(model)(ref)
    # at rest on the reference: u = k2·F_L exactly, F_L = the payload's static leg forces
    u = ctrl.update(m, ref, ff)
    assert np.allclose(u, cal["k2"] * model.platform.inverse_dynamics(ref[0], ref[1], ref[2]), rtol=1e-9, atol=0)
    assert np.all(ff[1] > 150.0)                                     # 38.5 kg on three legs
    assert np.allclose(VelocityControl(model, {"k1": cal["k1"]}).update(m, ref), 0.0, atol=1e-9)


def test_feedforward_compiled_equals_reference(base):
    """PlatformFeedforward on the compiled path equals Platform3.inverse_dynamics (numpy) along T1."""
    model, _ = base
    ff = PlatformFeedforward(model)
    ref = X.reference_function("T1")
    for t in np.linspace(0, 1.6, 9):
        r = ref(t)
        f = ff(r)
        expect = model.platform.inverse_dynamics(r[0], r[1], r[2], model.payload)
        assert np.allclose(f[1], expect, rtol=1e-10, atol=1e-9)
        assert np.allclose(f[0], model.platform.inverse_jacobian(r[0]).T @ expect, rtol=1e-10, atol=1e-9)


def test_serial_arm_calibration_matches_the_motor_closed_form():
    """The calibration runs on a serial arm's actuators too (hdhsm7: cylinders and motors, each on
    its bench). A symmetric motor at no load: both metering edges pass Q = k·x·√Δg with Δg =
    (p_s − p_t − T_f/D)/2, T_f = T_c + c·ω, and ω = Q/(D·r̄), r̄ ≈ 1 + p̄/β the density of the swept oil
    at the mean chamber pressure (0.9 % at 125 bar: Q is an oil content) — the speed the bench
    reaches at ±2, 6, 10 V equals this balance within 0.6 % (observed ≤ 0.35 %: the residual
    transient of the 50 Hz bench after its 4 periods of settling). The bench gets a constant 250 bar
    supply here: hdhsm7's pump line (20 L, relief τ 10 ms) is still settling within the 0.2 s runs,
    ±3 % in p_s. k1 is positive and finite for all seven actuators (with the pump)."""
    from hydro_control.calibration import actuator_bench
    from hydro_sim.plant import load_plant
    model = load_plant("hdhsm7")
    i = model.hyd.names.index("D6")
    spec = model.robot.description["hydraulics"]["actuators"]["D6"]
    a, fl = model.hyd.params[i], model.hyd.fluid
    k = float(spec["valve"]["rated_flow"]) / math.sqrt(float(spec["valve"]["rated_pressure_drop"]))
    tc, c = float(spec["friction"]["coulomb"]), float(spec["friction"]["viscous"])
    desc = model.robot.description["hydraulics"]
    pump, desc["supply"] = desc["supply"], {"type": "constant", "pressure": 2.5e7}
    bench = actuator_bench(model, i)
    desc["supply"] = pump
    for u in (2.0, -6.0, 10.0):
        w = steady_velocity(bench, u, 0.0)
        x = abs(u) / a.input_range
        omega = 0.0
        for _ in range(50):                      # fixed point of ω = k·x·√((Δg_s − T_f/D)/2)/D
            dg = (2.5e7 - fl.tank_pressure - (tc + c * omega) / a.displacement) / 2.0
            r = 1.0 + (0.5 * (2.5e7 + fl.tank_pressure) - fl.atmospheric_pressure) / fl.bulk_modulus
            omega = k * x * math.sqrt(dg) / (a.displacement * r)
        assert abs(w) == pytest.approx(omega, rel=6e-3), (u, w, omega)
        assert np.sign(w) == np.sign(u)
    cal = calibrate(model)
    assert cal["k1"].shape == (7,) and np.all(np.isfinite(cal["k1"])) and np.all(cal["k1"] > 0)
