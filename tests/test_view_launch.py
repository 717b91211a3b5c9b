"""src/hydro_bringup/launch/view.launch.py (robot_state_publisher on the ROS 2 route). `launch` and
robot_state_publisher are not on PyPI, so the file is run against stand-ins of the launch API that
only record what it asks for; nothing is started."""
import ast
import sys
import types
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
VIEW = REPO / "src/hydro_bringup/launch/view.launch.py"


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


@pytest.fixture
def view(monkeypatch):
    """The launch file's module, imported against recording stand-ins of launch and launch_ros."""
    fake = {name: types.ModuleType(name) for name in
            ("launch", "launch.actions", "launch.substitutions", "launch_ros", "launch_ros.actions")}
    fake["launch"].LaunchDescription = _Recorded
    fake["launch.actions"].DeclareLaunchArgument = _Recorded
    fake["launch.actions"].OpaqueFunction = _Recorded
    fake["launch.substitutions"].LaunchConfiguration = _LaunchConfiguration
    fake["launch_ros.actions"].Node = _Recorded
    for name, module in fake.items():
        monkeypatch.setitem(sys.modules, name, module)
    namespace = {"__name__": "view_launch"}
    exec(compile(VIEW.read_text(), str(VIEW), "exec"), namespace)
    return namespace


def test_view_launch_parses():
    ast.parse(VIEW.read_text())


@pytest.mark.parametrize("robot", ["hdhsm7", "ur5"])
def test_view_launch_gives_robot_state_publisher_the_urdf(view, robot):
    description = view["generate_launch_description"]()
    actions = description.args[0]
    defaults = {a.args[0]: a.kwargs["default_value"] for a in actions if "default_value" in a.kwargs}
    assert defaults == {"robot": "hdhsm7", "use_sim_time": "false"}
    opaque = [a for a in actions if "function" in a.kwargs]
    assert len(opaque) == 1
    (node,) = opaque[0].kwargs["function"]({"robot": robot, "use_sim_time": "true"})
    assert node.kwargs["package"] == node.kwargs["executable"] == "robot_state_publisher"
    params = node.kwargs["parameters"][0]
    assert params["robot_description"] == (REPO / "config/robots" / f"{robot}.urdf").read_text()
    assert params["use_sim_time"] is True


def test_view_launch_refuses_a_robot_without_urdf(view):
    with pytest.raises(RuntimeError, match="no URDF"):
        view["generate_launch_description"]().args[0][-1].kwargs["function"]({"robot": "platform3",
                                                                              "use_sim_time": "false"})
