"""Hydraulic actuator validation against closed forms and an independent integrator (issue 4)."""
import copy
import math

import numpy as np
import pytest
import yaml

from hydro_common.paths import robots_directory
from hydro_sim import actuator as A
from hydro_sim import kernels as K
from hydro_sim.hydraulics import fluid_params
from hydro_sim.plant import ActuatorBench

BENCH = yaml.safe_load((robots_directory() / "hydroid_bench.yaml").read_text())


def bench(dt=1e-3, **changes):
    """The seed-002 bench with changes: 'bench.x' or 'cyl.x' or 'fluid.x' or 'valve.x' keys."""
    desc = copy.deepcopy(BENCH)
    cyl = desc["hydraulics"]["actuators"]["cylinder"]
    where = {"bench": desc["bench"], "cyl": cyl, "fluid": desc["hydraulics"]["fluid"], "valve": cyl["valve"],
             "friction": cyl["friction"], "leak": cyl["leakage"], "supply": desc["hydraulics"]["supply"]}
    for key, value in changes.items():
        group, name = key.split("__")
        where[group][name] = value
    return ActuatorBench(desc, dt=dt)


def run(plant, volts, seconds):
    out = []
    for _ in range(int(round(seconds / plant.dt))):
        plant.step([volts])
        out.append(plant.outputs())
    return out


@pytest.mark.parametrize("volts, load", [(6.0, 0.0), (6.0, 4000.0), (-6.0, 0.0), (-6.0, 3000.0)])
def test_steady_velocity_matches_the_closed_form(volts, load):
    """Turbulent orifices, no leakage/friction: extending v = k u √((g_s A_A − F)/(A_A³ + A_B³)),
    retracting |v| = k u √((g_s A_B + F)/(A_A³ + A_B³)) (flow continuity + force balance)."""
    plant = bench(bench__damping=0.0, bench__spring=0.0, bench__load_force=load, friction__viscous=0.0,
                  leak__internal=0.0, fluid__laminar_transition=1.0e4, bench__initial_position=0.09)
    run(plant, volts, 0.6)
    v_sim = plant.outputs().velocity[0]
    a_a, a_b = 0.0025, 0.00125
    k = 6.666e-5 / math.sqrt(3.5e6)
    u = abs(volts) / 15.0
    g_s = 5.1e6 - 1.0e5
    if volts > 0:
        v = k * u * math.sqrt((g_s * a_a - load) / (a_a**3 + a_b**3))
    else:
        v = -k * u * math.sqrt((g_s * a_b + load) / (a_a**3 + a_b**3))
    assert v_sim == pytest.approx(v, rel=5e-3)


def test_hydraulic_natural_frequency():
    """Closed valve, small load step: the piston rings at ω_h = √(β (A_A²/V_A + A_B²/V_B)/m)."""
    plant = bench(dt=2e-5, bench__damping=0.0, bench__spring=0.0, bench__load_force=2000.0,
                  friction__viscous=0.0, leak__internal=0.0, bench__initial_position=0.06, bench__mass=200.0)
    plant.external_force = 2100.0                                     # the step
    xs = np.array([o.position[0] for o in run(plant, 0.0, 0.2)])
    t = np.arange(1, len(xs) + 1) * plant.dt
    mean = 0.5 * (xs.max() + xs.min())
    crossings = t[1:][np.diff(np.sign(xs - mean)) != 0]
    period = 2 * np.mean(np.diff(crossings))
    v_a, v_b = 1e-5 + 0.0025 * 0.06, 1e-5 + 0.00125 * (0.185 - 0.06)
    omega = math.sqrt(1.5e9 * (0.0025**2 / v_a + 0.00125**2 / v_b) / 200.0)
    assert 2 * math.pi / period == pytest.approx(omega, rel=1e-3)           # observed 4e-5


def test_cavitation_conserves_oil_and_refills():
    """Closed valve, a pull far beyond what the chambers can hold: chamber A cavitates (p = p_vap,
    never below), no oil is created or lost, and the void closes again when the pull stops."""
    plant = bench(dt=1e-4, leak__internal=0.0, bench__spring=0.0, bench__initial_position=0.09)
    s0 = plant.y[2:2 + K.N_STATES].copy()
    plant.external_force = -40000.0                                   # pulls the rod out
    pressures, xs = [], []
    for _ in range(3000):
        plant.step([0.0])
        o = plant.outputs()
        pressures.append(o.p_a[0])
        xs.append(o.position[0])
        assert np.all(np.isfinite(plant.y))
    assert min(pressures) == pytest.approx(2.0e3) and min(pressures) >= 2.0e3
    content = plant.y[2:2 + K.N_STATES]
    assert content[K.MA] == pytest.approx(s0[K.MA], rel=1e-12)         # oil content unchanged
    assert content[K.MB] == pytest.approx(s0[K.MB], rel=1e-12)
    plant.external_force = 0.0
    for _ in range(5000):
        plant.step([0.0])
    x_end = plant.outputs().position[0]
    assert abs(x_end - 0.09) < 1e-3 < max(xs) - 0.09                  # it moved out and came back


@pytest.mark.slow
def test_end_stops_hold_without_explosion():
    plant = bench(bench__spring=0.0)
    for volts in (15.0, -15.0):
        xs = [o.position[0] for o in run(plant, volts, 11.0)]
        assert np.all(np.isfinite(xs))
        assert -1e-3 < min(xs) and max(xs) < 0.185 + 1e-3
        assert abs(plant.outputs().velocity[0]) < 1e-3


def test_power_bookkeeping():
    """∫ supply power = Δ(oil + kinetic + spring energy) + ∫ (throttling + leakage + damping + friction)."""
    plant = bench(dt=1e-4, bench__initial_position=0.05)
    energy_in, energy_out = energy_balance(plant, lambda t: 8.0 * math.sin(2 * math.pi * 1.5 * t), 6000)
    assert energy_in > 10.0
    assert energy_in == pytest.approx(energy_out, rel=1e-7)                 # observed 2.4e-9


def test_bench_against_radau():
    """Valve step on the bench: our RK4 sub-steps against scipy's Radau on the same right-hand side."""
    from scipy.integrate import solve_ivp
    plant = bench(bench__initial_position=0.02)
    y0 = plant.y.copy()
    cmd = np.array([6.0 / 15.0])
    ref = solve_ivp(lambda t, y: plant.rhs(y, cmd), (0.0, 0.3), y0, method="Radau", rtol=1e-9, atol=1e-12,
                    dense_output=True)
    assert ref.success
    plant.y = y0.copy()
    xs = [o.position[0] for o in run(plant, 6.0, 0.3)]
    t = (np.arange(len(xs)) + 1) * plant.dt
    error = np.abs(np.array(xs) - ref.sol(t)[0])
    assert error.max() <= 0.01 * (max(xs) - 0.02)


def test_flow_gain_forms_agree():
    """The orifice form k = C_q·π·d·f·x_max·√(2/ρ) and the rated-flow form give the same valve."""
    from hydro_sim.hydraulics import flow_gains
    cq, rho, d, f, xmax = 0.61, 870.0, 0.008, 0.5, 4e-4
    k_orifice = flow_gains({"discharge_coefficient": cq, "density": rho, "spool_diameter": d,
                            "area_gradient_fraction": f, "max_opening": xmax}, "v")
    q_rated = cq * math.pi * d * f * xmax * math.sqrt(2 * 3.5e6 / rho)
    k_rated = flow_gains({"rated_flow": q_rated, "rated_pressure_drop": 3.5e6}, "v")
    assert np.allclose(k_orifice, k_rated, rtol=1e-12)
    assert np.allclose(flow_gains({"k_q": [1e-7, 2e-7, 3e-7, 4e-7]}, "v"), [1e-7, 2e-7, 3e-7, 4e-7])


def test_fluid_law_round_trip_and_enthalpy():
    from scipy.integrate import quad
    fluid = fluid_params({"bulk_modulus": 1.5e9, "vapour_pressure": 2e3, "laminar_transition": 5e4})
    for beta1 in (0.0, 6.0):
        fluid.bulk_modulus_slope = beta1
        for p in (3e3, 1e5, 5e6, 3e7):
            m = A.content_for_pressure(p, 1e-3, fluid)
            assert A.chamber_pressure(m, 1e-3, fluid) == pytest.approx(p, rel=1e-9)
            g = p - 1e5
            # dρ/ρ = dp/β(p) with β = β₀ + β₁g, integrated numerically, gives the density law
            log_r = quad(lambda x: 1.0 / (1.5e9 + beta1 * x), 0.0, g)[0]
            assert A.density_ratio(g, fluid) == pytest.approx(math.exp(log_r), rel=1e-12)
            # h = ∫ dp / r(p): compare with a numerical quadrature
            h_num = quad(lambda x: 1.0 / A.density_ratio(x, fluid), 0.0, g)[0]
            assert A.enthalpy(g, fluid) == pytest.approx(h_num, rel=1e-9, abs=1e-6)


def test_lugre_steady_state_is_the_stribeck_curve_and_presliding_is_a_spring():
    """Thesis eq. 6.1–6.3: at constant v the bristle state settles at z = g(v)/σ0·sign v, so
    F = F_c + (F_s − F_c)e^(−(v/v_s)²) (signed) + σ2 v; for tiny motions F ≈ σ0·x (presliding)."""
    from hydro_sim.hydraulics import ActuatorSpec
    spec = copy.deepcopy(BENCH["hydraulics"]["actuators"]["cylinder"])
    spec["friction"] = {"model": "lugre", "coulomb": 200.0, "static": 300.0, "stribeck_velocity": 0.01,
                        "sigma0": 1.0e6, "sigma1": 500.0, "sigma2": 400.0}
    a = ActuatorSpec("c", spec, "c").params
    for v in (-0.05, 0.004, 0.02, 0.1):
        g = 200.0 + 100.0 * math.exp(-(v / 0.01) ** 2)
        tau = g / (1.0e6 * abs(v))                         # bristle time constant
        z, dt = 0.0, tau / 50
        for _ in range(1000):                              # 20 time constants
            _, dz = A.friction_force(a, v, z)
            z += dt * dz
        force, _ = A.friction_force(a, v, z)
        assert force == pytest.approx(math.copysign(g, v) + 400.0 * v, rel=1e-6)
    # presliding: move 1 µm slowly
    z, dt, v = 0.0, 1e-5, 1e-4
    for _ in range(1000):
        _, dz = A.friction_force(a, v, z)
        z += dt * dz
    assert z == pytest.approx(1e-6, rel=0.01)


def test_edge_laps_overlap_deadband_and_underlap_leakage():
    """Overlap: a command inside the lap opens no edge (no motion). Underlap: at null both edges of a
    chamber are open, oil flows P→A→T and the chamber settles between supply and tank."""
    closed = bench(bench__spring=0.0, valve__laps=[0.05, 0.05, 0.05, 0.05], leak__internal=0.0,
                   bench__initial_position=0.05)
    run(closed, 0.5, 0.3)                     # 0.5 V of 15 V = 0.033 < 0.05 lap
    assert abs(closed.outputs().position[0] - 0.05) < 1e-6
    run(closed, 3.0, 0.3)                     # 0.2 > lap: moves
    assert closed.outputs().position[0] > 0.05 + 1e-4
    leaky = bench(bench__spring=0.0, valve__laps=[-0.02, -0.02, -0.02, -0.02], leak__internal=0.0,
                  bench__initial_position=0.05)
    run(leaky, 0.0, 2.0)
    out = leaky.outputs()
    p_s, p_t = 5.1e6, 1.0e5
    assert p_t < out.p_a[0] < p_s and p_t < out.p_b[0] < p_s
    # steady creep: each chamber's net flow through its two open edges feeds the piston motion
    k = 6.666e-5 / math.sqrt(3.5e6) * 0.02
    q_a = k * (math.sqrt(p_s - out.p_a[0]) - math.sqrt(out.p_a[0] - p_t))
    q_b = k * (math.sqrt(p_s - out.p_b[0]) - math.sqrt(out.p_b[0] - p_t))
    assert q_a == pytest.approx(0.0025 * out.velocity[0], rel=0.01)
    assert q_b == pytest.approx(-0.00125 * out.velocity[0], rel=0.01)


def test_motor_speed_at_constant_opening():
    """A hydraulic motor (no load, no leakage): ω = Q/D with Q from the two metering edges in series,
    Q = k u √((p_s − p_t)/2) for equal edges — the closed form of continuity through the motor."""
    from hydro_dynamics import load_robot
    from hydro_sim.hydraulics import HydraulicSystem
    from hydro_sim.plant import SerialPlant
    robot = load_robot("pbvs_arm5")
    spec = copy.deepcopy(robot.description["hydraulics"])
    spec["fluid"]["laminar_transition"] = 1.0e3
    spec["actuators"]["G5"]["friction"] = {}
    plant = SerialPlant(robot, HydraulicSystem(spec, [a.name for a in robot.actuators]))
    plant.set_joint_limits(np.full(5, -np.inf), np.full(5, np.inf))   # G5 would reach its stop in 0.2 s
    volts = np.zeros(5)
    volts[4] = 5.0
    for _ in range(400):
        plant.step(volts)
    omega = plant.y[5 + 4]
    disp = 10.0e-6 / (2 * math.pi)
    k = 4.0e-5 / math.sqrt(3.5e6)
    q = k * 0.5 * math.sqrt((1.0e7 - 1.0e5) / 2)
    # the gripper link's own inertia is tiny and its gravity load small: speed ≈ Q/D
    assert omega == pytest.approx(q / disp, rel=0.02)
    # equal edges in series, no load: both ports sit halfway between supply and tank (the oil the
    # motor sweeps out of A arrives in B; a B port that lost it would drain to vapour pressure)
    out = plant.outputs()
    half = 0.5 * (1.0e7 + 1.0e5)
    assert out.p_a[4] == pytest.approx(half, rel=5e-3) and out.p_b[4] == pytest.approx(half, rel=5e-3)   # observed 3.5e-4


def test_port_relief_limits_pressure_and_keeps_the_power_balance():
    """Closed valve, a 9 kN push on the rod (p_A would settle at ~36 bar): with port reliefs cracking at
    30 bar, p_A stays within the relief's pressure rise above cracking, oil leaves to tank and the
    piston yields; the relief's throttling shows up as a loss in the power bookkeeping."""
    plant = bench(dt=1e-4, bench__spring=0.0, bench__initial_position=0.1, bench__load_force=0.0,
                  cyl__relief={"cracking_pressure": 3.0e6, "pressure_rise": 2.0e5, "rated_flow": 3.0e-3})
    plant.external_force = 9000.0
    pressures = []
    for _ in range(1000):               # 0.1 s: the relief cracks after 7 steps, the piston yields 1 mm by 38
        plant.step([0.0])
        pressures.append(plant.outputs().p_a[0])
    assert max(pressures) < 3.0e6 + 2.0e5 + 1e4 and max(pressures) > 3.0e6
    assert plant.outputs().position[0] < 0.1 - 1e-3                         # it yielded
    assert plant.power().losses > 0                                   # relief throttling is a loss


def energy_balance(plant, volts, steps):
    """(∫ supply power + ∫ load power, Δ stored energy + ∫ losses) over ``steps`` periods: oil,
    kinetic and spring energy stored; throttling, leakage, relief, damper and viscous friction lost."""
    def snapshot():
        x, v = plant.y[0], plant.y[1]
        power = plant.power()
        lost = power.losses + (plant.damping + plant.hyd.params[0].viscous) * v * v
        stored = power.stored + 0.5 * plant.mass * v * v + 0.5 * plant.spring * (x - plant.spring_zero) ** 2
        load = -plant.external_force * v              # the constant load's power into the bench
        return power.supply + load, lost, stored

    p_in, lost, e0 = snapshot()
    energy_in = energy_lost = 0.0
    for k in range(steps):
        plant.step([volts(k * plant.dt)])
        p_in1, lost1, e1 = snapshot()
        energy_in += 0.5 * (p_in + p_in1) * plant.dt
        energy_lost += 0.5 * (lost + lost1) * plant.dt
        p_in, lost = p_in1, lost1
    return energy_in, energy_lost + e1 - e0


def test_internal_leakage_feeds_the_other_chamber_and_creeps_at_the_closed_form():
    """Closed valve, through-rod cylinder (A_A = A_B = A) under a constant load F, internal leakage C_i:
    the load is held by Δp = F/A and the piston creeps at v = −C_i·Δp/A while the oil leaving A enters
    B (the oil content m_A + m_B is constant; B never cavitates); the load's work F·|v| = C_i·Δp² is
    the leakage's throttling loss."""
    c_i, force, area = 1.0e-11, 2000.0, 0.0025
    plant = bench(dt=1e-4, cyl__area_b=area, leak__internal=c_i, bench__spring=0.0, bench__damping=0.0,
                  friction__viscous=0.0, bench__initial_position=0.1, bench__load_force=force)
    total0 = plant.y[2 + K.MA] + plant.y[2 + K.MB]
    energy_in, energy_out = energy_balance(plant, lambda t: 0.0, 20000)      # 2 s
    o = plant.outputs()
    dp = force / area
    assert o.p_a[0] - o.p_b[0] == pytest.approx(dp, rel=1e-4)               # observed 2e-6
    # content is oil volume at atmospheric density: A·v·r(p_A) = −C_i·Δp, r = e^(g/β) at constant β
    r_a = math.exp((o.p_a[0] - 1e5) / 1.5e9)
    assert o.velocity[0] == pytest.approx(-c_i * dp / (area * r_a), rel=2e-3)   # observed 2.7e-4 = O(Δp/β)
    assert o.p_b[0] > 1e5
    # exact in the model; RK4 adds each component's round-off: observed 1.8e-12 after 20 000 steps
    assert plant.y[2 + K.MA] + plant.y[2 + K.MB] == pytest.approx(total0, rel=2e-11)
    assert energy_in == pytest.approx(energy_out, rel=1e-5)                 # observed 1e-7


@pytest.mark.slow
def test_port_relief_flow_is_in_the_power_balance():
    """The relief of the test above, its flow counted: an 8 kN push (held by p_A ≈ 33 bar) against
    reliefs cracking at 30 bar; the piston yields 7 cm in 0.4 s (not into its stop) and the load's work
    goes into relief throttling: supply + load work = Δ stored + losses."""
    plant = bench(dt=1e-4, bench__spring=0.0, bench__initial_position=0.1, bench__load_force=0.0,
                  cyl__relief={"cracking_pressure": 3.0e6, "pressure_rise": 2.0e5, "rated_flow": 3.0e-3})
    plant.external_force = 8000.0
    energy_in, energy_out = energy_balance(plant, lambda t: 0.0, 4000)
    assert 0.01 < plant.outputs().position[0] < 0.1 - 0.05                # the relief opened
    assert energy_in > 100.0
    assert energy_in == pytest.approx(energy_out, rel=1e-4)                 # observed 1.2e-5
