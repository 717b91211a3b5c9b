"""The compiled platform (hydro_dynamics.parallel_kernels, hydro_sim.platform_kernels) against the
numpy reference Platform3 and the numpy-path PlatformPlant: leg states, inverse and forward
dynamics, M, J⁻¹ and energy on the thesis trajectories T1–T4 and random states to ≤ 1e-10 relative;
the power balance of tests/test_parallel.py on the compiled model; the plant's trajectory (constant
supply and pump) equal to round-off; errors raised as by the reference."""
import copy

import numpy as np
import pytest

from hydro_dynamics.compiled_platform import CompiledPlatform3
from hydro_dynamics.parallel import (PLATFORM_TRAJECTORIES, Platform3, PlatformError, load_platform,
                                     platform_trajectory)
from hydro_sim.plant import PlatformPlant
from test_parallel import power_balance, random_poses, smooth

P = load_platform("platform3")
F = CompiledPlatform3(P)
REL = 1e-10
LEG_FIELDS = ("a", "r", "n", "length", "a_dot", "a_ddot", "rate", "acc", "omega", "alpha")


def rel_error(fast, ref):
    """max |fast − ref| relative to max |ref| (absolute where ref is all zero)."""
    fast, ref = np.asarray(fast, dtype=float), np.asarray(ref, dtype=float)
    return np.abs(fast - ref).max() / max(np.abs(ref).max(), 1.0 if not ref.any() else 0.0)


def states():
    """(q, q̇, q̈) along T1–T4 (50 instants each over 10 s), the smooth case and random states."""
    t = np.linspace(0.0, 10.0, 50)
    for name in PLATFORM_TRAJECTORIES:
        q, qd, qdd, _ = platform_trajectory(name, t)
        yield from zip(q, qd, qdd)
    yield from zip(*smooth(np.linspace(0.0, 5.0, 20)))
    rng = np.random.default_rng(11)
    for q in random_poses(100, seed=12):
        yield q, rng.normal(size=3) * 0.5, rng.normal(size=3) * 2.0


def test_leg_states_inverse_and_forward_dynamics_equal_the_reference():
    worst = {}

    def keep(key, fast, ref):
        worst[key] = max(worst.get(key, 0.0), rel_error(fast, ref))

    rng = np.random.default_rng(5)
    count = 0
    for q, qd, qdd in states():
        ref, fast = P.legs(q, qd, qdd), F.legs(q, qd, qdd)
        for field in LEG_FIELDS:
            keep(field, getattr(fast, field), getattr(ref, field))
        keep("J⁻¹", F.inverse_jacobian(q), P.inverse_jacobian(q))
        for payload in (None, 0, 20.0):
            forces = P.inverse_dynamics(q, qd, qdd, payload)
            keep("inverse dynamics", F.inverse_dynamics(q, qd, qdd, payload), forces)
            keep("mass matrix", F.mass_matrix(q, payload), P.mass_matrix(q, payload))
            applied = forces + rng.normal(size=3) * 200.0          # not the inverse-dynamics forces
            keep("forward dynamics", F.forward_dynamics(q, qd, applied, payload),
                 P.forward_dynamics(q, qd, applied, payload))
        keep("gravity-free inverse dynamics", F.inverse_dynamics(q, qd, qdd, gravity=np.zeros(3)),
             P.inverse_dynamics(q, qd, qdd, gravity=np.zeros(3)))
        keep("energy", F.energy(q, qd), P.energy(q, qd))
        count += 1
    assert count == 4 * 50 + 20 + 100
    for key, error in worst.items():
        assert error <= REL, (key, error)       # observed 3.5e-15 (forward dynamics), ≤ 7.5e-16 the rest


@pytest.mark.parametrize("case", ["smooth", "T2", "T4"])
@pytest.mark.parametrize("model", ["numpy", "compiled"])
def test_power_balance_on_both_paths(model, case):
    """tests/test_parallel.py's Σ F_i·l̇_i = d/dt(T + U), with the compiled inverse dynamics, leg
    velocities and energy."""
    error, scale = power_balance(P if model == "numpy" else F, case)
    assert scale > 1.0
    assert error <= 1e-9 * scale                     # observed 3.3e-11·scale (T4), the same on both paths


def test_unreachable_and_singular_poses_raise_as_the_reference():
    with pytest.raises(PlatformError, match="leg 1 length .* outside"):
        F.inverse_dynamics([0.3, 0.0, 0.0], np.zeros(3), np.zeros(3))
    with pytest.raises(PlatformError, match="unreachable"):
        F.forward_dynamics([1.2, 0.0, 0.0], np.zeros(3), np.zeros(3))
    from scipy.optimize import brentq
    # a singular pose (det J⁻¹ = 0) with every leg length in range: the legs' limits widened
    wide = copy.deepcopy(P.description)
    wide["legs"]["min_length"], wide["legs"]["stroke"] = 0.32, 1.0      # lengths there: 0.35–0.88 m
    pw = Platform3(wide)
    alpha = brentq(lambda a: np.linalg.det(pw.inverse_jacobian([0.55, a, 0.5])), -1.2, -0.8, xtol=1e-15)
    with pytest.raises(PlatformError, match="singular"):
        pw.inverse_dynamics([0.55, alpha, 0.5], np.zeros(3), np.zeros(3))
    with pytest.raises(PlatformError, match="singular"):
        CompiledPlatform3(pw).inverse_dynamics([0.55, alpha, 0.5], np.zeros(3), np.zeros(3))


def pump_platform():
    desc = copy.deepcopy(P.description)
    desc["hydraulics"]["supply"] = {"type": "pump", "pressure": 1.1e6, "pump_flow": 2.0e-4,
                                    "line_volume": 2.0e-3, "cracking_pressure": 1.1e6,
                                    "full_open_pressure": 1.2e6, "relief_flow_gain": 5.0e-7,
                                    "relief_time_constant": 0.005}
    return Platform3(desc)


def run(plant, seconds):
    phase = np.array([0.0, 2.1, 4.2])
    out = []
    for _ in range(round(seconds / plant.dt)):
        plant.step(8.0 * np.sin(2 * np.pi * 2.0 * plant.t + phase))
        out.append(plant.y.copy())
    return np.array(out)


@pytest.mark.parametrize("supply", ["constant", "pump"])
def test_plant_fast_path_equals_the_numpy_path(supply):
    """0.5 s of valve sines (8 V, 2 Hz, 120° apart) through both paths from the same reset."""
    platform = P if supply == "constant" else pump_platform()
    fast, ref = PlatformPlant(platform, fast=True), PlatformPlant(platform, fast=False)
    assert fast.substeps == ref.substeps and np.array_equal(fast.y, ref.y)
    assert fast.pump == (supply == "pump")
    y_fast, y_ref = run(fast, 0.5), run(ref, 0.5)
    assert np.ptp(y_ref[:, 0]) > 1e-3 and np.ptp(y_ref[:, 2]) > 1e-2      # it moves: z and β
    if supply == "pump":
        assert np.ptp(y_ref[:, -2]) > 0.0                                  # the line content varies
    n = 6 + 3 * 6
    scale = np.abs(y_ref).max(axis=0)
    diff = np.abs(y_fast - y_ref).max(axis=0)
    assert diff[:3].max() <= 1e-13            # m, rad: observed 1.4e-15 (constant), 1.6e-15 (pump)
    assert diff[3:6].max() <= 3e-11           # m/s, rad/s: observed 1.5e-13, 2.5e-13
    assert np.all(diff[6:n] <= 1e-12 * scale[6:n])  # actuator states: observed 2e-15 relative
    if supply == "pump":
        assert np.all(diff[n:] <= 1e-10 * scale[n:])  # line content, relief opening: observed 3.1e-12
    # what the plant publishes
    a, b = fast.outputs(), ref.outputs()
    for name in a._fields:
        assert np.allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-12), name


def test_plant_rhs_equals_the_numpy_path_and_errors_match():
    fast, ref = PlatformPlant(P, fast=True), PlatformPlant(P, fast=False)
    rng = np.random.default_rng(2)
    for q in random_poses(10, seed=3):
        y = fast.y.copy()
        y[:3], y[3:6] = q, rng.normal(size=3) * 0.2
        cmd = rng.uniform(-1, 1, size=3)
        d_fast, d_ref = fast.rhs(y, cmd), ref.rhs(y, cmd)
        assert np.all(np.abs(d_fast - d_ref) <= 1e-10 * np.abs(d_ref) + 1e-300), (d_fast, d_ref)
    for plant in (fast, ref):          # a pose out of the legs' reach: the reference's error
        plant.y[:3] = (0.3, 0.0, 0.0)
        with pytest.raises(PlatformError, match="leg 1 length .* outside"):
            plant.step()


def test_external_leg_force_on_both_paths():
    """An external load (equivalent leg forces, the milling disturbance's input) enters the fast and
    the numpy forward dynamics alike and moves the platform: 0.3 s of valve sines with a 300 N
    load on leg 1 and −200 N on leg 3."""
    fast, ref = PlatformPlant(P, fast=True), PlatformPlant(P, fast=False)
    free = PlatformPlant(P, fast=True)
    for plant in (fast, ref):
        plant.external_leg_force[:] = [300.0, 0.0, -200.0]
    y_fast, y_ref, y_free = run(fast, 0.3), run(ref, 0.3), run(free, 0.3)
    assert np.abs(y_fast[:, :3] - y_ref[:, :3]).max() <= 1e-13
    assert np.abs(y_fast[:, :3] - y_free[:, :3]).max() > 1e-5        # the load did something


@pytest.mark.slow
@pytest.mark.parametrize("fast", [True, False])
def test_legs_driven_into_both_end_stops_stay_at_them(fast):
    """Full valve opening out, then in, then one leg against the others: each leg rests on its stop
    (0.5 / 0.9 m) instead of failing the run. (The RK stages used to check the leg range and a stage
    that reached 1e-12 m past a stop raised PlatformError: a closed loop on T2 run past its 20 s,
    which leaves the workspace, killed the plant with a traceback.)"""
    plant = PlatformPlant(P, fast=fast)
    lengths = []
    # all legs reach the upper stop 1.69 s after the start and the lower one 2.34 s after the reversal:
    # each phase lasts ~0.5 s longer, resting on the stop
    out, back, one = 2.2, 3.0, 1.0
    for volts, seconds in (((10.0, 10.0, 10.0), out), ((-10.0, -10.0, -10.0), back), ((10.0, -10.0, -10.0), one)):
        for _ in range(round(seconds / plant.dt)):
            plant.step(np.array(volts))
            lengths.append(P.leg_lengths(plant.y[:3], check=False))
        assert np.all(np.isfinite(plant.y))
    lengths = np.array(lengths)
    n1, n2 = round(out / plant.dt), round((out + back) / plant.dt)
    assert lengths.min() >= P.min_length - 1e-9 and lengths.max() <= P.max_length + 1e-9
    assert lengths[n1 - 1].min() == pytest.approx(P.max_length, abs=1e-6)      # all out, on the upper stop
    assert lengths[n2 - 1].max() == pytest.approx(P.min_length, abs=1e-6)      # all in, on the lower stop
    assert lengths[-1, 0] > lengths[n2 - 1, 0] + 0.05                          # leg 1 out again, the others held


def test_a_state_out_of_the_legs_reach_still_raises():
    for fast in (True, False):
        plant = PlatformPlant(P, fast=fast)
        plant.y[:3] = (0.3, 0.0, 0.0)
        with pytest.raises(PlatformError, match="leg 1 length .* outside"):
            plant.step()
