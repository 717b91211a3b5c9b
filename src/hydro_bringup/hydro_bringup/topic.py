"""``hydro topic list | echo | hz | pub`` — ros2 topic's jobs on rclpy."""
from __future__ import annotations

import os
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
import yaml
from rclpy.node import Node

from .messages import import_type, one_line, set_fields, to_data


class _Dumper(yaml.SafeDumper):
    pass


def _flow_free(dumper, data):
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items(), flow_style=False)


_Dumper.add_representer(dict, _flow_free)


def to_yaml(msg) -> str:
    """A message as ros2 topic echo prints it: block YAML in field order, then '---'."""
    return yaml.dump(to_data(msg), Dumper=_Dumper, default_flow_style=False, sort_keys=False,
                     allow_unicode=True) + "---"


def _node(name):
    rclpy.init()
    return Node(name, start_parameter_services=False)


def wait_for_type(node, topic, timeout):
    """The topic's type from the graph (first advertised type); None if it never appears."""
    end = time.monotonic() + timeout
    full = node.resolve_topic_name(topic)
    while time.monotonic() < end:
        for name, types in node.get_topic_names_and_types():
            if name == full and types:
                return name, types[0]
        rclpy.spin_once(node, timeout_sec=0.1)
    return full, None


def cmd_list(args) -> int:
    node = _node("hydro_topic_list")
    end = time.monotonic() + args.wait
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    for name, types in sorted(node.get_topic_names_and_types()):
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def _field(data, path):
    for part in path.split("."):
        if isinstance(data, list):
            data = data[int(part)]
        else:
            data = data[part]
    return data


def cmd_echo(args) -> int:
    """Print the topic's messages as YAML. ``--timeout`` (s, from the start) bounds the wait for the
    topic to appear and, with ``--once``, for its first message: none within it exits 1 with one line.
    (ros2 topic echo's --timeout, jazzy and rolling, instead ends the echo that many seconds after the
    topic's type was found, with exit code 0 and no word whether a message came, and it fails at once
    on a topic not yet on the graph.)"""
    deadline = time.monotonic() + args.timeout
    node = _node("hydro_topic_echo")
    name, type_str = wait_for_type(node, args.topic, args.timeout)
    if type_str is None:
        print(f"error: topic {name} not found within {args.timeout:g} s (is a publisher running in "
              f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}?)", file=sys.stderr)
        node.destroy_node()
        rclpy.shutdown()
        return 1
    cls = import_type(type_str)
    done = []

    def on_msg(msg):
        if args.field:
            value = _field(to_data(msg), args.field)
            print(yaml.dump(value, Dumper=_Dumper, default_flow_style=False, sort_keys=False).rstrip() + "\n---")
        else:
            print(to_yaml(msg))
        sys.stdout.flush()
        done.append(1)

    node.create_subscription(cls, name, on_msg, 10)
    code = 0
    try:
        while rclpy.ok() and not (args.once and done):
            if args.once and time.monotonic() >= deadline:
                print(f"error: no message on {name} [{type_str}] within {args.timeout:g} s", file=sys.stderr)
                code = 1
                break
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return code


def cmd_hz(args) -> int:
    node = _node("hydro_topic_hz")
    name, type_str = wait_for_type(node, args.topic, args.timeout)
    if type_str is None:
        print(f"error: topic {name} not found", file=sys.stderr)
        return 1
    stamps = []
    node.create_subscription(import_type(type_str), name, lambda m: stamps.append(time.monotonic()), 100, raw=True)
    last = time.monotonic()
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
            if time.monotonic() - last >= 1.0 and len(stamps) > 1:
                window = stamps[-args.window:]
                periods = [b - a for a, b in zip(window, window[1:])]
                mean = sum(periods) / len(periods)
                print(f"average rate: {1.0 / mean:.3f}\n\tmin: {min(periods):.6f}s max: {max(periods):.6f}s "
                      f"window: {len(window)}")
                sys.stdout.flush()
                last = time.monotonic()
                if args.count and len(stamps) >= args.count:
                    break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def cmd_pub(args) -> int:
    cls = import_type(args.type)
    msg = cls()
    try:
        set_fields(msg, yaml.safe_load(args.values) or {})
    except (ValueError, TypeError, AssertionError, yaml.YAMLError) as exc:
        print(f"error: cannot build {args.type} from {args.values!r}: {one_line(exc)}", file=sys.stderr)
        return 2
    node = _node("hydro_topic_pub")
    pub = node.create_publisher(cls, args.topic, 10)
    count = 0
    try:
        end = time.monotonic() + args.wait_matching
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        while rclpy.ok():
            pub.publish(msg)
            count += 1
            print(f"publishing #{count}: {to_data(msg)}")
            if args.once or (args.times and count >= args.times):
                rclpy.spin_once(node, timeout_sec=0.2)
                break
            rclpy.spin_once(node, timeout_sec=1.0 / args.rate)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0
