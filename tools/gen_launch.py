#!/usr/bin/env python3
"""Generate src/hydro_bringup/launch/<scenario>.launch.py (ROS 2 Python launch files for a real
install) from config/scenarios/<scenario>.yaml, so scenario and launch file cannot drift.

Usage: python tools/gen_launch.py [--check]
"""
import pprint
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / pkg) for pkg in ("hydro_common", "hydro_bringup")]
from hydro_bringup.launcher import ScenarioError, load_scenario  # noqa: E402
from hydro_common.errors import ModelError  # noqa: E402
from hydro_common.paths import read_description  # noqa: E402

#: the managed (lifecycle) nodes: started with autostart false and taken through configure and
#: activate by launch events, as launch_ros' lifecycle example does (Jazzy's LifecycleNode has no
#: autostart of its own); False: plain Nodes that configure and activate themselves (autostart)
LIFECYCLE = True
MANAGED = {("hydro_sim", "plant_node"), ("hydro_control", "controller_node"), ("hydro_control", "trajectory_node"),
           ("hydro_control", "feedforward_node"), ("hydro_vision", "pbvs_node")}

TEMPLATE = '''"""{description} — generated from config/scenarios/{name}.yaml by tools/gen_launch.py.

ros2 launch hydro_bringup {name}.launch.py [NAME:=VALUE ...]   (--show-args: the arguments)

{usage}
Nothing of hydro is imported here: the nodes read their configuration themselves, and the recorder
is the `hydro` executable. The recorder starts first, but the plant is not held for it as `hydro
launch --record` holds it (paused until the recorder has matched every topic), so a bag may lack
the first steps.
"""
import time

from launch import LaunchDescription
{imports}

def generate_launch_description():
    return LaunchDescription([
{arguments}        PushRosNamespace(LaunchConfiguration('namespace')),
        ExecuteProcess(cmd=[ExecutableInPackage('hydro', 'hydro_bringup'), 'bag', 'record', '-o',
                            LaunchConfiguration('bag'), '-a'{exclude}],
                       output='screen', condition=IfCondition(LaunchConfiguration('record'))),
{nodes}    ])
'''

MANAGE = '''

def managed(node, name):
    """``node`` (a LifecycleNode started with autostart false, named ``name``) configured when its
    process starts and activated once it is inactive (launch_ros' lifecycle example)."""
    def change(transition):
        return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node), transition_id=transition))
    return [RegisterEventHandler(OnStateTransition(target_lifecycle_node=node, goal_state='inactive',
                                                   entities=[change(Transition.TRANSITION_ACTIVATE)])),
            # a configure that fails (its reason is in the node's log) ends the launch, as hydro launch does:
            # the loop cannot run without the node
            RegisterEventHandler(OnStateTransition(
                target_lifecycle_node=node, start_state='configuring', goal_state='unconfigured',
                # (after a second: the configure's answer, still on its way to launch_ros, is taken first)
                entities=[TimerAction(period=1.0, actions=[
                    LogInfo(msg=f'{name}: configure failed (its log says why): stopping the launch'),
                    EmitEvent(event=Shutdown(reason=f'{name}: configure failed (its log says why)'))])])),
            RegisterEventHandler(OnProcessStart(target_action=node, on_start=[change(Transition.TRANSITION_CONFIGURE)])),
            node]
'''


class Arg:
    """A launch argument's value in a node's parameters (rendered as its LaunchConfiguration)."""

    def __init__(self, name):
        self.name = name

    def __repr__(self):
        return f"LaunchConfiguration({self.name!r})"


def has_urdf(robot) -> bool:
    try:
        _, desc = read_description(str(robot))
    except ModelError:
        return False
    return "urdf" in desc and "kinematics" in desc


def arguments(desc) -> list[tuple[str, str, str]]:
    """(name, default, description) of the scenario's launch arguments, defaults from the scenario."""
    nodes = desc["nodes"]
    robots = [n["parameters"]["robot"] for n in nodes if "robot" in (n.get("parameters") or {})]
    controllers = [n for n in nodes if n["executable"] == "controller_node"]
    args = []
    if robots:
        args.append(("robot", robots[0], "config/robots name or YAML path of every node that takes a robot"))
    if controllers:
        params = controllers[0].get("parameters") or {}
        args.append(("controller", params.get("controller", "pid_position"),
                     "the controller node's law (hydro_control.registry name)"))
        args.append(("gains", params.get("gains_file", ""),
                     "the controller's gains_file (path or config/controllers name; '' = its default file)"))
    args += [("namespace", (desc.get("namespace") or "").strip("/"), "ROS namespace of every node"),
             ("use_sim_time", "false", "the nodes but the plant (the clock's source) on the plant's /clock"),
             ("record", "false", "true: also record every topic with `hydro bag record -a` into 'bag'"),
             ("bag", "<time>", "the recording's folder (created; must not exist)")]
    if robots and has_urdf(robots[0]):
        args.append(("tf", "true", "start hydro_bringup's state_publisher: /tf and /tf_static of the robot"))
    return args


def node_parameters(node, names) -> dict:
    params = dict(node.get("parameters") or {})
    if "robot" in params and "robot" in names:
        params["robot"] = Arg("robot")
    if node["executable"] == "controller_node":
        params["controller"] = Arg("controller")
        params["gains_file"] = Arg("gains")
    if not (node["package"], node["executable"]) == ("hydro_sim", "plant_node"):
        params["use_sim_time"] = Arg("use_sim_time")
    if LIFECYCLE and (node["package"], node["executable"]) in MANAGED:
        params["autostart"] = False
    return params


def render_node(node, names, namespace=None, condition=None) -> tuple[str, bool]:
    """(the code of one node action, managed?)."""
    managed = LIFECYCLE and (node["package"], node["executable"]) in MANAGED
    args = [f"package={node['package']!r}", f"executable={node['executable']!r}", f"name={node['name']!r}"]
    if node.get("namespace"):            # a node's own namespace replaces the scenario's (as hydro launch)
        args.append(f"namespace={'/' + node['namespace'].strip('/')!r}")
    elif managed:
        args.append("namespace=''")      # (LifecycleNode requires one; the pushed namespace applies)
    kind = "LifecycleNode" if managed else "Node"
    params = pprint.pformat(node_parameters(node, names), width=100 - len(kind), sort_dicts=False)
    args.append("parameters=[" + params.replace("\n", "\n" + " " * (len(kind) + 13)) + "]")
    remappings = list((node.get("remappings") or {}).items())
    if (node["package"], node["executable"]) != ("hydro_sim", "plant_node"):
        # use_sim_time reads /clock; the plant publishes its clock on the relative `clock`, which a
        # namespace moves (/arm1/clock): follow it there (without a namespace it is /clock itself)
        remappings.append(("/clock", "clock"))
    if remappings:
        args.append(f"remappings={remappings!r}")
    if node.get("arguments"):
        args.append(f"arguments={[str(a) for a in node['arguments']]!r}")
    if condition:
        args.append(f"condition=IfCondition(LaunchConfiguration({condition!r}))")
    args.append("output='screen'")
    code = f"{kind}(" + f",\n{' ' * (len(kind) + 1)}".join(args) + ")"
    return code, managed


def render(desc):
    args = arguments(desc)
    names = [a[0] for a in args]
    nodes, any_managed = "", False
    for node in desc["nodes"]:
        code, managed = render_node(node, names)
        any_managed |= managed
        code = code.replace("\n", "\n" + " " * (8 + (len("*managed(") if managed else 0)))
        nodes += f"        *managed({code}, {node['name']!r}),\n" if managed else f"        {code},\n"
    if "tf" in names:
        tf = {"name": "state_publisher", "package": "hydro_bringup", "executable": "state_publisher",
              "parameters": {"robot": None}}
        code, _ = render_node(tf, names, condition="tf")
        nodes += "        " + code.replace("\n", "\n        ") + ",\n"
    arguments_code = ""
    for name, default, description in args:
        value = "time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')" if default == "<time>" else repr(str(default))
        arguments_code += (f"        DeclareLaunchArgument({name!r}, default_value={value},\n"
                           f"                              description={description!r}),\n")
    imports = ["from launch.actions import DeclareLaunchArgument, "
               + ("EmitEvent, ExecuteProcess, LogInfo, RegisterEventHandler, TimerAction" if any_managed else "ExecuteProcess"),
               "from launch.conditions import IfCondition"]
    if any_managed:
        imports.append("from launch.events import Shutdown, matches_action")
    imports.append("from launch.substitutions import LaunchConfiguration")
    imports.append("from launch_ros.actions import " + ", ".join(
        (["LifecycleNode"] if any_managed else []) + ["Node", "PushRosNamespace"]))
    if any_managed:
        imports += ["from launch.event_handlers import OnProcessStart",
                    "from launch_ros.event_handlers import OnStateTransition",
                    "from launch_ros.events.lifecycle import ChangeState"]
    imports.append("from launch_ros.substitutions import ExecutableInPackage")
    if any_managed:
        imports.append("from lifecycle_msgs.msg import Transition")
    usage = "Arguments (default: the scenario's): " + ", ".join(names) + "."
    exclude = "".join(f", '-x', {x!r}" for x in desc.get("record_exclude", []))
    text = TEMPLATE.format(description=desc.get("description", desc["name"]), name=desc["name"], usage=usage,
                           imports="\n".join(sorted(imports, key=lambda l: (l.split()[1].split(".")[0] != "launch", l)))
                           + ("\n" + MANAGE if any_managed else "\n"),
                           arguments=arguments_code, exclude=exclude, nodes=nodes)
    return text


def main(argv):
    check = "--check" in argv
    stale = []
    for path in sorted((ROOT / "config" / "scenarios").glob("*.yaml")):
        try:
            desc = load_scenario(path)          # validated against its schema
        except ScenarioError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        out = ROOT / "src" / "hydro_bringup" / "launch" / f"{path.stem}.launch.py"
        text = render(desc)
        if check:
            if not out.exists() or out.read_text() != text:
                stale.append(out.name)
        else:
            out.write_text(text)
            print(f"wrote {out.relative_to(ROOT)}")
    if stale:
        print("stale launch files (run tools/gen_launch.py): " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
