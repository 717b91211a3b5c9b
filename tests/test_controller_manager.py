"""hydro_control.controller_manager against the laws (no rclpy): a closed loop on the simulated
machine switches from one controller to another mid-run; a *shadow* of the incoming controller —
the same class and gains — computes on the very same measurements, references and feedforward from
the first step (a controller that had been running all along). The incoming law's first command
equals the shadow's where the law's state is a function of the measurement (or is taken over from
an outgoing law of the same kind), and otherwise differs by exactly the state the law cannot know
(PID: the transfer term, equal to the last command; MCCPM: the contour integral, at most
k1·v_int_max; backstepping: θ̂). And the SwitchController bookkeeping: strictness, states, errors."""
import numpy as np
import pytest

from hydro_control.base import Measurement
from hydro_control.calibration import calibrate
from hydro_control.controller_manager import (ACTIVE, BEST_EFFORT, INACTIVE, STRICT, UNCONFIGURED,
                                              ControllerManager, ManagerError)
from hydro_control.registry import CONTROLLERS
from hydro_control.trajectories import make_reference
from hydro_dynamics.feedforward import load_feedforward
from hydro_sim.model import load_model
from hydro_sim.plant import load_plant
from hydro_sim.sensors import Machine

DT = 1e-3
PLATFORM0 = [0.6, 0.0, 0.0]


@pytest.fixture(scope="module")
def platform():
    model = load_model("platform3", dt=DT)
    return model, calibrate(model)


def switch_run(robot, model, calibration, loads, first, second, *, switch_at, steps, trajectory,
               initial=None, sensors="ideal", gains=None, shadow_gains=None, before_start=None):
    """Closed loop on ``robot``: ``loads`` {name: (type, gains)} loaded and configured, ``first``
    active, a STRICT switch to ``second`` at step ``switch_at``; the shadow (``second``'s type with
    ``shadow_gains``, default its gains) runs all along. → dict of arrays: u (applied), shadow,
    the laws (entry → controller) and the shadow."""
    machine = Machine(load_plant(robot, dt=DT, initial=initial), sensors)
    manager = ControllerManager(model, DT, calibration=calibration)
    for name, (kind, g) in loads.items():
        manager.load(name, kind)
        manager.configure(name, g)
    assert manager.switch([first]) == (True, f"activated {first!r}")
    kind, g = loads[second]
    shadow = ControllerManager(model, DT, calibration=calibration)
    shadow.load("shadow", kind)
    law = shadow.configure("shadow", shadow_gains if shadow_gains is not None else g)
    shadow.switch(["shadow"])
    reference = make_reference(model, trajectory, q0=initial)
    needs_ff = any(CONTROLLERS[k].needs_feedforward for k, _ in loads.values())
    ff_source = load_feedforward(robot).compute if needs_ff else (lambda ref: None)
    u, s = [], []
    for k in range(steps):
        m = Measurement.from_outputs(machine.plant.t, machine.measure())
        ref = reference(k * DT)
        ff = ff_source(ref)
        if k == switch_at:
            if before_start is not None:
                before_start(manager, law)
            ok, message = manager.switch([second], [first], STRICT)
            assert ok, message
        u.append(manager.compute(m, ref, ff).copy())
        s.append(shadow.compute(m, ref, ff).copy())
        machine.set_valves(u[-1])
        machine.step()
    return {"u": np.array(u), "shadow": np.array(s), "manager": manager, "law": law}


def test_a_static_law_gives_at_once_what_it_gives_running_all_along(platform):
    """velocity → computed_force on platform3's T2: computed-force control's command is a function
    of the step's lengths, reference and feedforward: equal to the shadow's bit for bit from the
    switch on."""
    model, cal = platform
    run = switch_run("platform3", model, cal, {"velocity": ("velocity", None), "computed_force": ("computed_force", None)},
                     "velocity", "computed_force", switch_at=300, steps=400, trajectory="T2", initial=PLATFORM0)
    assert np.array_equal(run["u"][300:], run["shadow"][300:])
    assert not np.array_equal(run["u"][:300], run["shadow"][:300])      # before, another law commanded


def test_mccpm_from_another_law_differs_by_the_contour_integral_only(platform):
    """computed_force → computed_force+mccpm: ∫E_r starts at 0, so the first command differs from
    the shadow's by exactly k1·Kiv·∫E_r(shadow), within the stated bound k1·v_int_max."""
    model, cal = platform
    run = switch_run("platform3", model, cal, {"cf": ("computed_force", None), "mccpm": ("computed_force+mccpm", None)},
                     "cf", "mccpm", switch_at=300, steps=301, trajectory="T2", initial=PLATFORM0)
    law, shadow = run["manager"].loaded["mccpm"].controller, run["law"]
    g = law.gains
    k1 = np.broadcast_to(g["k1"], (3,))
    # the shadow's integral before its update of step 300 (its after_saturation added E_r·dt since)
    integral_before = shadow.integral - shadow.last_contour * DT
    expected = -k1 * g["Kiv"] * integral_before
    assert np.allclose(run["u"][300] - run["shadow"][300], expected, rtol=1e-9, atol=1e-12)
    assert np.all(np.abs(run["u"][300] - run["shadow"][300]) <= k1 * g["v_int_max"] + 1e-12)
    assert np.any(np.abs(expected) > 1e-6)                              # the integral was not 0


def test_mccpm_takes_over_the_integral_and_the_velocity_estimates_of_an_mccpm(platform):
    """mccpm (alias a) → mccpm (alias b, the same gains) on the rig's sensors (no velocity sensors:
    the contour error's direction comes from the estimated velocities): the integral and the
    estimator's state are taken over, so the command equals the shadow's bit for bit."""
    model, cal = platform
    run = switch_run("platform3", model, cal, {"a": ("computed_force+mccpm", None), "b": ("computed_force+mccpm", None)},
                     "a", "b", switch_at=300, steps=400, trajectory="T2", initial=PLATFORM0, sensors="rig")
    assert np.array_equal(run["u"], run["shadow"])


def test_without_the_estimator_hand_over_the_velocity_estimates_restart(platform):
    """The reference of the test above: the same switch with the outgoing estimator dropped gives
    another first command (the estimates restart at 0) — the hand-over is what makes it equal."""
    model, cal = platform
    drop = lambda manager, law: manager.loaded["a"].controller.reset_estimator()   # noqa: E731
    run = switch_run("platform3", model, cal, {"a": ("computed_force+mccpm", None), "b": ("computed_force+mccpm", None)},
                     "a", "b", switch_at=300, steps=301, trajectory="T2", initial=PLATFORM0, sensors="rig",
                     before_start=drop)
    assert not np.array_equal(run["u"][300], run["shadow"][300])


def test_adaptive_takes_over_the_friction_estimates(platform):
    """adaptive_computed_force → another adaptive_computed_force (same gains): θ̂ is taken over,
    the command equals the shadow's; from computed_force it starts at the initial θ̂ instead."""
    model, cal = platform
    loads = {"a": ("adaptive_computed_force", None), "b": ("adaptive_computed_force", None),
             "cf": ("computed_force", None)}
    run = switch_run("platform3", model, cal, loads, "a", "b", switch_at=300, steps=400, trajectory="T2",
                     initial=PLATFORM0)
    assert np.array_equal(run["u"], run["shadow"])
    fresh = switch_run("platform3", model, cal, loads, "cf", "b", switch_at=300, steps=301, trajectory="T2",
                       initial=PLATFORM0)
    law = fresh["manager"].loaded["b"].controller
    lo, hi = law._bounds()
    theta0 = np.clip(np.stack([law._per(f"{p}0") for p in ("coulomb", "viscous", "stribeck")], axis=-1), lo, hi)
    assert not np.array_equal(fresh["law"].theta, theta0)                # the shadow has learnt
    assert not np.array_equal(fresh["u"][300], fresh["shadow"][300])


ARM0 = [0.3625, 1.1574, -2.2782, -0.45, 0.0]


@pytest.fixture(scope="module")
def arm():
    return load_model("pbvs_arm5", dt=DT)


def test_pid_takes_over_bumplessly_and_the_transfer_term_decays(arm):
    """backstepping → pid_position on pbvs_arm5 (sine): the PID's first command is the last command
    (|Δu| = 0 at the switch: B₀ = u_last − (P + I + D)), then B decays as exp(−t/T_b); what is left
    of the difference to the shadow PID (which integrated since t = 0) is its integrator and
    derivative-filter state, I starting at 0 (the outgoing law is no PID)."""
    loads = {"bs": ("backstepping", None), "pid": ("pid_position", None)}
    first = switch_run("pbvs_arm5", arm, None, loads, "bs", "pid", switch_at=300, steps=301, trajectory="sine",
                       initial=ARM0)
    assert np.abs(first["u"][300] - first["u"][299]).max() <= 1e-12      # bumpless: no jump (but rounding)
    b0 = first["manager"].loaded["pid"].controller.transfer.copy()
    assert np.abs(b0).max() > 0.01                                       # the laws differ: B carries it
    run = switch_run("pbvs_arm5", arm, None, loads, "bs", "pid", switch_at=300, steps=400, trajectory="sine",
                     initial=ARM0)
    assert np.array_equal(run["u"][:301], first["u"])                    # the same run
    pid, shadow = run["manager"].loaded["pid"].controller, run["law"]
    tb = pid.gains["transfer_time"]
    assert np.allclose(pid.transfer, b0 * np.exp(-99 * DT / tb), rtol=1e-9, atol=1e-15)
    diff = pid.last_unsaturated - shadow.last_unsaturated              # before saturation (the valves' ±limit)
    state = (pid.integral - shadow.integral) + pid.transfer + (pid.d_term["position"] - shadow.d_term["position"])
    assert np.allclose(diff, state, rtol=1e-9, atol=1e-9)               # the difference is that state alone


def test_backstepping_differs_from_one_running_all_along_only_by_its_estimates(arm):
    """The law is a function of the step's measurement, reference and θ̂ = [m̂_p, d̂]: after
    backstepping (alias a, commanding from t = 0, so its θ̂ is the shadow's) → backstepping, θ̂ is
    taken over and the commands equal the shadow's bit for bit; after pid_position it starts from
    the initial θ̂ and the first command differs."""
    loads = {"pid": ("pid_position", None), "a": ("backstepping", None), "bs": ("backstepping", None)}
    run = switch_run("pbvs_arm5", arm, None, loads, "a", "bs", switch_at=200, steps=260, trajectory="sine",
                     initial=ARM0)
    assert np.array_equal(run["u"], run["shadow"])
    fresh = switch_run("pbvs_arm5", arm, None, loads, "pid", "bs", switch_at=200, steps=201, trajectory="sine",
                       initial=ARM0)
    assert not np.array_equal(fresh["u"][200], fresh["shadow"][200])
    assert np.any(fresh["law"].theta != 0.0)                              # the shadow had learnt a d̂


# -- the bookkeeping (SwitchController's semantics) ----------------------------------------------------
@pytest.fixture
def manager(platform):
    model, cal = platform
    m = ControllerManager(model, DT, calibration=cal, inputs={"hydraulics/state", "reference", "feedforward"})
    for name, kind in (("velocity", None), ("computed_force", None), ("soft", "velocity")):
        m.load(name, kind)
    m.configure("velocity")
    m.configure("computed_force")
    return m


def states(m):
    return {e.name: e.state for e in m.loaded.values()}


def test_load_configure_list_unload(manager):
    assert states(manager) == {"velocity": INACTIVE, "computed_force": INACTIVE, "soft": UNCONFIGURED}
    assert manager.loaded["soft"].type == "velocity"
    with pytest.raises(ManagerError, match="already loaded"):
        manager.load("soft", "velocity")
    with pytest.raises(ManagerError, match="not a hydro_control.registry type"):
        manager.load("nonsense")
    with pytest.raises(ManagerError, match="joint_states.*not subscribe"):
        manager.load("backstepping")                    # this node has no joint_states input
    d = manager.describe(manager.loaded["computed_force"])
    assert d["type"] == "hydro_control/computed_force" and d["claimed_interfaces"] == []
    assert "feedforward" in d["required_state_interfaces"] and len(d["required_command_interfaces"]) == 3
    manager.unload("soft")
    assert "soft" not in manager.loaded


def test_strict_refuses_the_whole_request_and_switches_nothing(manager):
    assert manager.switch(["velocity"], [], STRICT)[0]
    ok, message = manager.switch(["computed_force", "soft"], ["velocity"], STRICT)
    assert not ok and "'soft'" in message and "unconfigured" in message and "STRICT" in message
    assert states(manager)["velocity"] == ACTIVE and states(manager)["computed_force"] == INACTIVE
    ok, message = manager.switch(["computed_force"], [], STRICT)                 # velocity stays: a conflict
    assert not ok and "'velocity' commands the valves" in message
    ok, message = manager.switch(["computed_force"], ["nope"], STRICT)
    assert not ok and "'nope'" in message and states(manager)["velocity"] == ACTIVE
    with pytest.raises(ManagerError, match="active"):
        manager.unload("velocity")


def test_best_effort_drops_the_bad_entries(manager):
    assert manager.switch(["velocity"], [], BEST_EFFORT)[0]
    ok, message = manager.switch(["computed_force", "nope"], ["velocity"], BEST_EFFORT)
    assert ok and "activated 'computed_force'" in message and "'nope'" in message
    assert states(manager)["computed_force"] == ACTIVE and states(manager)["velocity"] == INACTIVE
    ok, _ = manager.switch(["computed_force"], [], BEST_EFFORT)                 # already active: no error
    assert ok
    ok, message = manager.switch(["nope", "soft"], [], BEST_EFFORT)              # every entry dropped
    assert not ok and states(manager)["computed_force"] == ACTIVE
    ok, message = manager.switch([], ["computed_force"], 0)                      # 0: BEST_EFFORT
    assert ok and manager.active is None


def test_with_none_active_the_valves_are_neutral_and_a_law_starts_from_neutral(manager, platform):
    model, _ = platform
    plant = load_plant("platform3", dt=DT, initial=PLATFORM0)
    m = Measurement.from_plant(plant)
    ref = make_reference(model, "T2", q0=PLATFORM0)(0.0)
    ff = load_feedforward("platform3").compute(ref)
    assert np.array_equal(manager.compute(m, ref, ff), np.zeros(3))
    manager.switch(["computed_force"])
    u = manager.compute(m, ref, ff)
    fresh = manager.loaded["computed_force"].controller
    assert np.array_equal(u, fresh.update(m, ref, ff))
    assert manager.reference_rows == 3
