"""hydro-study hdhsm writes its CSV/PNG/summary and the CSV holds the seed-000 motion."""
import csv
import subprocess

import numpy as np

from conftest import PREFIX


def test_hdhsm_study_outputs(tmp_path):
    out = tmp_path / "hdhsm"
    run = subprocess.run([str(PREFIX / "bin" / "hydro-study"), "hdhsm", "--out", str(out), "--dt", "0.05"],
                         capture_output=True, text=True, timeout=270)   # < pytest.ini 300 s
    assert run.returncode == 0, run.stderr
    assert "| H2 | revolute |" in run.stdout and "D2 thrust" in run.stdout
    for name in ["hdhsm_inverse_dynamics.csv", "summary.md", "hdhsm_joint_forces.png", "hdhsm_ee_position.png"]:
        assert (out / name).stat().st_size > 0
    with open(out / "hdhsm_inverse_dynamics.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 121
    last = rows[-1]
    assert float(last["t"]) == 6.0
    assert float(last["q_H1"]) == np.float64(2.093)
    assert abs(float(last["d2_length"]) - float(rows[0]["d2_length"]) + 0.5) < 1e-9
    for row in rows:
        for j in range(1, 8):
            nerm, lag = float(row[f"tau_nerm_H{j}"]), float(row[f"tau_lagrange_H{j}"])
            assert abs(nerm - lag) <= 1e-9 * max(1.0, abs(nerm))      # observed 7.3e-12 (CSV digits)


def test_bad_arguments_are_usage_errors():
    run = subprocess.run([str(PREFIX / "bin" / "hydro-study"), "hdhsm", "--dt", "-1"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "argument --dt: -1 s is implausible" in run.stderr and "Traceback" not in run.stderr
