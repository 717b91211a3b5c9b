"""Adaptive computed force (thesis ch. 6, issue 11) on platform3 with leg friction the controller does
not know (experiment ``adaptive``: Coulomb 80 N, viscous 1500 N·s/m per leg, the multisine
reference). In-process closed loops; bounds are stated as multiples of the observed values
(# observed).
"""
import numpy as np
import pytest

from hydro_control.adaptive import AdaptiveComputedForce, friction_regressor, plant_friction_parameters
from hydro_control.base import GainError
from hydro_control.calibration import calibrate
from hydro_control.experiments import adaptive as X
from hydro_control.registry import make_controller, read_gains_file

DURATION = 10.0            # s: two periods of the multisine


@pytest.fixture(scope="module")
def model():
    return X.make_plant()


@pytest.fixture(scope="module")
def runs(model):
    cal = calibrate(model)
    return {key: X.run_one(key, DURATION, model, cal) for key in X.CONTROLLERS}


def test_plant_has_the_stated_friction(model):
    truth = plant_friction_parameters(model)
    assert np.allclose(truth, [[80.0, 1500.0, 0.0]] * 3)
    assert np.allclose(plant_friction_parameters(X.make_plant(friction=False)), [[20.0, 200.0, 10.0]] * 3)


@pytest.mark.slow
def test_parameters_converge_to_the_plant_friction(runs):
    """From θ̂(0) = 0 the estimates approach the plant's F_c, F_v within 10 s: F_v within 10 %
    (observed ≤ 5 %), F_c within 40 % (observed ≤ 22 %, biased high: the steady orifice inversion
    ignores the valve lag, the laminar region and the oil compliance), and the distance to the truth
    shrinks to < 0.25 of the initial one in every component (observed ≤ 0.22)."""
    r, _, rec = runs["adaptive_computed_force"]
    truth = np.asarray(r["true_theta"])
    th = np.asarray(rec.theta)
    final = th[-1]
    rel = np.abs(final[:, :2] - truth[:, :2]) / truth[:, :2]
    assert np.all(rel[:, 1] < 0.10), rel
    assert np.all(rel[:, 0] < 0.40), rel
    assert np.all(np.abs(final[:, :2] - truth[:, :2]) < 0.25 * np.abs(th[0, :, :2] - truth[:, :2])), final
    # settling: over the second period the estimates move < 0.3 × as much as over the first (observed ≤ 0.13)
    t = np.asarray(rec.t)
    move = [np.ptp(th[(t >= t0) & (t < t0 + X.PERIOD), :, :2], axis=0) for t0 in (0.0, DURATION - X.PERIOD)]
    assert np.all(move[1] < 0.3 * move[0]), move
    assert max(r["saturation_fraction"]) == 0.0


@pytest.mark.slow
def test_iae_after_adaptation_below_computed_force(runs):
    """Last period: every cylinder's IAE of the adaptive law < 0.4 × plain computed force (observed
    ≈ 0.1) and < 0.4 × the same law with Γ = 0 (observed ≈ 0.08) — the adaptation's own share —
    and < 0.4 × its own first period (observed ≈ 0.16). The two fixed laws do not improve."""
    a = runs["adaptive_computed_force"][0]
    c = runs["computed_force"][0]
    o = runs["orifice_no_adaptation"][0]
    last, first = np.array(a["iae_last_window_mm_s"]), np.array(a["iae_first_window_mm_s"])
    assert np.all(last < 0.4 * np.array(c["iae_last_window_mm_s"])), (last, c["iae_last_window_mm_s"])
    assert np.all(last < 0.4 * np.array(o["iae_last_window_mm_s"])), (last, o["iae_last_window_mm_s"])
    assert np.all(last < 0.4 * first), (first, last)
    for r in (c, o):
        assert sum(r["iae_last_window_mm_s"]) > 0.9 * sum(r["iae_first_window_mm_s"])


def _run_adaptive(model, gains, duration):
    from hydro_control.computed_force import PlatformFeedforward
    from hydro_control.runner import run_closed_loop

    plant = X.make_plant()
    ctrl = make_controller("adaptive_computed_force", model, gains, dt=plant.dt)
    rec = X.Recorder(ctrl)
    log = run_closed_loop(plant, rec, X.multisine(), int(round(duration / plant.dt)),
                          feedforward=PlatformFeedforward(model))
    return np.asarray(rec.theta), log


def test_projection_keeps_estimates_in_bounds(model):
    """A wrong initial guess (far above the box) and Γ × 1000: every estimate stays in its box at
    every step and the box is reached (projection active). The same gains without the box leave it
    (so the box, not the law, is what bounds them)."""
    base = read_gains_file("adaptive_computed_force")
    fast = dict(base, gamma_coulomb=1000 * base["gamma_coulomb"], gamma_viscous=1000 * base["gamma_viscous"],
                gamma_stribeck=1e12, coulomb0=400.0, viscous0=9000.0, stribeck0=-50.0)
    box = dict(coulomb_min=10.0, coulomb_max=150.0, viscous_min=100.0, viscous_max=3000.0,
               stribeck_min=-20.0, stribeck_max=20.0)
    th, log = _run_adaptive(model, dict(fast, **box), 2.0)
    lo = np.array([box["coulomb_min"], box["viscous_min"], box["stribeck_min"]])
    hi = np.array([box["coulomb_max"], box["viscous_max"], box["stribeck_max"]])
    assert np.all(np.isfinite(th))
    assert np.all(th >= lo - 1e-12) and np.all(th <= hi + 1e-12), (th.min(axis=(0, 1)), th.max(axis=(0, 1)))
    assert np.allclose(th[0, :, 0], hi[0]) and np.allclose(th[0, :, 1], hi[1])   # the guess, projected
    assert np.any(np.isclose(th, lo)) or np.any(np.isclose(th[1:], hi))
    assert np.all(np.isfinite(log["length"]))
    wide = dict(coulomb_min=-1e4, coulomb_max=1e4, viscous_min=-1e6, viscous_max=1e6,
                stribeck_min=-1e4, stribeck_max=1e4)
    th_wide, _ = _run_adaptive(model, dict(fast, **wide), 2.0)
    assert np.any(th_wide < lo - 1.0) or np.any(th_wide > hi + 1.0)


def test_law_sign_and_regressor(model):
    """One step by hand: a leg that lags while extending (x < x_d, ẋ_d > 0) raises F_c and F_v;
    leading lowers them; Y = [tanh(v/v_t), v, e^(−(v/v_s)²)·tanh(v/v_t)]."""
    from hydro_control.base import Measurement

    Y = friction_regressor(np.array([0.05, -0.05, 0.0]), 1e-3, 0.01)
    assert np.allclose(Y[0], [np.tanh(50), 0.05, np.exp(-25) * np.tanh(50)])
    assert np.allclose(Y[1], -Y[0]) and np.allclose(Y[2], 0.0)
    plant = X.make_plant()
    ref = np.zeros((4, 3))
    ref[0], ref[1, 0] = X.Q0, 0.05                    # z rising at 50 mm/s: every leg extends
    length, rate = model.actuator_lengths(ref[0], ref[1])
    assert np.all(rate > 0)
    from hydro_control.computed_force import PlatformFeedforward
    ff = PlatformFeedforward(model)(ref)
    for offset, sign in ((-1e-3, +1), (+1e-3, -1)):
        ctrl = AdaptiveComputedForce(model, {"coulomb0": 50.0, "viscous0": 500.0}, dt=1e-3)
        m = Measurement.from_plant(plant)
        m.length = np.asarray(length) + offset
        m.velocity = np.asarray(rate)
        before = ctrl.theta.copy()
        ctrl.update(m, ref, ff)
        change = ctrl.theta[:, :2] - before[:, :2]
        assert np.all(sign * change > 0), (offset, change)


def test_gains_file_and_bad_gains_refused(model):
    """The gains file is complete and valid; bad gains raise GainError naming the key, and a refused
    run-time change keeps the old gains."""
    gains = read_gains_file("adaptive_computed_force")
    assert set(gains) <= set(AdaptiveComputedForce.GAINS)
    ctrl = make_controller("adaptive_computed_force", model)
    assert isinstance(ctrl, AdaptiveComputedForce) and ctrl.gains["valve_model"] == 1
    for bad, key in (({"gamma_coulomb": -1.0}, "gamma_coulomb"), ({"gama_viscous": 1.0}, "gama_viscous"),
                     ({"coulomb_min": 200.0, "coulomb_max": 100.0}, "coulomb_min"),
                     ({"measured_velocity": 0.5}, "measured_velocity"),
                     ({"v_tanh": 0.0}, "v_tanh"),
                     ({"valve_model": 0, "k2": 0.0}, "k2")):
        with pytest.raises(GainError, match=key):
            AdaptiveComputedForce(model, bad)
        old = dict(ctrl.gains)
        with pytest.raises(GainError, match=key):
            ctrl.set_gains(bad)
        assert ctrl.gains == old
    ctrl.theta[:] = 400.0
    ctrl.set_gains({"coulomb_max": 100.0})                # a valid change re-projects θ̂
    assert np.all(ctrl.theta[:, 0] <= 100.0)
