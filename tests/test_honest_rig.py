"""Issue 19: the machine is not the model. Mismatch as data (applied to the machine only), sensors
(quantisation, noise, bandwidth, delays, valve electronics), velocity estimation on the controller
side, calibration on the machine — each against an independent reference: closed forms, a
statistic of the seeded noise, the linearity of the dynamics in the masses, a round trip."""
import copy
import dataclasses

import numpy as np
import pytest

from hydro_common.descriptions import SensorSet
from hydro_common.errors import ModelError
from hydro_common.paths import read_description
from hydro_control.estimation import FilteredDifferentiator, VelocityEstimator
from hydro_control.base import Measurement
from hydro_sim import mismatch as M
from hydro_sim.plant import load_plant
from hydro_sim.sensors import Machine, Sensors, play


# -- mismatch -------------------------------------------------------------------------------------------
def test_values_parse_to_relative_factor_or_absolute():
    assert M.parse_value("-30%", "k") == ("scale", pytest.approx(0.7))
    assert M.parse_value("+20 %", "k") == ("scale", pytest.approx(1.2))
    assert M.parse_value("x2", "k") == ("scale", 2.0) == M.parse_value("×2", "k")
    assert M.parse_value("1.2e9", "k") == ("set", 1.2e9) == M.parse_value(1.2e9, "k") == M.parse_value("=1.2e9", "k")
    with pytest.raises(ModelError, match="relative change"):
        M.parse_value("thirty", "k")


def test_unknown_keys_and_actuators_are_refused_with_the_nearest_name():
    with pytest.raises(ModelError, match="did you mean 'bulk_modulus'"):
        M.parse("bulk_modulu=-30%")
    with pytest.raises(ModelError, match=r"no actuator 'leg9' \(did you mean 'leg"):
        M.machine_description("platform3", "friction.leg9=x2")
    with pytest.raises(ModelError, match="relative change"):
        M.parse("friction=3")                     # an absolute friction for every actuator means nothing
    with pytest.raises(ModelError, match="unknown mismatch set 'typcal'.*typical"):
        M.parse("typcal")


def test_named_set_round_trips_through_the_parameter_text():
    typical = M.parse("typical")
    assert set(typical) == {"bulk_modulus", "valve_flow_gain", "friction", "payload_mass"}
    assert M.parse(M.as_text(typical)) == typical
    assert M.parse("typical,friction=x3")["friction"] == ("scale", 3.0)
    assert M.parse("none") == {} == M.parse(None)


def test_typical_changes_the_platform_machine_and_not_the_model():
    nominal = copy.deepcopy(read_description("platform3")[1])
    machine = load_plant(M.machine_description("platform3", "typical"), initial=(0.65, 0.0, 0.0))
    model = load_plant("platform3", initial=(0.65, 0.0, 0.0))
    assert read_description("platform3")[1] == nominal                 # the model's description untouched
    assert machine.hyd.fluid.bulk_modulus == pytest.approx(0.7 * model.hyd.fluid.bulk_modulus)
    np.testing.assert_allclose(machine.hyd.params.k_pa, 0.85 * model.hyd.params.k_pa)
    np.testing.assert_allclose(machine.hyd.params.coulomb, 2 * model.hyd.params.coulomb)
    np.testing.assert_allclose(machine.hyd.params.viscous, 2 * model.hyd.params.viscous)
    # the dynamics are linear in the payload's mass (inertia scaled with it): the leg forces holding
    # the pose grow by 20 % of the payload's share, the share being the forces with minus without it
    q, z = np.array([0.7, 0.05, -0.03]), np.zeros(3)
    p = model.platform
    without = copy.deepcopy(read_description("platform3")[1])
    del without["payload"]
    from hydro_dynamics.parallel import Platform3
    bare = Platform3(without, "bare").inverse_dynamics(q, z, z)
    share = p.inverse_dynamics(q, z, z) - bare
    np.testing.assert_allclose(machine.platform.inverse_dynamics(q, z, z) - p.inverse_dynamics(q, z, z),
                               0.2 * share, rtol=1e-9, atol=1e-9)


def test_serial_payload_mismatch_reaches_the_rigid_body_model():
    """hdhsm7's 3 t load +20 %: Pinocchio's model (read from the URDF generated for the machine) is
    600 kg heavier, the nominal URDF is the committed one."""
    path, desc = M.machine_description("hdhsm7", "payload_mass=+20%")
    machine, model = load_plant((path, desc)), load_plant("hdhsm7")
    mass = lambda plant: sum(i.mass for i in plant.robot.model.inertias)    # noqa: E731
    assert mass(machine) - mass(model) == pytest.approx(600.0, rel=1e-9)
    assert machine.robot.urdf_path != model.robot.urdf_path


# -- sensors ---------------------------------------------------------------------------------------------
def sensor_set(**spec):
    return SensorSet.model_validate(spec)


def run_machine(machine, steps, volts=None):
    readings, truths = [], []
    for _ in range(steps):
        readings.append(machine.measure())
        truths.append(machine.plant.outputs())
        machine.set_valves(np.zeros(machine.n_act) if volts is None else volts)
        machine.step()
    return readings, truths


def test_ideal_machine_publishes_the_plant_outputs_exactly():
    plant = load_plant("platform3")
    r, t = run_machine(Machine(plant), 5, np.full(3, 2.0))
    for a, b in zip(r, t):
        for x, y in zip(a, b):
            assert np.array_equal(x, y)


def test_quantisation_and_offset_are_exact():
    res, off = 9.77e-5, 2.0e-4
    m = Machine(load_plant("platform3"), sensor_set(cylinder={"resolution": res, "offset": off}))
    readings, truths = run_machine(m, 30, np.full(3, 3.0))
    for r, t in zip(readings, truths):
        counts = r.position / res
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)          # whole counts
        assert np.all(np.abs(r.position - (t.position + off)) <= res / 2 + 1e-12)
        np.testing.assert_allclose(r.length - r.position, t.length - t.position)   # same pin offset


def test_pressure_noise_has_the_stated_statistics_and_is_reproducible():
    sigma, n = 1.0e5, 4000
    spec = sensor_set(pressure={"noise": sigma})
    plant = load_plant("platform3")
    sensors = Sensors(spec, plant, plant.dt)
    o = plant.outputs()
    rng = np.random.Generator(np.random.PCG64(7))
    errors = np.array([sensors.read(o, rng).p_a - o.p_a for _ in range(n)]).ravel()
    # sample σ: its standard error is σ/√(2N) ≈ 0.65 %; the mean's σ/√N
    assert np.std(errors) == pytest.approx(sigma, rel=0.04)
    assert abs(np.mean(errors)) < 4 * sigma / np.sqrt(errors.size)
    a = Machine(load_plant("hdhsm7"), "rig", seed=3)
    b = Machine(load_plant("hdhsm7"), "rig", seed=3)
    c = Machine(load_plant("hdhsm7"), "rig", seed=4)
    ra, rb, rc = (run_machine(x, 5)[0] for x in (a, b, c))
    assert all(np.array_equal(x.p_a, y.p_a) for x, y in zip(ra, rb))
    assert not np.array_equal(ra[-1].p_a, rc[-1].p_a)


def test_pressure_bandwidth_is_the_sampled_first_order_step_response():
    """A pressure step through the transducer equals 1 − exp(−2π f_c t) at the samples (the exact
    discretisation of a first-order lag for a held input)."""
    f_c, dt = 50.0, 1e-3
    plant = load_plant("platform3")
    sensors = Sensors(sensor_set(pressure={"bandwidth": f_c}), plant, dt)
    state = np.zeros(1)
    y = []
    for _ in range(40):
        state, out = sensors._pressure(np.ones(1), state, np.random.Generator(np.random.PCG64(0)))
        y.append(out[0])
    t = dt * np.arange(1, 41)
    np.testing.assert_allclose(y, 1.0 - np.exp(-2 * np.pi * f_c * t), rtol=1e-12, atol=1e-14)


def test_measurement_and_actuation_delays_are_whole_steps():
    d_m, d_a = 3, 2
    m = Machine(load_plant("platform3"), sensor_set(measurement_delay=d_m, actuation_delay=d_a))
    readings, truths = run_machine(m, 12, np.full(3, 5.0))
    for k in range(12):
        assert np.array_equal(readings[k].q, truths[max(k - d_m, 0)].q)
    m = Machine(load_plant("platform3"), sensor_set(actuation_delay=d_a))
    applied = []
    for k in range(6):
        m.set_valves(np.full(3, float(k + 1)))
        m.step()
        applied.append(m.plant.cmd[0] * 10.0)
    assert applied == pytest.approx([0.0, 0.0, 1.0, 2.0, 3.0, 4.0])
    m.neutral()
    m.step()
    assert np.all(m.plant.cmd == 0.0) and not m.commanded


def test_play_operator_and_deadband_against_their_closed_forms():
    """A triangle 0 → 1 → −1 through a play of width h: the output lags by h/2 after each reversal
    and stays constant for the first h of travel after it."""
    h = 0.4
    u = np.concatenate([np.linspace(0, 1, 101), np.linspace(1, -1, 201)[1:]])
    y, out = np.zeros(1), []
    for x in u:
        y = play(y, np.array([x]), h)
        out.append(y[0])
    out = np.array(out)
    up = u[:101]
    np.testing.assert_allclose(out[:101], np.maximum(up - h / 2, 0.0), atol=1e-12)
    down = u[101:]
    np.testing.assert_allclose(out[101:], np.minimum(down + h / 2, 1 - h / 2), atol=1e-12)
    m = Machine(load_plant("platform3"), sensor_set(valve={"deadband": 0.5}))
    m.set_valves(np.array([0.4, -0.6, 0.0]))
    m.step()
    np.testing.assert_allclose(m.plant.cmd * 10.0, [0.0, -0.6, 0.0])


def test_unmeasured_velocities_are_nan_and_a_bad_set_is_named():
    m = Machine(load_plant("platform3"), "rig")
    r = m.measure()
    assert np.all(np.isnan(r.qd)) and np.all(np.isnan(r.velocity)) and np.all(np.isnan(r.p_a))
    with pytest.raises(ModelError, match="no sensor set 'rgi'.*did you mean 'rig'"):
        Machine(load_plant("platform3"), "rgi")


# -- estimation ------------------------------------------------------------------------------------------
def test_filtered_differentiator_follows_a_ramp_and_a_sine_as_its_transfer_function():
    h, tf, v = 1e-3, 0.01, 0.37
    d = FilteredDifferentiator(h, tf)
    out = [d(np.array([v * k * h]))[0] for k in range(400)]
    assert out[-1] == pytest.approx(v, rel=1e-12)
    # steady state of a sine: |H(e^{iωh})|, arg H of H(z) = (1 − z⁻¹)/((T_f + h) − T_f z⁻¹)
    w = 2 * np.pi * 3.0
    d = FilteredDifferentiator(h, tf)
    k = np.arange(6000)
    y = np.array([d(np.array([np.sin(w * kk * h)]))[0] for kk in k])
    z = np.exp(1j * w * h)
    H = (1 - 1 / z) / ((tf + h) - tf / z)
    expected = np.abs(H) * np.sin(w * k * h + np.angle(H))
    np.testing.assert_allclose(y[3000:], expected[3000:], atol=1e-9 * np.abs(H))


def test_velocity_estimator_fills_only_what_is_not_measured():
    est = VelocityEstimator(1e-3, 0.0)
    m0 = Measurement(0.0, np.zeros(2), np.array([np.nan, np.nan]), np.ones(2), np.ones(2), np.zeros(2),
                     np.array([1.0, 2.0]), np.array([0.5, 0.6]))
    m1 = dataclasses.replace(m0, q=np.array([1e-3, -2e-3]), length=np.array([1.001, 2.0]))
    est(m0)
    out = est(m1)
    np.testing.assert_allclose(out.qd, [1.0, -2.0])               # backward difference (T_f = 0)
    np.testing.assert_array_equal(out.velocity, [0.5, 0.6])       # measured: passed through


# -- calibration on the machine ----------------------------------------------------------------------------
def test_calibration_sees_the_machine_valves_not_the_model():
    """The valves' flow gain −15 % on the machine: the no-load velocity at a given opening is ∝ the
    flow gain, so k1 = u/v identified on the machine is the model's / 0.85 (friction makes it
    approximate: 1 %)."""
    from hydro_control.calibration import calibrate
    model = load_plant("platform3")
    nominal = calibrate(model, loads=())
    on_machine = calibrate(model, loads=(), machine=M.machine_description("platform3", "valve_flow_gain=-15%"))
    np.testing.assert_allclose(on_machine["k1"], nominal["k1"] / 0.85, rtol=0.01)


def test_sensors_sample_every_step_whether_read_or_not():
    """A delayed reading taken only now and then is still d_m steps old (not the last one read)."""
    m = Machine(load_plant("platform3"), sensor_set(measurement_delay=1))
    truths = []
    for k in range(6):
        truths.append(m.plant.outputs())
        m.set_valves(np.full(3, 5.0))
        m.step()
    assert np.array_equal(m.measure().q, truths[-1].q)          # step 6's reading is step 5's state


@pytest.mark.slow
def test_hdhsm_tracking_ranking_supply_and_degradation_on_the_realistic_rig(tmp_path):
    """hdhsm-tracking --short, ideal and with --mismatch typical --sensors rig: backstepping keeps
    the smallest settled ρ on the revolute joints on both rigs (observed 3.4e-2 / 5.0e-2 rad per
    rad/s against PID 5.3e-2 / 9.7e-2 and computed force 6.2e-2 / 9.4e-2); every controller's ρ
    grows on the realistic rig (observed +45 … +116 %); the pump line stays between 200 bar and
    the relief's full-open 270 bar (observed min 221–250, mean 249–260)."""
    from hydro_control.experiments import hdhsm_tracking as H
    ideal = {r["controller"]: r for r in H.run(tmp_path / "ideal", short=True)}
    real = {r["controller"]: r for r in H.run(tmp_path / "real", short=True, mismatch="typical", sensors="rig")}
    for runs in (ideal, real):
        rho = {c: runs[c]["rho_settled"]["revolute"] for c in ("pid_position", "computed_force", "backstepping")}
        assert min(rho, key=rho.get) == "backstepping", rho
        for c in rho:
            sup = runs[c]["supply_pressure_bar"]
            assert 200.0 <= sup["min"] <= sup["mean"] <= 270.0, (c, sup)
    for c in ("pid_position", "computed_force", "backstepping"):
        assert real[c]["rho"] > 1.2 * ideal[c]["rho"], (c, ideal[c]["rho"], real[c]["rho"])
        assert real[c]["sensors"] == "rig" and "bulk_modulus" in real[c]["mismatch"]
    assert (tmp_path / "real" / "series" / "backstepping.csv").is_file()
