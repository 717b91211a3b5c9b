"""ROS parameters of hydro's nodes: :func:`declare` (a value always, read-only unless settable,
validated by a check of :mod:`hydro_common.checks`, a bad one naming the parameter) and
:func:`settable` (a dict of gains as ``<prefix>.<key>`` parameters applied at start and while running)."""
from __future__ import annotations

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

from .checks import as_bool, as_float, as_floats, as_int, one_of  # noqa: F401  (re-exported for the nodes)


def declare(node, name: str, default, description: str = "", *, read_only: bool = True, check=None, on_set=None):
    """Declare a parameter with a value (so ``ros2 param get/dump`` always answer), read-only unless
    it can change at run time (``ros2 param set`` on a start-only parameter is refused by rclpy with
    the reason), dynamically typed (an integer list for a float list is accepted and converted by
    ``check``), and validated: ``check(value)`` returns the converted value or raises ValueError
    with the reason — the start then fails with a message naming the parameter (run_node: exit 2).
    ``on_set(value)``: the parameter is settable while running; a set is checked by ``check`` the same
    way (refused with the reason, the old value stays) and then applied by ``on_set``."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only and on_set is None,
                                     dynamic_typing=True)
    value = (node.get_parameter(name) if node.has_parameter(name)      # a managed node configured again
             else node.declare_parameter(name, default, descriptor)).value
    if on_set is not None:
        node.add_on_set_parameters_callback(lambda params: _apply(params, name, check, on_set))
    if check is None:
        return value
    try:
        return check(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"parameter '{name}' = {value!r}: {exc}") from None


def _apply(params, name, check, on_set) -> SetParametersResult:
    for p in params:
        if p.name == name:
            try:
                value = check(p.value) if check is not None else p.value
            except (TypeError, ValueError) as exc:
                return SetParametersResult(successful=False, reason=f"{name} = {p.value!r}: {exc}")
            on_set(value)
    return SetParametersResult(successful=True)


def settable(node, prefix: str, values: dict, apply, describe: str = "gain") -> None:
    """Each entry of ``values`` as a ROS parameter ``<prefix>.<key>`` (one number or a list): a value
    given at start (``-p prefix.key:=…``, a params file) is applied at once, and ``ros2 param set``
    applies a valid one while running; ``apply(changes)`` raises ValueError with the reason for a bad
    one (at start: the node does not start, naming the parameter; running: the set is refused and
    the old value stays)."""
    given = {}
    for key, value in values.items():
        default = [float(v) for v in np.ravel(value)] if np.ndim(value) else float(value)
        name = f"{prefix}.{key}"
        actual = (node.get_parameter(name) if node.has_parameter(name) else node.declare_parameter(
            name, default, ParameterDescriptor(dynamic_typing=True, description=f"{describe} {key}"))).value
        if actual != default:
            given[key] = actual
    if given:
        try:
            apply(given)
        except ValueError as exc:
            reason = str(exc)          # the check's own message names the gain already, or it is named here
            raise ValueError(reason if reason.startswith(f"{prefix}.") else
                             f"parameter '{prefix}.{next(iter(given))}': {reason}") from None
        node.get_logger().info(f"{prefix} from the parameters: {given}")

    def on_set(params):
        changes = {p.name[len(prefix) + 1:]: p.value for p in params if p.name.startswith(prefix + ".")}
        if changes:
            try:
                apply(changes)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            node.get_logger().info(f"{prefix} changed: {changes}")
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(on_set)
