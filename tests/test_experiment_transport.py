"""`hydro experiment --transport dds`: the same runs as four node processes over DDS in lockstep
(plant, trajectory, feedforward, controller; hydro_bringup.transport) give the in-process logs
sample by sample and therefore the same metrics — including a plant variant (written to a YAML the
nodes load) and the thesis' 10 ms control period (the controller node's decimation)."""
import json
import subprocess

import numpy as np
import pytest

from conftest import PREFIX
from hydro_bringup.transport import run_dds
from hydro_control.calibration import calibrate
from hydro_control.experiments import thesis_table45 as X

pytestmark = pytest.mark.timeout(600)
HYDRO = str(PREFIX / "bin" / "hydro")


@pytest.mark.dds
@pytest.mark.slow
@pytest.mark.parametrize("variant, every, strategy, duration, trajectory, mismatch, sensors", [
    ("platform3-thesis-valves", 10, "computed_force+mccpm", 0.5, "T1", None, "ideal"),
    ("platform3", 1, "velocity", 0.3, "T1", None, "ideal"),
    ("platform3", 10, "computed_force", 0.4, "surface", None, "ideal"),     # with the milling disturbance
    # the realistic rig: the machine differs from the model, quantised noisy lengths, no velocity
    # sensors (estimated by the controller), the D/A and a 1 ms actuation delay; seeded noise
    ("platform3-thesis-valves", 10, "computed_force", 0.4, "T1", "typical", "rig"),
])
def test_dds_run_equals_the_in_process_run(variant, every, strategy, duration, trajectory, mismatch, sensors):
    scale = None
    if variant != "platform3":
        scale = float(np.mean(calibrate(X.make_plant("platform3"))["k1"])) / 1000.0 / X.THESIS_K1_MM
    model = X.make_plant(variant, valve_scale=scale)
    cal = calibrate(model, machine=X.machine_of(variant, scale, mismatch), sensors=sensors)
    rig = dict(mismatch=mismatch, sensors=sensors, seed=5)
    a, log_a = X.run_one(strategy, trajectory, every, duration, variant, scale, cal, model, **rig)
    b, log_b = X.run_one(strategy, trajectory, every, duration, variant, scale, cal, model, transport=run_dds, **rig)
    assert a["disturbance"] == b["disturbance"] == X.DISTURBANCE.get(trajectory)
    assert log_a.keys() == log_b.keys()
    for key in log_a:
        assert log_a[key].shape == log_b[key].shape, key
        assert np.array_equal(log_a[key], log_b[key], equal_nan=True), (key, np.abs(log_a[key] - log_b[key]).max())
    assert b["transport"] == "dds" and a["transport"] == "in-process"
    for key in ("iae", "rms", "max_error", "rho", "saturation_fraction", "contour_iae_mm_s"):
        assert a[key] == b[key], key
    assert np.ptp(log_a["volts"]) > 0.1                      # the controller did act
    if sensors != "ideal":      # the controller saw the sensors, the metrics are of the truth
        assert np.all(np.isnan(log_a["qd"])) and not np.array_equal(log_a["length"], log_a["length_true"])


@pytest.mark.dds
@pytest.mark.slow
def test_cli_short_experiment_both_ways(tmp_path):
    """The command line: one run of the --short thesis-table45 selected by --only, in-process and
    --transport dds, writes the same metrics."""
    only = "platform3/T1/10/computed_force"
    got = {}
    for transport in ("inprocess", "dds"):
        out = tmp_path / transport
        run = subprocess.run([HYDRO, "experiment", "thesis-table45", "--short", "--only", only, "--transport",
                              transport, "--out", str(out)], capture_output=True, text=True, timeout=500)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
        got[transport] = json.loads((out / "metrics.json").read_text())
    assert len(got["dds"]) == len(got["inprocess"]) == 1
    a, b = got["inprocess"][0], got["dds"][0]
    assert (a["controller"], a["plant"], a["control_period_ms"]) == ("computed_force", "platform3", 10.0)
    for key in ("iae", "rms", "max_error", "rho", "saturation_fraction", "contour_iae_mm_s", "k1", "k2"):
        assert a[key] == b[key], key


def test_experiments_without_a_dds_transport_say_so():
    run = subprocess.run([HYDRO, "experiment", "hydroid-pid", "--short", "--transport", "dds"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "no DDS transport" in run.stderr and "Traceback" not in run.stderr
