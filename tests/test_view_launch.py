"""src/hydro_bringup/launch/view.launch.py (the TF route for rviz2 and Foxglove): hydro_bringup's
state_publisher in robot_state_publisher's place, given the launch arguments as its parameters, and
no import of a hydro module (a real `ros2 launch` has none on its path). `launch` is not on PyPI, so
the file is run against stand-ins of the launch API that only record what it asks for; what the
node does with those parameters is tests/test_state_publisher.py's."""
import ast
import re
import sys
import types
from pathlib import Path

import pytest

from conftest import PREFIX

REPO = Path(__file__).resolve().parents[1]
VIEW = REPO / "src/hydro_bringup/launch/view.launch.py"
NODE = REPO / "src/hydro_bringup/hydro_bringup/state_publisher_node.py"


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name


@pytest.fixture
def view(monkeypatch):
    """The launch file's module, imported against recording stand-ins of launch and launch_ros."""
    fake = {name: types.ModuleType(name) for name in
            ("launch", "launch.actions", "launch.substitutions", "launch_ros", "launch_ros.actions")}
    fake["launch"].LaunchDescription = _Recorded
    fake["launch.actions"].DeclareLaunchArgument = _Recorded
    fake["launch.substitutions"].LaunchConfiguration = _LaunchConfiguration
    fake["launch_ros.actions"].Node = _Recorded
    for name, module in fake.items():
        monkeypatch.setitem(sys.modules, name, module)
    namespace = {"__name__": "view_launch"}
    exec(compile(VIEW.read_text(), str(VIEW), "exec"), namespace)
    return namespace


def test_view_launch_imports_only_launch():
    tree = ast.parse(VIEW.read_text())
    modules = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    modules |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert {m.split(".")[0] for m in modules} == {"launch", "launch_ros"}


def test_view_launch_starts_the_state_publisher_with_its_arguments(view):
    description = view["generate_launch_description"]()
    actions = description.args[0]
    arguments = [a for a in actions if "default_value" in a.kwargs]
    assert {a.args[0]: a.kwargs["default_value"] for a in arguments} == {
        "robot": "hdhsm7", "use_sim_time": "false", "frame_prefix": ""}
    assert all(a.kwargs.get("description") for a in arguments)
    (node,) = [a for a in actions if "executable" in a.kwargs]
    assert (node.kwargs["package"], node.kwargs["executable"]) == ("hydro_bringup", "state_publisher")
    assert (PREFIX / "lib" / "hydro_bringup" / "state_publisher").is_file()     # where ros2 run / launch look
    (params,) = node.kwargs["parameters"]
    # every argument reaches the parameter of its name, and the node declares each of them
    assert {k: v.name for k, v in params.items()} == {a.args[0]: a.args[0] for a in arguments}
    declared = set(re.findall(r'declare\(self, "(\w+)"', NODE.read_text())) | {"use_sim_time"}
    assert set(params) <= declared
