"""`hydro experiment`: every experiment of hydro_control.experiments runs its --short version from
the command line (as CI does) and writes metrics.json with the documented keys."""
import json
import subprocess

import pytest

from conftest import PREFIX
from hydro_control.experiments import available

pytestmark = pytest.mark.timeout(600)
HYDRO = str(PREFIX / "bin" / "hydro")


def test_experiment_list_names_every_experiment():
    run = subprocess.run([HYDRO, "experiment"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    for name in available():
        assert name in run.stdout


def test_unknown_experiment_is_one_clear_line():
    run = subprocess.run([HYDRO, "experiment", "nope"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "unknown experiment 'nope'" in run.stderr and "Traceback" not in run.stderr


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(available()))
def test_short_experiment_from_the_command_line(name, tmp_path):
    run = subprocess.run([HYDRO, "experiment", name, "--short", "--out", str(tmp_path)], capture_output=True,
                         text=True, timeout=540)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    runs = json.loads((tmp_path / "metrics.json").read_text())
    assert isinstance(runs, list) and runs
    for entry in runs:
        assert {"controller", "trajectory"} <= set(entry), entry.keys()
    # tracking runs carry the metrics (identification runs, e.g. a relay test, carry their own)
    tracking = [e for e in runs if {"iae", "rms", "max_error"} <= set(e)]
    assert tracking, [sorted(e) for e in runs]


@pytest.mark.slow
def test_only_matching_nothing_is_an_error_that_lists_the_runs(tmp_path):
    run = subprocess.run([HYDRO, "experiment", "thesis-table45", "--short", "--only", "platform9/*", "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=540)
    assert run.returncode == 2 and "matches no run" in run.stderr and "Traceback" not in run.stderr
    assert "platform3-thesis-valves/T1/10/computed_force+mccpm" in run.stderr


def test_bad_mismatch_and_sensors_are_one_line_each(tmp_path):
    run = subprocess.run([HYDRO, "experiment", "thesis-table45", "--short", "--mismatch", "frictoin=x2", "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "did you mean 'friction'" in run.stderr and "Traceback" not in run.stderr
    run = subprocess.run([HYDRO, "experiment", "hydroid-pid", "--short", "--mismatch", "typical", "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "does not take --mismatch" in run.stderr


@pytest.mark.slow
def test_realistic_short_table45_writes_series_and_says_which_claims_hold(tmp_path):
    """One --short run on the realistic rig: the table names the rig, says which claims hold, and
    the run's time series is beside metrics.json with the true, measured and desired lengths."""
    import numpy as np
    run = subprocess.run([HYDRO, "experiment", "thesis-table45", "--short", "--only", "platform3-thesis-valves/T1/10/*",
                          "--mismatch", "typical", "--sensors", "rig", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=540)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert "sensors rig" in run.stdout and "Which of the thesis' claims hold here" in run.stdout
    assert "run 4/4" in run.stderr                                 # progress, one line per run
    runs = json.loads((tmp_path / "metrics.json").read_text())
    assert len(runs) == 4 and all(r["sensors"] == "rig" and "friction ×2" in r["mismatch"] for r in runs)
    assert all(r["thesis_trajectory"] == 2 for r in runs)
    series = tmp_path / "series" / "platform3-thesis-valves_T1_10ms_computed_force.csv"
    header = series.read_text().split("\n", 1)[0].split(",")
    data = np.loadtxt(series, delimiter=",", skiprows=1)
    col = {name: i for i, name in enumerate(header)}
    measured, true = data[:, col["length_1"]], data[:, col["length_true_1"]]
    assert 0 < np.abs(measured - true).max() < 1e-3                # quantised, noisy, delayed
    assert np.all(np.isnan(data[:, col["qd_1"]]))                  # no velocity sensor on the rig


@pytest.mark.slow
def test_calibrate_on_the_machine_writes_a_gains_file_the_registry_reads(tmp_path):
    """hydro calibrate: k1 identified on a machine whose valves pass 15 % less is the model's / 0.85
    (no-load velocity ∝ flow gain; 1 %), and the file is a valid gains file with every other gain."""
    import numpy as np
    from hydro_control.calibration import calibrate
    from hydro_control.registry import read_gains_file
    from hydro_sim.plant import load_plant
    out = tmp_path / "gains.yaml"
    run = subprocess.run([HYDRO, "calibrate", "platform3", "--mismatch", "valve_flow_gain=-15%", "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    # the next command it prints starts the controller node on this robot with this file
    assert (f"hydro run hydro_control controller_node --ros-args -p robot:=platform3 -p controller:=computed_force "
            f"-p gains_file:={out}") in run.stdout, run.stdout
    gains = read_gains_file(out, "platform3", "computed_force")
    assert set(gains) == {"k1", "k2", "Kp"}
    nominal = calibrate(load_plant("platform3"))["k1"]
    np.testing.assert_allclose(gains["k1"], nominal / 0.85, rtol=0.01)
    bad = subprocess.run([HYDRO, "calibrate", "platform3", "--sensors", "rgi"], capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and "no sensor set 'rgi'" in bad.stderr and "Traceback" not in bad.stderr
