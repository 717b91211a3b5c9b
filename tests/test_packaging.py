"""The pip route leaves a ROS 2 style prefix: ament index markers, share/<pkg>, lib/<pkg>/<exe>."""
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory, get_packages_with_prefixes

from conftest import PREFIX, REPO

PACKAGES = ["hydro_common", "hydro_dynamics", "hydro_sim", "hydro_control", "hydro_vision", "hydro_studies",
            "hydro_bringup"]


def test_ament_prefix_path_points_at_this_venv():
    assert str(PREFIX) in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_is_a_complete_ament_python_package(pkg):
    src = REPO / "src" / pkg
    root = ET.parse(src / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == pkg
    assert root.find("export/build_type").text == "ament_python"
    depends = {e.text for e in root if e.tag.endswith("depend")}
    assert {"rclpy", "std_msgs"} <= depends
    assert (src / "resource" / pkg).is_file()
    assert f"install_scripts=$base/lib/{pkg}" in (src / "setup.cfg").read_text()
    # installed into the venv's ament index
    assert pkg in get_packages_with_prefixes()
    share = Path(get_package_share_directory(pkg))
    assert (share / "package.xml").read_text() == (src / "package.xml").read_text()


def test_robot_config_is_installed_and_found_through_the_index():
    share = Path(get_package_share_directory("hydro_common"))
    for name in ["hdhsm7", "ur5", "hydroid_arm7", "pbvs_arm5"]:
        for ext in ("yaml", "urdf"):
            installed = share / "config" / "robots" / f"{name}.{ext}"
            assert installed.read_text() == (REPO / "config" / "robots" / f"{name}.{ext}").read_text()
    from hydro_common.paths import robots_directory
    assert robots_directory() == share / "config" / "robots"


def test_executables_are_where_ros2_run_looks():
    for pkg, exe in [("hydro_control", "feedforward_node"), ("hydro_studies", "hydro-study"),
                     ("hydro_studies", "hydro-size"), ("hydro_sim", "plant_node"), ("hydro_bringup", "hydro"),
                     ("hydro_bringup", "state_publisher")]:
        path = PREFIX / "lib" / pkg / exe
        assert path.is_file() and os.access(path, os.X_OK)
    out = subprocess.run([str(PREFIX / "lib" / "hydro_studies" / "hydro-study"), "--help"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "hdhsm" in out.stdout


def test_ros2_ws_points_at_the_packages():
    assert (REPO / "ros2_ws" / "src").resolve() == (REPO / "src").resolve()
    for pkg in PACKAGES:
        assert (REPO / "ros2_ws" / "src" / pkg / "setup.py").is_file()
