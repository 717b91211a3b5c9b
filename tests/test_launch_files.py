"""The generated launch files (src/hydro_bringup/launch/<scenario>.launch.py, tools/gen_launch.py):
their arguments (robot, controller, gains, namespace, use_sim_time, record, bag, tf) with the
scenario's defaults and a description, no import of a hydro module, and — evaluated with the
defaults or with arguments given — the nodes `hydro launch` starts for the scenario with the same
parameters, the arguments where they belong, the recorder (`hydro bag record -a`, the scenario's
exclusions) only with record:=true, and managed nodes configured and activated by launch events.
`launch` is not on PyPI: the files run against stand-ins that record what they ask for (the real
`ros2 launch` runs are in the README and the issue's note)."""
import ast
import sys
import types

import pytest

from conftest import PREFIX, REPO
from hydro_bringup.launcher import load_scenario

LAUNCH = REPO / "src/hydro_bringup/launch"
SCENARIOS = sorted(p.stem for p in (REPO / "config/scenarios").glob("*.yaml"))
MANAGED = {"plant_node", "controller_node", "trajectory_node", "feedforward_node", "pbvs_node"}


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs
        self.kind = type(self).__name__


def _recorder(name):
    return type(name, (_Recorded,), {})


class LaunchConfiguration(_Recorded):
    pass


@pytest.fixture
def load(monkeypatch):
    """load(scenario) -> the launch file's list of actions, run against recording stand-ins."""
    modules = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument", "ExecuteProcess", "EmitEvent", "RegisterEventHandler", "TimerAction", "LogInfo"],
        "launch.conditions": ["IfCondition"], "launch.events": ["Shutdown"], "launch.event_handlers": ["OnProcessStart"],
        "launch.substitutions": [], "launch_ros": [], "launch_ros.actions": ["Node", "LifecycleNode", "PushRosNamespace"],
        "launch_ros.substitutions": ["ExecutableInPackage"], "launch_ros.event_handlers": ["OnStateTransition"],
        "launch_ros.events": [], "launch_ros.events.lifecycle": ["ChangeState"]}
    for name, classes in modules.items():
        module = types.ModuleType(name)
        for cls in classes:
            setattr(module, cls, _recorder(cls))
        monkeypatch.setitem(sys.modules, name, module)
    sys.modules["launch.substitutions"].LaunchConfiguration = LaunchConfiguration
    sys.modules["launch.events"].matches_action = lambda action: ("matches", action)

    def _load(scenario):
        path = LAUNCH / f"{scenario}.launch.py"
        namespace = {"__name__": "launch_file"}
        exec(compile(path.read_text(), str(path), "exec"), namespace)
        return namespace["generate_launch_description"]().args[0]
    return _load


def value(v, config):
    """A parameter value with its launch configurations performed (as launch_ros, before YAML)."""
    if isinstance(v, LaunchConfiguration):
        text = config[v.args[0]]
        return {"true": True, "false": False}.get(text, text)
    return v


def nodes(actions, config):
    """(action, kwargs with parameters evaluated, [handlers]) of every node action, in order."""
    out = []
    for action in actions:
        if action.kind in ("Node", "LifecycleNode"):
            kwargs = dict(action.kwargs)
            kwargs["parameters"] = [{k: value(v, config) for k, v in p.items()} for p in kwargs.get("parameters", [])]
            handlers = [a.args[0] for a in actions if a.kind == "RegisterEventHandler"
                        and (a.args[0].kwargs.get("target_lifecycle_node") is action
                             or a.args[0].kwargs.get("target_action") is action)]
            out.append((action, kwargs, handlers))
    return out


def arguments(actions):
    return {a.args[0]: a.kwargs for a in actions if a.kind == "DeclareLaunchArgument"}


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_launch_file_imports_no_project_module(scenario):
    tree = ast.parse((LAUNCH / f"{scenario}.launch.py").read_text())
    top = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    top |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert top <= {"launch", "launch_ros", "lifecycle_msgs", "time"}, top


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_launch_file_arguments_default_to_the_scenario(load, scenario):
    desc = load_scenario(REPO / "config/scenarios" / f"{scenario}.yaml")
    args = arguments(load(scenario))
    assert all(a["description"] for a in args.values())
    defaults = {name: a["default_value"] for name, a in args.items()}
    plant = next(n for n in desc["nodes"] if n["executable"] == "plant_node")
    assert defaults["robot"] == plant["parameters"]["robot"]
    assert (defaults["namespace"], defaults["use_sim_time"], defaults["record"]) == ("", "false", "false")
    assert defaults["bag"].startswith("rosbag2_")                 # as ros2 bag record names one
    controller = [n for n in desc["nodes"] if n["executable"] == "controller_node"]
    if controller:
        assert defaults["controller"] == controller[0]["parameters"]["controller"]
        assert defaults["gains"] == controller[0]["parameters"].get("gains_file", "")
    else:
        assert "controller" not in defaults and "gains" not in defaults    # nothing they could change
    urdf = (REPO / "config/robots" / f"{defaults['robot']}.urdf").is_file()
    assert ("tf" in defaults) == urdf and defaults.get("tf", "true") == "true"


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_launch_file_starts_the_scenarios_nodes_with_its_parameters(load, scenario):
    desc = load_scenario(REPO / "config/scenarios" / f"{scenario}.yaml")
    actions = load(scenario)
    config = {name: a["default_value"] for name, a in arguments(actions).items()}
    started = nodes(actions, config)
    ours = started[:len(desc["nodes"])]
    assert [(k["package"], k["executable"], k["name"]) for _, k, _ in ours] == \
        [(n["package"], n["executable"], n["name"]) for n in desc["nodes"]]
    for (action, kwargs, handlers), node in zip(ours, desc["nodes"]):
        assert (PREFIX / "lib" / node["package"] / node["executable"]).is_file()
        (params,) = kwargs["parameters"]
        extra = {"use_sim_time": False} if node["executable"] != "plant_node" else {}
        if node["executable"] == "controller_node":
            extra["gains_file"] = node["parameters"].get("gains_file", "")
        if action.kind == "LifecycleNode":
            assert node["executable"] in MANAGED
            extra["autostart"] = False
            # configure when the process starts, activate when it is inactive (launch_ros' example)
            on_start = [h for h in handlers if h.kind == "OnProcessStart"]
            on_inactive = [h for h in handlers if h.kind == "OnStateTransition" and h.kwargs["goal_state"] == "inactive"]
            assert len(on_start) == len(on_inactive) == 1
            # a configure that fails ends the launch (the loop cannot run without the node), as hydro launch
            (failed,) = [h for h in handlers if h.kind == "OnStateTransition" and h.kwargs["goal_state"] == "unconfigured"]
            assert failed.kwargs["start_state"] == "configuring"
            (timer,) = failed.kwargs["entities"]
            log, shutdown = timer.kwargs["actions"]
            assert log.kind == "LogInfo" and "configure failed" in log.kwargs["msg"]
            assert shutdown.kwargs["event"].kind == "Shutdown"
            assert shutdown.kwargs["event"].kwargs["reason"].startswith(f"{node['name']}: configure failed")
            (configure,) = on_start[0].kwargs["on_start"]
            (activate,) = on_inactive[0].kwargs["entities"]
            for emit, transition in ((configure, 1), (activate, 3)):        # lifecycle_msgs Transition ids
                event = emit.kwargs["event"]
                assert event.kwargs["transition_id"] == transition
                assert event.kwargs["lifecycle_node_matcher"] == ("matches", action)
        assert params == {**node["parameters"], **extra}
        if node["executable"] != "plant_node":       # use_sim_time's /clock follows the plant's clock into a namespace
            assert ("/clock", "clock") in kwargs["remappings"]
    extra_nodes = started[len(desc["nodes"]):]
    if "tf" in config:
        [(_, tf, _)] = extra_nodes
        assert (tf["package"], tf["executable"]) == ("hydro_bringup", "state_publisher")
        assert tf["parameters"] == [{"robot": config["robot"], "use_sim_time": False}]
        assert tf["condition"].args[0].args[0] == "tf"
    else:
        assert extra_nodes == []


@pytest.mark.parametrize("scenario", ["pbvs_arm5_closed_loop", "hdhsm7_open_loop"])
def test_arguments_reach_the_nodes_and_the_recorder(load, scenario):
    desc = load_scenario(REPO / "config/scenarios" / f"{scenario}.yaml")
    actions = load(scenario)
    config = {name: a["default_value"] for name, a in arguments(actions).items()}
    config.update(robot="other_robot", controller="pid_position", gains="my_gains.yaml", use_sim_time="true")
    for _, kwargs, _ in nodes(actions, config):
        (params,) = kwargs["parameters"]
        if "robot" in params:
            assert params["robot"] == "other_robot"
        if kwargs["executable"] == "controller_node":
            assert (params["controller"], params["gains_file"]) == ("pid_position", "my_gains.yaml")
        assert params.get("use_sim_time", kwargs["executable"] == "plant_node") is True
    [push] = [a for a in actions if a.kind == "PushRosNamespace"]
    assert push.args[0].args[0] == "namespace"
    [record] = [a for a in actions if a.kind == "ExecuteProcess"]
    assert record.kwargs["condition"].args[0].args[0] == "record"
    exe, *rest = record.kwargs["cmd"]
    assert (exe.kind, exe.args) == ("ExecutableInPackage", ("hydro", "hydro_bringup"))
    assert (PREFIX / "lib" / "hydro_bringup" / "hydro").is_file()
    words = [w.args[0] if isinstance(w, LaunchConfiguration) else w for w in rest]
    excluded = [arg for x in desc.get("record_exclude", []) for arg in ("-x", x)]
    assert words == ["bag", "record", "-o", "bag", "-a", *excluded]    # what hydro launch --record runs
