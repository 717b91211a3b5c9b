"""hydro_sim.model: one read-only model per robot (issue 20) — what a controller, the trajectory
source, the calibration and the scene know of a machine, apart from the plant's state and integrator.

* the model is the plant's view of it: joint names, actuator records, start pose and actuator
  lengths equal what a plant of the same robot publishes at the same (q, q̇) (its outputs, through
  the plant's own scratch path) and the numpy references (Platform3, the linkage law);
* it holds no state: consumers interleaved or in threads get what a fresh model gives, its
  attributes cannot be rebound and what it returns is theirs;
* loading it builds no plant: no integrator module imported, no actuator kernel compiled;
* a plant made from a model is model + state: two plants of one model, with a consumer using the
  model between their steps, integrate bit for bit as a plant of a model of its own;
* the model is the nominal description: a mismatched machine is another model.
"""
import subprocess
import sys
import threading

import numpy as np
import pytest

from hydro_common.errors import ModelError
from hydro_sim.mismatch import machine_description
from hydro_sim.model import BenchModel, Model, PlatformModel, SerialModel, load_model
from hydro_sim.plant import load_plant, make_plant

ROBOTS = ["hdhsm7", "pbvs_arm5", "platform3", "hydroid_bench"]


def random_states(model, count, seed=0):
    """(q, q̇) pairs a model's actuators can take: around its start pose (the platform well inside
    its legs' range, a bench cylinder inside its stroke)."""
    rng = np.random.default_rng(seed)
    n = model.n_mech
    if isinstance(model, PlatformModel):
        q = model.q0 + rng.uniform(-1, 1, (count, n)) * [0.05, 0.1, 0.1]
    elif isinstance(model, BenchModel):
        q = rng.uniform(0.05, 0.95, (count, 1)) * float(model.hyd.params.stroke[0])
    else:
        lo, hi = model.robot.model.lowerPositionLimit, model.robot.model.upperPositionLimit
        lo, hi = np.maximum(lo, -1.0), np.minimum(hi, 1.0)
        q = lo + rng.uniform(0.1, 0.9, (count, n)) * (hi - lo)
    return [(qi, qd) for qi, qd in zip(q, rng.uniform(-0.3, 0.3, (count, n)))]


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_model_is_the_plants_view_of_it(robot):
    model, plant = load_model(robot), load_plant(robot)
    assert isinstance(model, Model) and plant.model is not model
    assert model.joint_names == list(plant.joint_names) and model.n_mech == plant.n_mech
    assert [s.name for s in model.hyd.specs] == [s.name for s in plant.hyd.specs] == model.hyd.names
    assert model.hyd.P.tobytes() == plant.hyd.P.tobytes()              # every actuator record
    assert np.array_equal(model.hyd.input_range, plant.hyd.input_range)
    assert np.array_equal(model.q0, plant.y[:plant.n_mech]) and model.dt == plant.dt
    n = plant.n_mech
    for q, qd in random_states(model, 20):
        length, rate = model.actuator_lengths(q, qd)
        plant.y[:n], plant.y[n:2 * n] = q, qd                           # the plant's own path
        out = plant.outputs()
        assert np.allclose(length, out.length, rtol=0, atol=1e-12), (q, length, out.length)
        assert np.allclose(rate, out.velocity, rtol=0, atol=1e-12)
        if isinstance(model, PlatformModel):                           # the numpy reference
            legs = model.platform.legs(q, qd)
            assert np.allclose(length, legs.length, atol=1e-12) and np.allclose(rate, legs.rate, atol=1e-12)


def test_serial_lengths_follow_the_linkage_law():
    """hdhsm7's actuator lengths against the triangle law l = √(a² + b² − 2ab cos φ) and
    l̇ = ab sin φ / l · q̇ of its linkages, written out here."""
    model = load_model("hdhsm7")
    for q, qd in random_states(model, 5, seed=3):
        length, rate = model.actuator_lengths(q, qd)
        for i, act in enumerate(model.robot.actuators):
            lk = act.transmission.linkage
            if lk is None:
                continue
            phi = q[i] + lk.phi0
            ell = np.sqrt(lk.a ** 2 + lk.b ** 2 - 2 * lk.a * lk.b * np.cos(phi))
            assert length[i] == pytest.approx(ell, abs=1e-12)
            assert rate[i] == pytest.approx(lk.a * lk.b * np.sin(phi) / ell * qd[i], abs=1e-12)


@pytest.mark.parametrize("robot", ["hdhsm7", "platform3"])
def test_the_model_holds_no_state(robot):
    model, fresh = load_model(robot), load_model(robot)
    states = random_states(model, 40, seed=1)
    expected = [fresh.actuator_lengths(q, qd) for q, qd in states]
    # two consumers interleaved on one model, each keeping what it got
    a, b = [], []
    for k in range(0, len(states), 2):
        a.append(model.actuator_lengths(*states[k]))
        b.append(model.actuator_lengths(*states[k + 1]))
        a[-1][0][:] = np.nan                       # a consumer writing into its result changes nothing else
        model.q0[:] = np.nan
    for k, (length, rate) in enumerate(b):
        assert np.array_equal(length, expected[2 * k + 1][0]) and np.array_equal(rate, expected[2 * k + 1][1])
    assert np.all(np.isfinite(model.q0)) and np.array_equal(model.q0, fresh.q0)
    # four threads on one model
    results, errors = {}, []

    def work(tid):
        try:
            results[tid] = [model.actuator_lengths(q, qd) for _ in range(5) for q, qd in states]
        except Exception as exc:                   # pragma: no cover - reported below
            errors.append(exc)
    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for got in results.values():
        for k, (length, rate) in enumerate(got):
            e = expected[k % len(states)]
            assert np.array_equal(length, e[0]) and np.array_equal(rate, e[1])
    with pytest.raises(AttributeError, match="read-only"):
        model.hyd = None
    with pytest.raises(AttributeError, match="read-only"):
        model.dt = 0.1
    assert not {"y", "t", "cmd", "step", "substeps", "outputs", "set_valves"} & set(dir(model))


def test_loading_a_model_builds_no_plant():
    """In a fresh interpreter: load every model and use it — no plant or integrator module is
    imported and the actuator bank is not compiled (numba: no signature); a plant then does both
    (so the check can fail)."""
    code = f"""
import sys
import numpy as np
from hydro_sim.model import load_model
import hydro_sim.kernels as K
for name in {ROBOTS!r}:
    m = load_model(name)
    m.actuator_lengths(m.q0, np.zeros(m.n_mech))
PLANT = ("hydro_sim.integrator", "hydro_sim.plant", "hydro_sim.plant_kernels", "hydro_sim.platform_kernels",
         "hydro_sim.serial_plant", "hydro_sim.platform_plant", "hydro_sim.bench_plant", "hydro_sim.sensors")
print(sorted(p for p in PLANT if p in sys.modules), len(K.actuator_bank.signatures))
from hydro_sim.plant import make_plant
make_plant(load_model("hydroid_bench")).step()
print(sorted(p for p in PLANT if p in sys.modules), len(K.actuator_bank.signatures))
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr
    before, after = run.stdout.strip().splitlines()
    assert before == "[] 0", f"loading models imported or compiled {before}"
    assert after.endswith(" 1") and "hydro_sim.integrator" in after


@pytest.mark.parametrize("robot", ["pbvs_arm5", "platform3", "hydroid_bench"])
def test_a_plant_is_model_plus_state(robot):
    """Two plants of one model, a consumer calling the model between their steps, integrate bit for
    bit as a plant of a model of its own (200 steps of random valve commands)."""
    shared = load_model(robot)
    a, b, alone = make_plant(shared), make_plant(shared), load_plant(robot)
    assert a.model is b.model is shared and a.y is not b.y
    rng = np.random.default_rng(5)
    volts = rng.uniform(-0.6, 0.6, (200, a.n_act)) * a.hyd.input_range
    states = random_states(shared, 200, seed=2)
    for k in range(200):
        a.step(volts[k])
        shared.actuator_lengths(*states[k])
        b.step(volts[k])
        alone.step(volts[k])
        assert np.array_equal(a.y, alone.y) and np.array_equal(b.y, alone.y), k
    assert a.t == alone.t and np.any(a.y[:a.n_mech] != shared.q0)      # it moved; the model did not


def test_the_model_is_the_nominal_description():
    nominal, machine = load_model("platform3"), load_model(machine_description("platform3", "typical"))
    again = load_model("platform3")
    assert nominal.hyd.P.tobytes() == again.hyd.P.tobytes()
    assert nominal.hyd.P.tobytes() != machine.hyd.P.tobytes()          # the mismatch is the machine's only
    assert make_plant(machine).hyd.P.tobytes() == machine.hyd.P.tobytes()


def test_load_model_arguments():
    assert np.array_equal(load_model("platform3", initial=[0.6, 0.0, 0.0]).q0, [0.6, 0.0, 0.0])
    assert load_model("hydroid_bench", initial=[0.02]).q0.tolist() == [0.02]
    assert load_model("pbvs_arm5", dt=2e-3).dt == 2e-3
    assert isinstance(load_model("pbvs_arm5"), SerialModel)
    with pytest.raises(ModelError, match="initial position needs 5 values for pbvs_arm5"):
        load_model("pbvs_arm5", initial=[0.0, 0.1])
    with pytest.raises(ModelError, match="time step must be positive"):
        load_model("platform3", dt=0.0)
    with pytest.raises(ModelError, match="unknown robot 'nope'"):
        load_model("nope")
    limits = load_model("hydroid_bench").limits
    stroke = float(load_model("hydroid_bench").hyd.params.stroke[0])
    assert limits([0.5 * stroke]) is None and "outside" in limits([1.1 * stroke])
