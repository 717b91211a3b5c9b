"""``hydro param list | get | set | dump | describe NODE …`` — what ``ros2 param`` does, through the
same parameter services (rcl_interfaces ListParameters, GetParameters, SetParameters,
DescribeParameters) with rclpy's AsyncParameterClient. ``dump`` prints the YAML ``--params-file``
format (``/node: {ros__parameters: {…}}``, dotted names nested) that ``ros2 param dump`` prints; ``set`` parses the value
as YAML, as ``ros2 param set`` does, and prints the node's reason when it refuses."""
from __future__ import annotations

import difflib
import sys

import rclpy
import yaml
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from .messages import one_line

_NAMES = {1: "boolean", 2: "integer", 3: "double", 4: "string", 5: "byte array", 6: "boolean array",
          7: "integer array", 8: "double array", 9: "string array"}


def _value(pv):
    """The Python value of an rcl_interfaces/ParameterValue."""
    return parameter_value_to_python(pv)


def _wait(node, future, timeout):
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise TimeoutError("the node did not answer within the timeout")
    return future.result()


def nested(params: dict) -> dict:
    """Dotted parameter names as nested mappings, as ``ros2 param dump`` writes them (``gains.Kp`` →
    ``gains: {Kp: …}``); a name that is both a value and a prefix of others (``gains`` and
    ``gains.Kp``) cannot be written so: TypeError naming it, as ros2cli fails."""
    out: dict = {}
    for name, value in sorted(params.items()):
        *path, leaf = name.split(".")
        level = out
        for part in path:
            level = level.setdefault(part, {})
            if not isinstance(level, dict):
                raise TypeError(f"parameter {name!r}: {part!r} is a value and a prefix of other names")
        if isinstance(level.get(leaf), dict):
            raise TypeError(f"parameter {name!r} is a value and a prefix of other names")
        level[leaf] = value
    return out


def _unknown(node, client, target, args) -> int:
    """The answer to a get/describe of a name the node does not declare: one line, the nearest names."""
    names = _wait(node, client.list_parameters(), args.timeout).result.names
    near = difflib.get_close_matches(args.name, names, n=3)
    also = f" (did you mean {', '.join(repr(n) for n in near)}?)" if near else " (hydro param list " + target + ")"
    print(f"error: {target} has no parameter {args.name!r}{also}", file=sys.stderr)
    return 1


def _parameter(name: str, text: str) -> Parameter:
    """The parameter ``name`` = ``text`` read as YAML (as ros2 param set); ValueError in one line."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"cannot parse {text!r}: {one_line(exc)}") from None
    try:
        return Parameter(name, value=value)
    except TypeError:
        raise ValueError(f"{text!r} is not a parameter value (a number, string, boolean or a list of "
                         "one of them)") from None


def cmd_param(args) -> int:
    if args.verb == "set":              # a bad value is refused before any node is looked for
        try:
            parameter = _parameter(args.name, args.value)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    rclpy.init()
    node = rclpy.create_node("hydro_param", start_parameter_services=False)
    target = args.node if args.node.startswith("/") else f"/{args.node}"
    client = AsyncParameterClient(node, target)
    try:
        if not client.wait_for_services(timeout_sec=args.timeout):
            print(f"error: node {target} not found (no parameter services within {args.timeout:g} s)",
                  file=sys.stderr)
            return 1
        if args.verb in ("list", "dump"):
            names = sorted(_wait(node, client.list_parameters(), args.timeout).result.names)
            if args.verb == "list":
                print(f"{target}:")
                for name in names:
                    print(f"  {name}")
                return 0
            values = _wait(node, client.get_parameters(names), args.timeout).values
            params = nested({name: _value(v) for name, v in zip(names, values)})
            print(yaml.safe_dump({target: {"ros__parameters": params}}, sort_keys=True), end="")
            return 0
        if args.verb == "get":
            values = _wait(node, client.get_parameters([args.name]), args.timeout).values
            if not values:                      # rclpy answers an undeclared name with no values
                return _unknown(node, client, target, args)
            value = values[0]
            if value.type == 0:
                print(f"Parameter not set: {args.name}", file=sys.stderr)
                return 1
            print(f"{_NAMES.get(value.type, 'value')} value is: {_value(value)}")
            return 0
        if args.verb == "describe":
            descriptors = _wait(node, client.describe_parameters([args.name]), args.timeout).descriptors
            if not descriptors:
                return _unknown(node, client, target, args)
            desc = descriptors[0]
            print(f"Parameter name: {desc.name}\n  Type: {_NAMES.get(desc.type, 'not set')}\n"
                  f"  Description: {desc.description}\n  Read only: {desc.read_only}\n"
                  f"  Dynamic typing: {desc.dynamic_typing}")
            return 0
        if args.verb == "set":
            result = _wait(node, client.set_parameters([parameter]), args.timeout).results[0]
            if result.successful:
                print("Set parameter successful")
                return 0
            if "undeclared" in result.reason:   # rclpy's reason: 'Invalid access to undeclared parameter(s): []'
                return _unknown(node, client, target, args)
            print(f"Setting parameter failed: {result.reason}", file=sys.stderr)
            return 1
        return 2
    except TimeoutError as exc:
        print(f"error: {target}: {exc}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
