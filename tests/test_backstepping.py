"""Backstepping ARC (hydro_control.backstepping) closed around the plant in-process (issue 11).

Tolerances are stated multiples of the errors observed when the tests were written (# observed)."""
import numpy as np
import pinocchio as pin
import pytest

from hydro_control.backstepping import BacksteppingController, thrust_model
from hydro_control.base import GainError, Measurement
from hydro_control.registry import load_gains
from hydro_sim.actuator import load_flow, port_flows
from hydro_sim.plant import load_plant

DT = 1e-3
AMP = np.array([0.3, 0.3, -0.3, 0.5, 0.5])          # within pbvs_arm5's limits (small arm ≤ 0.1)
OMEGA = 2 * np.pi / np.array([4.0, 5.0, 3.0, 3.5, 2.5])


def sines(t, amp=AMP, w=OMEGA):
    """q_d = A(1 − cos ωt): starts at rest at the plant's initial pose, q⃛_d analytic."""
    return np.array([amp * (1 - np.cos(w * t)), amp * w * np.sin(w * t), amp * w ** 2 * np.cos(w * t),
                     -amp * w ** 3 * np.sin(w * t)])


def run(plant, ctrl, reference, seconds, event=None):
    rows = {k: [] for k in ("t", "e", "z3", "thrust", "volts", "theta", "sat")}
    for k in range(int(round(seconds / DT))):
        if event is not None:
            event(plant, k)
        m = Measurement.from_plant(plant)
        ref = reference(plant.t)
        v = ctrl.update(m, ref)
        rows["t"].append(plant.t), rows["e"].append(m.q - ref[0]), rows["z3"].append(ctrl.z3.copy())
        rows["thrust"].append(ctrl.thrust.copy()), rows["volts"].append(v), rows["theta"].append(ctrl.theta.copy())
        rows["sat"].append(ctrl.saturated.copy())
        plant.step(v)
    return {k: np.asarray(v) for k, v in rows.items()}


@pytest.fixture(scope="module")
def sine_run():
    plant = load_plant("pbvs_arm5", dt=DT)
    ctrl = BacksteppingController(plant, load_gains("backstepping", robot="pbvs_arm5"), dt=DT)
    return plant, ctrl, run(plant, ctrl, sines, 4.0)


def test_tracking_error_converges_to_bound(sine_run):
    _, _, log = sine_run
    err = np.abs(log["e"])
    late = err[len(err) // 2:].max(axis=0)
    # observed (2–4 s): 2.5e-5, 2.0e-4, 6.1e-4, 1.1e-3, 1.06e-2 rad (gripper: Coulomb 0.5 N·m on 1.7e-3 kg·m²)
    bound = np.array([3e-4, 2e-3, 6e-3, 8e-3, 5e-2])              # ≈ 5–10× observed
    assert np.all(late <= bound), late
    assert np.all(np.isfinite(err))


def test_thrust_error_tracks(sine_run):
    _, _, log = sine_run
    half = len(log["t"]) // 2
    rms_z3 = np.sqrt(np.mean(log["z3"][half:] ** 2, axis=0))
    scale = np.abs(log["thrust"][half:]).max(axis=0)
    # observed z3 RMS / peak thrust (2–4 s): 1.5e-2, 1.1e-2, 1.7e-2, 2.0e-2, 7.5e-2 (gripper, stick-slip)
    assert np.all(rms_z3 <= np.array([0.1, 0.1, 0.1, 0.1, 0.3]) * scale), rms_z3 / scale   # 4–9× observed


def test_saturation_respected_in_normal_and_forced_runs(sine_run):
    plant, ctrl, log = sine_run
    assert np.all(np.abs(log["volts"]) <= plant.hyd.input_range + 1e-12)
    fast = load_plant("pbvs_arm5", dt=DT)
    c = BacksteppingController(fast, load_gains("backstepping", robot="pbvs_arm5"), dt=DT)
    amp = np.array([1.5, 0.0, 0.0, 0.0, 0.0])                       # 1.5 rad at 3 rad/s on the swing
    flog = run(fast, c, lambda t: sines(t, amp, np.full(5, 2.0)), 0.5)
    assert flog["sat"][:, 0].any(), "the forced run must saturate the swing valve"
    assert np.all(np.abs(flog["volts"]) <= fast.hyd.input_range + 1e-12)
    assert np.allclose(np.abs(flog["volts"][flog["sat"][:, 0], 0]), fast.hyd.input_range[0], rtol=0, atol=1e-12)


def test_flow_inversion_reproduces_the_command(sine_run):
    plant, ctrl, _ = sine_run
    m = Measurement.from_plant(plant)
    ctrl.update(m, sines(plant.t))
    w_a, w_b = ctrl.weights
    checked = 0
    for i, a in enumerate(plant.hyd.params):
        if ctrl.saturated[i]:
            continue
        q = load_flow(a, ctrl.opening[i], m.p_a[i], m.p_b[i], ctrl.p_supply, plant.hyd.fluid, w_a[i], w_b[i])
        assert abs(q - ctrl.flow_command[i]) <= 1e-9 * max(abs(ctrl.flow_command[i]), 1.0), (i, q)  # observed 0
        checked += 1
    assert checked >= 3


def test_thrust_rate_model_matches_the_plant():
    """Ḟ = w_A Q_A + w_B Q_B + f₀ (eq. 2) against the plant's own thrust rate (finite difference)."""
    for name in ("pbvs_arm5", "hdhsm7"):
        plant = load_plant(name, dt=1e-3)
        n = plant.n_act
        for k in range(300):
            plant.step(3 * np.sin(np.arange(n) + 0.01 * k))
        m = Measurement.from_plant(plant)
        out = np.zeros((n, 5))
        thrust_model(plant.hyd.P, plant.hyd.fluid_array, m.length - plant.hyd.params.retracted_length,
                     m.velocity, m.p_a, m.p_b, out)
        p_s = plant.supply_pressure()
        pred = np.empty(n)
        for i, a in enumerate(plant.hyd.params):
            q_a, q_b = port_flows(a, m.spool[i], m.p_a[i], m.p_b[i], p_s, plant.hyd.fluid)
            pred[i] = out[i, 1] * q_a + out[i, 2] * q_b + out[i, 3]
        plant.dt = 1e-7
        plant.step(None)
        m2 = Measurement.from_plant(plant)
        out2 = np.zeros((n, 5))
        thrust_model(plant.hyd.P, plant.hyd.fluid_array, m2.length - plant.hyd.params.retracted_length,
                     m2.velocity, m2.p_a, m2.p_b, out2)
        fd = (out2[:, 0] - out[:, 0]) / 1e-7
        # observed ≤ 1.8e-5 of the largest rate (the finite difference's own O(dt) error)
        assert np.all(np.abs(pred - fd) <= 2e-4 * np.abs(fd).max()), (name, pred, fd)


def test_payload_regressor_is_the_payload_dynamics():
    plant = load_plant("pbvs_arm5", dt=DT)
    ctrl = BacksteppingController(plant, load_gains("backstepping", robot="pbvs_arm5"), dt=DT)
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(-0.5, 0.1, 5), rng.normal(size=5), rng.normal(size=5)
    bare = pin.rnea(ctrl.pin_model, ctrl.pin_data, q, qd, qdd).copy()
    phi = ctrl._payload_regressor(q, qd, qd, qdd)
    plant.robot.add_payload(2.5)                          # the plant's model, not the controller's copy
    loaded = plant.robot.inverse_dynamics(q, qd, qdd)
    assert np.allclose(2.5 * phi, loaded - bare, rtol=0, atol=1e-9 * np.abs(loaded).max())  # observed ~1e-13


def test_adaptation_bounded_under_wrong_estimate_and_payload_change():
    plant = load_plant("pbvs_arm5", dt=DT)
    gains = dict(load_gains("backstepping", robot="pbvs_arm5"), payload_initial=5.0, gamma_payload=200.0)   # true payload: 0
    ctrl = BacksteppingController(plant, gains, dt=DT)

    def add_payload(p, k):
        if k == 2000:
            p.robot.add_payload(3.0)                      # unknown to the controller (its model is a copy)

    log = run(plant, ctrl, sines, 4.0, event=add_payload)
    th = log["theta"]
    assert np.all(th >= ctrl.theta_lo - 1e-12) and np.all(th <= ctrl.theta_hi + 1e-12)
    assert th[:, 0].min() < 4.0, "the wrong payload estimate must move (observed: down to 0 before t = 2 s)"
    assert th[2000:, 0].max() > th[1999, 0], "the estimate must rise after the 3 kg payload is added"
    late = np.abs(log["e"][3000:]).max(axis=0)
    # observed (3–4 s, 3 kg on): 5.4e-4, 1.5e-4, 1.7e-3, 1.8e-2 (wrist carries the payload), 1.1e-2 rad
    assert np.all(late <= np.array([2e-3, 1e-3, 6e-3, 6e-2, 5e-2])), late   # ≈ 3–6× observed


@pytest.mark.parametrize("gains, key", [({"k1": -1.0}, "k1"), ({"k3": 500.0}, "k3"), ({"bogus": 1.0}, "bogus"),
                                        ({"payload_min": 3.0, "payload_max": 1.0}, "payload_min"),
                                        ({"payload_initial": 9.0, "payload_max": 5.0}, "payload_initial"),
                                        ({"k2": [1.0, 2.0]}, "k2")])
def test_bad_gain_refused_naming_the_key(gains, key):
    plant = load_plant("pbvs_arm5", dt=DT)
    ctrl = BacksteppingController(plant, {}, dt=DT)
    before = dict(ctrl.gains)
    with pytest.raises(GainError, match=key):
        ctrl.set_gains(gains)
    assert ctrl.gains == before
    with pytest.raises(GainError, match=key):
        BacksteppingController(plant, gains, dt=DT)


def test_hdhsm7_short_drive_run():
    from hydro_control.experiments.hdhsm_tracking import drive_reference
    plant = load_plant("hdhsm7", dt=DT)
    ctrl = BacksteppingController(plant, load_gains("backstepping", robot="hdhsm7"), dt=DT)
    log = run(plant, ctrl, lambda t: drive_reference(plant.robot, t), 0.5)
    err = np.abs(log["e"]).max(axis=0)
    # observed max over 0–0.5 s: H1 1.7e-2 rad, H4 1.3e-2, H7 2.5e-2, the others ≤ 1e-3
    assert np.all(err <= 0.1), err                                   # 4× the worst observed
    assert np.all(np.abs(log["volts"]) <= plant.hyd.input_range + 1e-12)


@pytest.mark.slow
def test_experiment_short(tmp_path):
    import json
    from hydro_control.experiments import available
    runs = available()["hdhsm-tracking"].run(tmp_path, short=True)
    names = [r["controller"] for r in runs]
    assert names == ["ideal_actuator_open_loop", "ideal_actuator", "pid_position", "computed_force", "backstepping"]
    ideal = runs[1]
    assert max(ideal["max_error"]) <= 1e-4 and ideal["reproduces"]      # observed 2e-12 over 6 s
    assert max(ideal["stabiliser_torque_fraction"]) <= 1e-6             # observed 5e-9
    assert json.loads((tmp_path / "metrics.json").read_text())[4]["controller"] == "backstepping"
    assert (tmp_path / "table.md").is_file() and (tmp_path / "backstepping.png").is_file()


class _WithoutFdot(BacksteppingController):
    """The same law with the computable thrust-rate feedforward Ḟ_dc dropped (u_Q loses its first
    term): the second evaluation of F_d, along the motion, returns the first."""

    def update(self, m, reference=None, feedforward=None):
        self._first = None
        return super().update(m, reference, feedforward)

    def _desired_thrust(self, *args):
        if self._first is None:
            self._first = super()._desired_thrust(*args)
        return self._first


def test_the_thrust_rate_feedforward_is_what_tracks(sine_run):
    """Ablation (issue 19): without Ḟ_dc (step 2 of the design) the thrust lags its demand and the
    joints with the largest thrust rates track worse. Observed (2–4 s): max |e| of joints 1 and 4
    2.5e-5 → 1.3e-4 rad (5.1×) and 1.06e-3 → 3.2e-3 (3.1×); RMS z3 0.19 → 0.70 N·m, 0.086 → 0.17."""
    _, _, full = sine_run
    plant = load_plant("pbvs_arm5", dt=DT)
    ablated = run(plant, _WithoutFdot(plant, load_gains("backstepping", robot="pbvs_arm5"), dt=DT), sines, 4.0)
    half = len(full["t"]) // 2
    err = lambda log: np.abs(log["e"][half:]).max(axis=0)                        # noqa: E731
    z3 = lambda log: np.sqrt(np.mean(log["z3"][half:] ** 2, axis=0))            # noqa: E731
    for j in (0, 3):
        assert err(ablated)[j] >= 2.0 * err(full)[j], (j, err(full), err(ablated))
        assert z3(ablated)[j] >= 1.5 * z3(full)[j], (j, z3(full), z3(ablated))
