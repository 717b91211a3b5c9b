"""The motion supervisor (hydro_control.supervisor, issue 22.2) in-process: the destabilising gains
of the issue trip it — computed force with k2 = 10 V/N (its declared range is [0, 10]) on the
platform3 T2 loop runs 0.24 m off with the valves fully open; it trips on the tracking error within
0.5 s of the error leaving the path tolerance and the valves go neutral; PID with position_kp = 1000
chatters the valves at ±10 V and trips on the saturation time —; a trip holds until reset and a reset
resumes; each rule on synthetic measurements; the defaults from the robot descriptions; a
supervisor that does not trip changes no command. The normal seed runs' margins: tests/test_supervisor_margins.py."""
import logging

import numpy as np
import pytest

from hydro_control.base import Measurement
from hydro_control.registry import load_gains, make_controller
from hydro_control.runner import run_closed_loop
from hydro_control.supervisor import Supervisor, derived_config, relief_setting, travel
from hydro_control.trajectories import make_reference
from hydro_dynamics.feedforward import load_feedforward
from hydro_sim.model import load_model
from hydro_sim.plant import load_plant

START = [0.6, 0.0, 0.0]                      # T2 starts at z = 600 mm


@pytest.fixture(scope="module")
def platform():
    model = load_model("platform3", initial=START)
    return model, load_gains("computed_force", model=model)        # k1, k2 calibrated on the model


def platform_run(model, controller, steps, supervisor):
    plant = load_plant("platform3", initial=START)
    ff = load_feedforward("platform3").compute if controller.needs_feedforward else None
    return plant, run_closed_loop(plant, controller, make_reference(model, "T2", q0=START), steps, ff,
                                  supervisor=supervisor)


def test_k2_10_trips_on_the_tracking_error_within_half_a_second(platform, caplog):
    model, gains = platform
    bad = dict(gains, k2=10.0)                                     # the top of its declared range
    _, free = platform_run(model, make_controller("computed_force", model, bad), 2500, None)
    error = np.abs(free["length_true"] - free["length_ref"])
    assert error.max() > 0.24 and np.mean(np.abs(free["volts"]) >= 10.0) > 0.95   # the run: 0.24 m off, valves open

    sv = Supervisor(model)
    with caplog.at_level(logging.ERROR, "hydro_control.supervisor"):
        plant, log = platform_run(model, make_controller("computed_force", model, bad), 2500, sv)
    trip = sv.trip
    assert trip is not None and trip.rule == "tracking" and sv.trips == 1
    bound = derived_config(model)["tracking_error"]
    assert bound == [pytest.approx(0.25 * 0.4)] * 3               # a quarter of the 400 mm stroke
    # when the true error first left the tolerance, from the log (the plant's lengths and the
    # runner's own reference lengths, not the supervisor's)
    error = np.abs(log["length_true"] - log["length_ref"])
    k_cross = int(np.argmax((error > 0.1).any(axis=1)))
    t_cross, k_trip = log["t"][k_cross], trip.step
    assert 0.0 <= trip.t - t_cross <= 0.5                          # measured: 0.2 s (tracking_time)
    assert trip.actuator in ("leg1", "leg2", "leg3") and f"tracking error of {trip.actuator}" in trip.reason
    assert "path tolerance 0.1 m" in trip.reason
    assert [r.message for r in caplog.records] == [trip.reason]    # one line
    assert np.all(log["volts"][k_trip:] == 0.0) and np.all(np.abs(log["volts"][k_trip - 1]) > 0)
    # the machine stands on neutral valves: the legs move < 1 mm over the last second
    assert np.abs(log["length_true"][-1] - log["length_true"][-1000]).max() < 1e-3
    assert error[k_trip].max() < 0.2                               # stopped well before the 0.24 m



def resetting_run(model, controller, sv, t_reset, steps, good_gains=None):
    """The T2 loop; at ``t_reset`` the test resets the supervisor — with ``good_gains`` also the
    gains put right and the reference held where the machine stands (a new trajectory from the
    current pose, as one restarts after JTC's path tolerance aborted a goal; ideal sensors: the
    pose it measures), else T2 goes on as it was."""
    t2, seen, hold = make_reference(model, "T2", q0=START), {}, []

    def reference(t):
        if t >= t_reset and not hold:
            hold.append(seen["q"].copy())
            if good_gains is not None:
                controller.set_gains(good_gains)
            seen["reset"] = sv.reset()
        if hold and good_gains is not None:
            return np.vstack([hold[0], 0 * hold[0], 0 * hold[0]])
        return t2(t)
    plant = load_plant("platform3", initial=START)
    log = run_closed_loop(plant, controller, reference, steps, load_feedforward("platform3").compute, supervisor=sv,
                          monitor=lambda p: seen.__setitem__("q", p.outputs().q))
    return log, seen["reset"]


def test_a_trip_holds_until_a_reset_which_resumes(platform):
    model, gains = platform
    controller = make_controller("computed_force", model, dict(gains, k2=10.0))
    sv = Supervisor(model, log=None)
    log, said = resetting_run(model, controller, sv, 1.5, 3000, {"k2": gains["k2"]})
    assert "it had tripped: supervisor trip (step 681" in said and sv.trips == 1 and not sv.tripped
    k_reset = 1500
    assert np.all(log["volts"][681:k_reset] == 0.0)               # tripped: neutral until the reset
    assert np.abs(log["volts"][k_reset:]).max() > 0.1              # resumed
    error = np.abs(log["length_true"] - log["length_ref"])
    assert error[-1].max() < 1e-3                                  # and tracks the held pose


def test_a_reset_with_the_fault_still_there_trips_again(platform):
    model, gains = platform
    sv = Supervisor(model, log=None)
    log, said = resetting_run(model, make_controller("computed_force", model, dict(gains, k2=10.0)), sv, 1.2, 1600)
    assert sv.trips == 2 and sv.trip.rule == "tracking" and "not shrinking" in sv.trip.reason
    assert 1.2 < sv.trip.t <= 1.2 + 0.2 + 1e-3                     # tracking_time (+ a step) after the reset
    assert np.all(log["volts"][sv.trip.step:] == 0.0)


def test_pid_kp_1000_chatter_trips_on_the_saturation_time(platform):
    model, _ = platform
    controller = make_controller("pid_position", model, {"position_kp": 1000.0})    # the top of its range
    sv = Supervisor(model, log=None)
    _, log = platform_run(model, controller, 4500, sv)
    trip = sv.trip
    # the default: twice the time a leg needs to run its 400 mm stroke at its no-load speed
    low, high, span, speed = travel(model)
    assert trip is not None and trip.rule == "saturation" and trip.bound == pytest.approx(2 * 0.4 / speed[0])
    assert f"valve of {trip.actuator} at its limit (±10 V)" in trip.reason and "saturation time 3.81 s" in trip.reason
    k = trip.step
    assert trip.t == pytest.approx(trip.bound, abs=0.05)          # at the limit from the start
    window = log["volts"][k - 3000:k, model.hyd.names.index(trip.actuator)]
    assert np.mean(np.abs(window) >= 10.0) > 0.95                 # at the limit …
    assert np.count_nonzero(np.diff(np.sign(window))) > 100       # … at both limits: chatter
    assert np.abs(log["length_true"][:k] - log["length_ref"][:k]).max() < 0.01    # no tracking fault
    assert np.all(log["volts"][k:] == 0.0)


def test_a_supervisor_that_does_not_trip_changes_no_command(platform):
    model, gains = platform
    logs = [platform_run(model, make_controller("computed_force", model, gains), 1500, sv)[1]
            for sv in (None, Supervisor(model))]
    assert np.array_equal(logs[0]["volts"], logs[1]["volts"])
    sv = Supervisor(model, {"enabled": False, "tracking_error": 1e-9})      # disabled: nothing trips
    _, log = platform_run(model, make_controller("computed_force", model, gains), 500, sv)
    assert not sv.tripped and np.array_equal(log["volts"], logs[0]["volts"][:500])


# -- each rule on synthetic samples ---------------------------------------------------------------
def sample(model, t, length, velocity=None, p=5e5, q=None):
    n = model.n_act
    nan = np.full(n, np.nan)
    p = np.broadcast_to(np.asarray(p, float), (n,)).copy()
    return Measurement(t, np.zeros(model.n_mech) if q is None else q, np.zeros(model.n_mech), p, p.copy(),
                       np.zeros(n), np.asarray(length, float), nan if velocity is None else np.asarray(velocity, float))


@pytest.fixture(scope="module")
def p3():
    return load_model("platform3")


def test_pressure_at_the_relief_setting_for_its_time_trips(p3):
    sv = Supervisor(p3, {"pressure_time": 0.5}, log=None)
    assert sv.config["pressure_limit"] == pytest.approx(0.98 * 1.1e6)   # no port relief: the supply's
    length, u = np.full(3, 0.7), np.zeros(3)
    for k in range(400):                                  # 0.4 s at the limit (and a dip): no trip
        sv.supervise(sample(p3, k * 1e-3, length, p=[5e5, 1.09e6, 5e5]), None, lambda: u)
    sv.supervise(sample(p3, 0.4, length, p=5e5), None, lambda: u)
    for k in range(401, 1000):
        sv.supervise(sample(p3, k * 1e-3, length, p=[5e5, 1.09e6, 5e5]), None, lambda: u)
        if sv.tripped:
            break
    assert sv.trip.rule == "pressure" and sv.trip.actuator == "leg2" and sv.trip.t == pytest.approx(0.901)
    assert "chamber pressure of leg2 10.9 bar ≥ 10.78 bar" in sv.trip.reason
    # not measured (NaN, the rig): never a pressure trip
    sv = Supervisor(p3, {"pressure_time": 0.0}, log=None)
    sv.supervise(sample(p3, 0.0, length, p=np.nan), None, lambda: u)
    assert not sv.tripped


def test_an_end_of_travel_approached_at_speed_trips(p3):
    low, high, span, speed = travel(p3)
    assert np.allclose(low, 0.5) and np.allclose(high, 0.9) and np.allclose(span, 0.4)
    cfg = derived_config(p3)
    assert cfg["stop_margin"] == [pytest.approx(0.008)] * 3 and cfg["stop_speed"] == pytest.approx(0.5 * speed)
    down = np.array([-1.0, 0.0, 0.0])                     # volts retracting leg1, towards its lower end
    sv = Supervisor(p3, log=None)
    v = 0.9 * speed[0]
    near = [0.505, 0.7, 0.7]
    sv.supervise(sample(p3, 0.0, near, velocity=[v, 0, 0]), None, lambda: down)          # moving away from it
    sv.supervise(sample(p3, 0.0, near, velocity=[-0.4 * speed[0], 0, 0]), None, lambda: down)   # slowly towards it
    sv.supervise(sample(p3, 0.0, near, velocity=[-v, 0, 0]), None, lambda: -down)         # fast, but braking
    sv.supervise(sample(p3, 0.0, near, velocity=[-v, 0, 0]), None, lambda: 0 * down)      # sagging on neutral valves
    sv.supervise(sample(p3, 0.0, [0.52, 0.7, 0.7], velocity=[-v, 0, 0]), None, lambda: down)   # 20 mm away: not yet
    assert not sv.tripped
    sv.supervise(sample(p3, 0.0, near, velocity=[-v, 0, 0]), None, lambda: down)
    assert sv.trip.rule == "stop" and sv.trip.actuator == "leg1"
    assert "leg1 0.005 m from its end of travel, approaching at" in sv.trip.reason and "driven towards it (-1 V)" in sv.trip.reason
    # without a velocity row: the difference of the lengths (filtered), towards the upper end
    sv = Supervisor(p3, log=None)
    for k in range(200):
        sv.supervise(sample(p3, k * 1e-3, [0.7, 0.7, 0.87 + v * k * 1e-3]), None, lambda: np.array([0.0, 0.0, 2.0]))
        if sv.tripped:
            break
    assert sv.trip.rule == "stop" and sv.trip.actuator == "leg3" and sv.trip.value == pytest.approx(v, rel=0.05)


def test_non_finite_state_reference_or_command_trips(p3):
    u = np.zeros(3)
    length = np.full(3, 0.7)
    sv = Supervisor(p3, log=None)
    sv.supervise(sample(p3, 0.0, length), None, lambda: u)          # NaN velocity: not measured, fine
    sv.supervise(sample(p3, 1e-3, [0.7, np.inf, 0.7]), None, lambda: u)
    assert sv.trip.rule == "non-finite" and sv.trip.actuator == "leg2" and "measured length of leg2 = inf" in sv.trip.reason
    sv = Supervisor(p3, log=None)
    sv.supervise(sample(p3, 0.0, length, p=5e5), None, lambda: u)
    sv.supervise(sample(p3, 1e-3, length, p=[5e5, 5e5, np.nan]), None, lambda: u)      # measured before: a fault
    assert sv.trip.rule == "non-finite" and "measured p_a of leg3 = nan" in sv.trip.reason
    sv = Supervisor(p3, log=None)
    ref = np.zeros((3, 3))
    ref[1, 2] = np.nan
    sv.supervise(sample(p3, 0.0, length), ref, lambda: u)
    assert sv.trip.rule == "non-finite" and "reference row 1 joint 2" in sv.trip.reason
    sv = Supervisor(p3, log=None)
    called = []
    out = sv.supervise(sample(p3, 0.0, length), None, lambda: called.append(1) or np.array([1.0, np.nan, 0.0]))
    assert sv.trip.rule == "non-finite" and np.all(out == 0.0) and called == [1]
    out = sv.supervise(sample(p3, 1e-3, length), None, lambda: called.append(1) or u + 1)
    assert np.all(out == 0.0) and called == [1]                      # tripped: the law is not called


def test_saturation_dips_shorter_than_the_gap_do_not_end_it(p3):
    sv = Supervisor(p3, {"saturation_time": 0.1, "saturation_gap": 0.005}, log=None)
    length = np.full(3, 0.7)
    for k in range(200):                                # ±10 V, 3 ms off the limit every 20 ms
        u = np.array([10.0 if (k // 20) % 2 else -10.0, 0.0, 0.0]) if k % 20 >= 3 else np.zeros(3)
        sv.supervise(sample(p3, k * 1e-3, length), None, lambda: u)
        if sv.tripped:
            break
    assert sv.trip.rule == "saturation" and sv.trip.actuator == "leg1" and sv.trip.t == pytest.approx(0.104)
    sv = Supervisor(p3, {"saturation_time": 0.1, "saturation_gap": 0.002}, log=None)
    for k in range(200):                                # the same with a 2 ms gap: each dip ends it
        u = np.array([10.0, 0.0, 0.0]) if k % 20 >= 3 else np.zeros(3)
        sv.supervise(sample(p3, k * 1e-3, length), None, lambda: u)
    assert not sv.tripped and sv.margins()["saturation"][0] == pytest.approx(0.16)


def test_configuration_is_checked_per_key(p3):
    sv = Supervisor(p3)
    with pytest.raises(ValueError, match=r"supervisor\.tracking_error: must be within \[0, 1000\], got -1"):
        sv.configure({"tracking_error": -1.0})
    with pytest.raises(ValueError, match=r"supervisor\.tracking_eror: unknown key \(did you mean 'tracking_error'\?\)"):
        sv.configure({"tracking_eror": 0.1})
    with pytest.raises(ValueError, match=r"supervisor\.stop_margin: need one value or 3 \(one per actuator: leg1, leg2, leg3\)"):
        sv.configure({"stop_margin": [0.1, 0.2]})
    with pytest.raises(ValueError, match="supervisor.enabled: expected true or false"):
        sv.configure({"enabled": "no"})
    assert sv.config["tracking_error"].tolist() == [0.1] * 3 and sv.enabled          # unchanged
    sv.configure({"tracking_error": [0.01, 0.02, 0.03], "saturation_time": 2})
    assert sv.settings()["tracking_error"] == [0.01, 0.02, 0.03] and sv.settings()["saturation_time"] == [2.0] * 3


def test_defaults_come_from_the_robot_description():
    arm = load_model("hdhsm7")
    low, high, span, speed = travel(arm)
    p = arm.hyd.params
    lo, hi = arm.robot.model.lowerPositionLimit, arm.robot.model.upperPositionLimit
    for i in range(arm.n_act):
        q = [np.clip(np.zeros(arm.n_mech), lo, hi) for _ in range(2)]
        q[0][i], q[1][i] = lo[i], hi[i]
        ends = sorted(arm.actuator_lengths(x, np.zeros(arm.n_mech))[0][i] for x in q)
        if p.kind[i] == 0.0:               # a cylinder: its stroke (its end stops)
            assert (low[i], high[i]) == pytest.approx((p.retracted_length[i], p.retracted_length[i] + p.stroke[i]))
        else:                              # a motor: its joint's limits
            assert (low[i], high[i]) == pytest.approx(tuple(ends))
    # port reliefs at 280 bar on the motors D1, D4, D6, D7; the cylinders: the pump's relief (250 bar)
    assert relief_setting(arm).tolist() == [2.8e7, 2.5e7, 2.5e7, 2.8e7, 2.5e7, 2.8e7, 2.8e7]
    cfg = derived_config(arm)
    assert cfg["tracking_error"] == pytest.approx((0.25 * (high - low)).tolist())
    assert cfg["pressure_limit"] == pytest.approx((0.98 * relief_setting(arm)).tolist())
    # the reason names the actuator and its joint on a serial arm
    assert Supervisor(arm).labels[1] == "D2 (joint H2)"
