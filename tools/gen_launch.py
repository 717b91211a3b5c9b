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
TEMPLATE = '''"""{description} — generated from config/scenarios/{name}.yaml by tools/gen_launch.py.

ros2 launch hydro_bringup {name}.launch.py
"""
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    return LaunchDescription([
{nodes}    ])
'''


def render(desc):
    nodes = ""
    for node in desc["nodes"]:
        args = [f"package={node['package']!r}", f"executable={node['executable']!r}", f"name={node['name']!r}"]
        ns = node.get("namespace", desc.get("namespace"))
        if ns:
            args.append(f"namespace={ns!r}")
        if node.get("parameters"):
            args.append("parameters=[" + pprint.pformat(node["parameters"], width=80, sort_dicts=False) + "]")
        if node.get("remappings"):
            args.append(f"remappings={list(node['remappings'].items())!r}")
        if node.get("arguments"):
            args.append(f"arguments={[str(a) for a in node['arguments']]!r}")
        args.append("output='screen'")
        nodes += "        Node(" + ",\n             ".join(args) + "),\n"
    return TEMPLATE.format(description=desc.get("description", desc["name"]), name=desc["name"], nodes=nodes)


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
