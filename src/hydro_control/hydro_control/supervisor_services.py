"""The motion supervisor on the controller node (rclpy adapter of hydro_control.supervisor;
docs/DESIGN.md "The motion supervisor").

* Parameters ``supervisor.enabled`` (bool, default true) and ``supervisor.<key>`` for every key of
  :attr:`Supervisor.GAINS <hydro_control.supervisor.Supervisor.GAINS>` — one value or one per
  actuator, the defaults derived from the robot description; given at start (``-p``, a params
  file) or set while running (``ros2 param set``: a bad value is refused with the reason).
* A trip: one ERROR line, and ``/diagnostics`` at ERROR with the reason (published at once, then
  at 1 Hz) until the reset (hydro_common.health's standing condition ``supervisor trip``; its
  value there counts the trips).
* Service ``~/reset_supervisor`` (std_srvs/Trigger; ``/controller/reset_supervisor``): clears the
  trip — the active law starts afresh at the next control step; the answer says what it cleared.
"""
from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from std_srvs.srv import Trigger

from hydro_common.parameters import as_bool, declare

from .supervisor import Supervisor

KIND = "supervisor trip"


def attach_supervisor(node, manager) -> Supervisor:
    """A :class:`Supervisor` on ``manager``'s model as ``manager.supervisor``, its parameters,
    its reset service and its /diagnostics on ``node`` (the controller node's configure)."""
    # node.health (the step host's) is made after the manager: looked up when needed
    def tripped(trip):                            # a standing condition: logged once, ERROR until cleared
        node.health.condition(KIND, trip.reason, "error")
        node.health.publish_diagnostics()

    supervisor = Supervisor(manager.model, log=None, on_trip=tripped, restart=manager.reset)
    enabled = declare(node, "supervisor.enabled", True, "the motion supervisor checks every control step "
                      "(settable)", check=as_bool(), on_set=lambda on: supervisor.configure({"enabled": on}))
    supervisor.configure({"enabled": enabled})
    given = {}
    for key, value in supervisor.settings().items():
        gain, name = Supervisor.GAINS[key], f"supervisor.{key}"
        default = value[0] if len(set(value)) == 1 else value
        text = f"{gain.doc} ({gain.unit}; one value or one per actuator; settable)"
        actual = (node.get_parameter(name) if node.has_parameter(name) else node.declare_parameter(
            name, default, ParameterDescriptor(dynamic_typing=True, description=text))).value
        if actual != default:
            given[key] = actual
    try:
        supervisor.configure(given)               # given at start (-p, a params file)
    except ValueError as exc:
        raise ValueError(f"parameter {exc}") from None

    def on_set(params):
        changes = {p.name[len("supervisor."):]: p.value for p in params
                   if p.name.startswith("supervisor.") and p.name != "supervisor.enabled"}
        try:
            supervisor.configure(changes)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if changes:
            node.get_logger().info(f"supervisor changed: {changes}")
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(on_set)

    def reset(request, response):
        response.message, response.success = supervisor.reset(), True
        node.health.condition(KIND, None)
        node.get_logger().info(response.message)
        return response

    node.create_service(Trigger, "~/reset_supervisor", reset)
    manager.supervisor = supervisor
    return supervisor
