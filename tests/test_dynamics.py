"""Inverse dynamics: NERM (Pinocchio RNEA) against the independent Lagrange formulation, against
closed-form physics, and against the work–energy balance."""
import numpy as np
import pinocchio as pin
import pytest
import yaml

from hydro_dynamics import available_robots, load_robot
from hydro_dynamics.trajectory import drive_trajectory

ROBOTS = ["hdhsm7", "ur5", "hydroid_arm7", "pbvs_arm5"]


def random_states(robot, count, seed=1):
    rng = np.random.default_rng(seed)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for _ in range(count):
        yield rng.uniform(lo, hi), rng.normal(size=robot.nq) * 2, rng.normal(size=robot.nq) * 5


def test_all_four_models_are_available():
    assert set(ROBOTS) <= set(available_robots())


@pytest.mark.parametrize("name", ROBOTS)
def test_nerm_and_lagrange_agree(name):
    robot = load_robot(name)
    for q, qd, qdd in random_states(robot, 30):
        nerm = robot.inverse_dynamics(q, qd, qdd, method="nerm")
        lag = robot.inverse_dynamics(q, qd, qdd, method="lagrange")
        assert np.linalg.norm(nerm - lag) <= 1e-13 * np.linalg.norm(nerm)    # observed 1.4e-15


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_and_gravity_agree_between_formulations(name):
    robot = load_robot(name)
    for q, _, _ in random_states(robot, 10, seed=2):
        m = robot.mass_matrix(q)
        assert np.allclose(m, m.T, rtol=0, atol=0)
        assert np.all(np.linalg.eigvalsh(m) > 0)
        assert np.allclose(m, robot.lagrange.mass_matrix(q), rtol=0, atol=1e-13 * np.abs(m).max())  # obs. 1.4e-15
        minv = robot.inverse_mass_matrix(q)                  # pinocchio.computeMinverse, symmetrised
        assert np.array_equal(minv, minv.T)
        assert np.allclose(minv @ robot.lagrange.mass_matrix(q), np.eye(robot.nq), rtol=0, atol=1e-9)
        g = robot.gravity(q)
        assert np.allclose(g, robot.lagrange.gravity_torque(q), rtol=0, atol=1e-13 * np.abs(g).max())  # obs. 6.7e-16
        # gravity alone is the inverse dynamics at rest
        zero = np.zeros(robot.nq)
        assert np.allclose(robot.inverse_dynamics(q, zero, zero), g, rtol=0, atol=1e-12)   # observed 0


@pytest.mark.parametrize("name", ["hdhsm7", "ur5"])
def test_mdot_minus_2c_is_skew_symmetric(name):
    """Passivity of the Christoffel C: Ṁ − 2C is skew; Ṁ by central differences of Pinocchio's CRBA."""
    robot = load_robot(name)
    for q, qd, _ in random_states(robot, 5, seed=3):
        eps = 1e-6
        mdot = (robot.mass_matrix(q + eps * qd) - robot.mass_matrix(q - eps * qd)) / (2 * eps)
        n = mdot - 2 * robot.lagrange.coriolis_matrix(q, qd)
        assert np.abs(n + n.T).max() <= 1e-8 * np.abs(mdot).max()       # observed 4.2e-10 (ε = 1e-6 differences)


def _one_joint_robot(tmp_path, joint, link):
    desc = {"name": "probe", "urdf": "probe.urdf", "base_link": "base", "ee_frame": "tip",
            "gravity": [0.0, -9.81, 0.0],
            "kinematics": {"convention": "joints", "joints": [joint],
                           "limits": {"position": [[-4, 4]], "velocity": [1], "effort": [1e6]}},
            "links": [link], "fixed_links": [{"name": "tip", "parent": link["name"], "origin": [0, 0, 1]}],
            "actuators": [{"joint": joint["name"], "name": "A", "type": "cylinder",
                           "transmission": {"type": "direct"}}]}
    from hydro_dynamics.urdf_gen import generate_urdf
    (tmp_path / "probe.urdf").write_text(generate_urdf(desc))
    (tmp_path / "probe.yaml").write_text(yaml.safe_dump(desc))
    return load_robot(str(tmp_path / "probe.yaml"))


def test_pendulum_closed_form(tmp_path):
    """Revolute X, centroid at (0, 0, L): τ = (I_xx + m L²) q̈ − m g L cos q (y up)."""
    m, length, ixx = 12.0, 0.8, 0.35
    robot = _one_joint_robot(tmp_path, {"name": "j", "type": "revolute", "axis": [1, 0, 0], "origin": [0, 0, 0]},
                             {"name": "bob", "mass": m, "com": [0, 0, length],
                              "inertia": [[ixx, 0, 0], [0, 0.3, 0], [0, 0, 0.1]]})
    for q, qd, qdd in [(0.3, 1.2, -2.0), (-1.1, -0.4, 3.0), (2.5, 0.0, 0.0)]:
        expected = (ixx + m * length**2) * qdd - m * 9.81 * length * np.cos(q)
        for method in ("nerm", "lagrange"):
            tau = robot.inverse_dynamics(np.array([q]), np.array([qd]), np.array([qdd]), method)
            assert tau[0] == pytest.approx(expected, rel=1e-12)


def test_vertical_prismatic_closed_form(tmp_path):
    """Prismatic along y (up): F = m (q̈ + g), independent of q and q̇."""
    m = 40.0
    robot = _one_joint_robot(tmp_path, {"name": "j", "type": "prismatic", "axis": [0, 1, 0], "origin": [0, 0, 0]},
                             {"name": "slide", "mass": m, "com": [0.1, 0.2, 0.3],
                              "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]})
    for q, qd, qdd in [(0.3, 1.2, -2.0), (-1.0, -0.4, 3.0)]:
        for method in ("nerm", "lagrange"):
            tau = robot.inverse_dynamics(np.array([q]), np.array([qd]), np.array([qdd]), method)
            assert tau[0] == pytest.approx(m * (qdd + 9.81), rel=1e-12)


def test_work_energy_balance_along_the_seed_drives():
    """Σ τ·q̇ = d/dt(T + U) along the seed-000 drives (T, U from Pinocchio's energy functions)."""
    robot = load_robot("hdhsm7")
    t = np.linspace(0.5, 4.5, 9)
    h = 1e-4
    for tk in t:
        q, qd, qdd = drive_trajectory(robot, "seed000", [tk - h, tk, tk + h])
        energy = [pin.computeKineticEnergy(robot.model, robot.data, q[i], qd[i])
                  + pin.computePotentialEnergy(robot.model, robot.data, q[i]) for i in (0, 2)]
        power = robot.inverse_dynamics(q[1], qd[1], qdd[1]) @ qd[1]
        # observed |error| ≤ 6.6e-5 W, ≤ 3.2e-8 of |power| (h = 1e-4 central differences)
        assert power == pytest.approx((energy[1] - energy[0]) / (2 * h), rel=1e-6, abs=1e-3)
