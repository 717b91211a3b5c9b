"""The controller manager's services and parameters on a node (rclpy adapter of
hydro_control.controller_manager; docs/DESIGN.md "Switching controllers").

Services (controller_manager_msgs, as ros2_control's controller manager serves them), under the
node's private namespace — ``/controller/list_controllers`` for the controller node:
``~/list_controllers``, ``~/load_controller``, ``~/configure_controller``, ``~/switch_controller``,
``~/unload_controller``. A refused request is answered ``ok = false`` and its reason logged (the
switch's also in ``message``); no exception leaves a callback.

Parameters:

* ``controllers`` (string, start only): names of controllers loaded and configured at configure,
  inactive, separated by commas or spaces — registry types or aliases. The node subscribes what
  any of them (and the start controller) reads; a controller loaded later may read no more.
* ``<name>.type`` (start only): the registry type of the entry ``name`` (default: ``name`` itself,
  which must then be a type); ``<name>.gains_file``: its gains file (default: the type's own).
* ``<name>.gains.<key>``: each gain of a configured controller other than the start controller
  (whose gains are the node's ``gains.<key>``), declared at its configure: a value given at start
  (``-p``, a params file — so a dump loaded with ``--params-file`` restores them) is the gain its
  law uses, ``ros2 param set`` applies a valid value at once and refuses a bad one with the reason;
  unload undeclares them.
"""
from __future__ import annotations

import re

import numpy as np
from controller_manager_msgs.msg import ControllerState
from controller_manager_msgs.srv import (ConfigureController, ListControllers, LoadController, SwitchController,
                                         UnloadController)
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

from hydro_common.parameters import declare

from .controller_manager import ControllerManager, ManagerError
from .supervisor_services import attach_supervisor


def attach_manager(node, model, dt: float, name: str, gains_file: str):
    """The controller node's manager (its configure): parameter ``controllers`` declared, the
    services attached, ``name`` (with ``gains_file``) active and the listed ones inactive, the
    node's inputs what any of them reads, the step a switch takes effect logged, and the motion
    supervisor attached (hydro_control.supervisor_services). → (manager, the law of ``name``)."""
    listed = declare(node, "controllers", "", "more controllers, loaded and configured inactive: registry "
                     "types or aliases with <name>.type (commas or spaces; start only)")
    manager = ControllerManager(model, dt)
    law = ManagerServices(node, manager, name).setup(gains_file, listed)
    manager.inputs = manager.needed_inputs()
    manager.log = node.get_logger().info
    attach_supervisor(node, manager)                      # hydro_control.supervisor_services
    return manager, law


def names_of(text: str) -> list[str]:
    """The entries of the ``controllers`` parameter (commas or spaces)."""
    return [n for n in re.split(r"[,\s]+", text or "") if n]


class ManagerServices:
    """Serve ``manager`` on ``node``; ``start``: the name of the node's own controller (its gains
    are ``gains.*``, it cannot be unloaded)."""

    def __init__(self, node, manager: ControllerManager, start: str):
        self.node, self.manager, self.start, self.log = node, manager, start, node.get_logger()
        self._gain_params: dict[str, list[str]] = {}          # name → its declared <name>.gains.* parameters
        node.add_on_set_parameters_callback(self._on_set)
        for srv, name, handle in ((ListControllers, "list_controllers", self._list),
                                  (LoadController, "load_controller", lambda r: self.load(r.name)),
                                  (ConfigureController, "configure_controller", lambda r: self.configure(r.name)),
                                  (SwitchController, "switch_controller", self._switch),
                                  (UnloadController, "unload_controller", lambda r: self.unload(r.name))):
            node.create_service(srv, f"~/{name}", self._guard(name, handle))

    def _guard(self, name, handle):
        """A service callback that answers ok = false with the logged reason instead of raising."""
        def callback(request, response):
            try:
                result = handle(request)
            except (ManagerError, ValueError) as exc:
                self.log.warning(f"{name}: {exc}")
                result = False, str(exc)
            except Exception as exc:                       # a defect: named, never out of the callback
                self.log.error(f"{name}: {type(exc).__name__}: {exc}")
                result = False, f"{type(exc).__name__}: {exc}"
            if isinstance(response, ListControllers.Response):
                response.controller = result if isinstance(result, list) else []
                return response
            response.ok, text = (result, "") if isinstance(result, bool) else result
            if hasattr(response, "message"):
                response.message = text
            return response
        return callback

    # -- the requests ----------------------------------------------------------------------------
    def setup(self, gains_file: str, listed: str):
        """At the node's configure: the start controller loaded with ``gains_file``, configured and
        active, then the ``controllers`` entries loaded and configured (inactive); → the start law."""
        self.manager.load(self.start, self.start, gains_file)
        law = self.manager.configure(self.start)
        self.manager.switch([self.start], [], 2)
        self.preload(listed)
        return law

    def preload(self, text: str) -> None:
        """Load and configure the entries of the ``controllers`` parameter (raise naming the bad one)."""
        for name in names_of(text):
            if name == self.start:
                raise ManagerError(f"parameter 'controllers': {name!r} is the node's controller already")
            self.load(name)
            self.configure(name)

    def load(self, name: str) -> bool:
        kind, gains_file = name, ""
        listed = self.node.has_parameter("controllers") and name in names_of(self.node.get_parameter("controllers").value)
        if listed or self.node.has_parameter(f"{name}.type"):
            kind = declare(self.node, f"{name}.type", name, f"registry type of controller {name} (start only)")
            gains_file = declare(self.node, f"{name}.gains_file", "", f"gains file of controller {name} (start only)")
        self.manager.load(name, kind, gains_file)
        self.log.info(f"loaded {name} ({kind})")
        return True

    def configure(self, name: str) -> bool:
        if name == self.start:
            raise ManagerError(f"{name!r} is the node's controller: configured with the node (its gains: gains.*)")
        self._gain_params.pop(name, None)        # a reconfigure: its parameters stay, their values apply
        law = self.manager.configure(name)
        given, declared = {}, []
        for key, value in law.gains.items():
            pname, default = f"{name}.gains.{key}", [float(v) for v in np.ravel(value)] if np.ndim(value) else float(value)
            actual = (self.node.get_parameter(pname) if self.node.has_parameter(pname) else self.node.declare_parameter(
                pname, default, ParameterDescriptor(dynamic_typing=True, description=f"gain {key} of {name}"))).value
            declared.append(pname)
            if actual != default:
                given[key] = actual
        self._gain_params[name] = declared
        if given:
            try:
                law.set_gains(given)
            except ValueError as exc:
                raise ManagerError(f"parameter '{name}.gains': {exc}") from None
        self.log.info(f"configured {name}" + (f", gains from the parameters: {given}" if given else ""))
        return True

    def _switch(self, request):
        ok, message = self.manager.switch(list(request.activate_controllers), list(request.deactivate_controllers),
                                          request.strictness)
        if ok:                    # one severity per call site (rclpy's loggers refuse a change)
            self.log.info(f"switch_controller: {message}")
        else:
            self.log.warning(f"switch_controller: {message}")
        return ok, message

    def unload(self, name: str) -> bool:
        if name == self.start:
            raise ManagerError(f"cannot unload {name!r}: the node's controller (its gains are gains.*) stays loaded")
        self.manager.unload(name)
        self._forget(name)
        self.log.info(f"unloaded {name}")
        return True

    def _forget(self, name: str) -> None:
        for pname in self._gain_params.pop(name, []):
            if self.node.has_parameter(pname):
                self.node.undeclare_parameter(pname)

    def _list(self, request):
        rate = min(65535, int(round(1.0 / self.manager.dt)))
        return [ControllerState(is_async=False, update_rate=rate, **self.manager.describe(e))
                for e in self.manager.loaded.values()]

    def _on_set(self, params) -> SetParametersResult:
        changes: dict[str, dict] = {}
        for p in params:
            for name, declared in self._gain_params.items():
                if p.name in declared:
                    changes.setdefault(name, {})[p.name[len(name) + len(".gains."):]] = p.value
        for name, gains in changes.items():
            try:
                self.manager.loaded[name].controller.set_gains(gains)
            except (KeyError, AttributeError):
                continue
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=f"{name}.{exc}" if str(exc).startswith("gains.") else str(exc))
            self.log.info(f"{name}.gains changed: {gains}")
        return SetParametersResult(successful=True)
