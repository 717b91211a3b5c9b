"""The allowed dependencies between hydro's packages, read from the source (every import statement,
also those inside functions) and from each package.xml:

* packages depend only downwards: common ← dynamics ← sim ← control; vision on common and dynamics;
  studies and bringup on anything;
* every hydro package a module imports is an <exec_depend> of its package.xml;
* rclpy (and the ROS message packages' runtime) only in nodes (``*_node.py``), in hydro_common's node
  runner and in the ROS tools of hydro_bringup — never in an algorithm module;
* hydro_dynamics imports without ROS or plotting (checked by importing all of it in a fresh
  interpreter and looking at sys.modules).
"""
import ast
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from conftest import REPO

SRC = REPO / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file())
ALLOWED = {
    "hydro_common": set(),
    "hydro_dynamics": {"hydro_common"},
    "hydro_sim": {"hydro_common", "hydro_dynamics"},
    "hydro_control": {"hydro_common", "hydro_dynamics", "hydro_sim"},
    "hydro_vision": {"hydro_common", "hydro_dynamics"},
    "hydro_studies": {"hydro_common", "hydro_dynamics", "hydro_sim", "hydro_control", "hydro_vision"},
    "hydro_bringup": set(PACKAGES) - {"hydro_bringup"},
}
ROS_RUNTIME = {"rclpy", "launch", "launch_ros"}
# modules that are ROS adapters or ROS tools by purpose (besides every *_node.py)
ROS_MODULES = {"hydro_common/node.py", "hydro_bringup/bag.py", "hydro_bringup/topic.py",
               "hydro_bringup/launcher.py", "hydro_bringup/transport.py", "hydro_bringup/pbvs_transport.py", "hydro_bringup/param.py"}


def modules(package):
    return sorted((SRC / package / package).rglob("*.py"))


def imports(path):
    """Top-level names of every module imported by a file; relative imports resolved to its package."""
    tree = ast.parse(path.read_text(), str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add(path.parent.name if node.level else node.module.split(".")[0])
    return names


def test_every_package_is_in_the_dependency_table():
    assert set(PACKAGES) == set(ALLOWED)


@pytest.mark.parametrize("package", PACKAGES)
def test_packages_depend_only_on_what_they_may_and_declare_it(package):
    declared = {e.text for e in ET.parse(SRC / package / "package.xml").getroot() if e.tag.endswith("depend")}
    for path in modules(package):
        ours = {name for name in imports(path) if name.startswith("hydro_") and name != package}
        rel = path.relative_to(SRC)
        assert ours <= ALLOWED[package], f"{rel} imports {sorted(ours - ALLOWED[package])}"
        assert ours <= declared, f"{rel} imports {sorted(ours - declared)}, not an exec_depend of {package}"


@pytest.mark.parametrize("package", PACKAGES)
def test_no_algorithm_module_imports_rclpy(package):
    for path in modules(package):
        rel = path.relative_to(SRC / package).as_posix()
        if path.name.endswith("_node.py") or f"{package}/{rel.split('/', 1)[-1]}" in ROS_MODULES:
            continue
        assert not imports(path) & ROS_RUNTIME, f"{package}/{rel} imports {sorted(imports(path) & ROS_RUNTIME)}"


# third-party imports → the package.xml key that provides them (rosdep names)
EXTERNAL = {"numpy": "python3-numpy", "yaml": "python3-yaml", "scipy": "python3-scipy",
            "matplotlib": "python3-matplotlib", "pinocchio": "pinocchio", "rclpy": "rclpy",
            "std_msgs": "std_msgs", "sensor_msgs": "sensor_msgs", "rosgraph_msgs": "rosgraph_msgs",
            "trajectory_msgs": "trajectory_msgs", "rcl_interfaces": "rcl_interfaces",
            "ament_index_python": "ament_index_python", "launch": "launch", "launch_ros": "launch_ros",
            "diagnostic_msgs": "diagnostic_msgs", "pydantic": "python3-pydantic",
            "pydantic_core": "python3-pydantic", "cv2": "python3-opencv",
            "yourdfpy": "python3-yourdfpy",   # yourdfpy: tests only (an independent URDF parser)
            "viser": "python3-viser-pip"}


@pytest.mark.parametrize("package", PACKAGES)
def test_third_party_imports_are_declared(package):
    declared = {e.text for e in ET.parse(SRC / package / "package.xml").getroot() if e.tag.endswith("depend")}
    for path in modules(package):
        needed = {EXTERNAL[name] for name in imports(path) if name in EXTERNAL}
        assert needed <= declared, f"{path.relative_to(SRC)} needs {sorted(needed - declared)} in package.xml"


def test_hydro_dynamics_imports_without_ros_or_plotting():
    names = [f"hydro_dynamics.{p.stem}" for p in modules("hydro_dynamics") if p.stem != "__init__"]
    code = ("import sys\n" + "".join(f"import {n}\n" for n in names)
            + "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'matplotlib', 'std_msgs'))\n"
            + "print(','.join(bad))\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "", f"importing hydro_dynamics loads {run.stdout.strip()}"
