"""The ROS route: colcon (from PyPI) builds ros2_ws like a ROS 2 install would, in a temporary folder;
every node's executable lands where `ros2 run` looks and each share folder holds package.xml,
config and launch files."""
import os
import subprocess

import pytest

from conftest import PREFIX, REPO

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]

EXECUTABLES = {"hydro_common": [], "hydro_dynamics": [], "hydro_studies": ["hydro-study", "hydro-size"],
               "hydro_sim": ["plant_node", "camera_node"], "hydro_bringup": ["hydro", "valve_signal_node", "state_publisher"],
               "hydro_control": ["feedforward_node"], "hydro_vision": []}


def test_colcon_build_of_the_workspace(tmp_path):
    colcon = PREFIX / "bin" / "colcon"
    if not colcon.exists():
        pytest.fail("colcon is in requirements.txt but not installed")
    env = {k: v for k, v in os.environ.items() if k != "_ROS_WHEELS_BOOTSTRAP_COMPLETE"}
    run = subprocess.run([str(colcon), "--log-base", str(tmp_path / "log"), "build",
                          "--base-paths", str(REPO / "ros2_ws" / "src"),
                          "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install")],
                         capture_output=True, text=True, env=env, cwd=tmp_path, timeout=540)   # < the 600 s mark
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    install = tmp_path / "install"
    for pkg, exes in EXECUTABLES.items():
        for exe in exes:
            path = install / pkg / "lib" / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), path
        share = install / pkg / "share" / pkg
        assert (share / "package.xml").read_text() == (REPO / "src" / pkg / "package.xml").read_text()
        assert (install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).exists()
    robots = install / "hydro_common" / "share" / "hydro_common" / "config" / "robots"
    assert {p.name for p in robots.iterdir()} >= {"hdhsm7.yaml", "hdhsm7.urdf", "ur5.urdf", "platform3.yaml"}
    bringup = install / "hydro_bringup" / "share" / "hydro_bringup"
    assert {p.name for p in (bringup / "launch").iterdir()} == {
        p.name for p in (REPO / "src/hydro_bringup/launch").glob("*.launch.py")}
    assert (bringup / "config" / "scenarios" / "hdhsm7_open_loop.yaml").is_file()
    # the source tree is left clean (no build/ or egg-info written next to setup.py)
    for pkg in EXECUTABLES:
        assert not (REPO / "src" / pkg / "build").exists()
