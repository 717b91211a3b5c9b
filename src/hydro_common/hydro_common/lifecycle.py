"""Managed (lifecycle) nodes — :class:`ManagedNode`, an ``rclpy.lifecycle.LifecycleNode`` whose
subclass writes one method, :meth:`ManagedNode.configure` (what a plain node's constructor did:
read the parameters, load the model, calibrate, create publishers, subscriptions, the step host).

* **configure** runs it; a bad parameter or file fails the transition with one logged line naming
  the key (the node stays ``unconfigured``). **cleanup** (and shutdown) destroys every
  subscription, publisher, timer, service, client and action server that configure created and
  removes its parameter callbacks, so a second configure starts afresh (parameters stay declared,
  with their values: rclpy cannot undeclare a read-only one).
* **activate** starts the step host (``self.host``, :class:`hydro_common.step_node.StepHost`) with a
  fresh protocol state; **deactivate** stops it: an inactive node computes nothing, and a host with
  a ``neutral`` output (the controller) answers each plant state with it — valves to neutral, the
  loop keeps stepping and the machine holds. :meth:`activated` / :meth:`deactivated` are the
  subclass' hooks (the plant pauses and resumes its simulation).
* **shutdown** releases everything and ends the process (``ros2 lifecycle set /x shutdown``).
* Parameter ``autostart`` (default true): the node configures and activates itself at start, so
  ``ros2 run`` works as for a plain node; ``autostart:=false`` leaves it ``unconfigured`` for
  ``ros2 lifecycle set``, a launch file's ChangeState events or ``hydro launch``.
"""
from __future__ import annotations

import difflib

import rclpy.exceptions
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from .checks import as_bool
from .node import guard_callbacks
from .parameters import declare

SUCCESS, FAILURE, ERROR = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE, TransitionCallbackReturn.ERROR
EXPECTED = (ValueError, FileNotFoundError, rclpy.exceptions.ParameterException)


class ManagedNode(LifecycleNode):
    NAME = ""                              # the node's default name (a subclass' own)

    def __init__(self, name: str | None = None, **kwargs):
        super().__init__(name or self.NAME, **kwargs)
        self.autostart = declare(self, "autostart", True, "configure and activate at start; false: wait for "
                                 "ros2 lifecycle set / a launch file (start only)", check=as_bool())
        self.active = False
        self.finished = False              # shut down through the lifecycle: the process ends
        self.host = None
        self._created = None               # what existed before configure
        self._starting = False
        self.last_error: str | None = None  # why the last configure failed

    # -- the subclass' part ------------------------------------------------------------------------
    def configure(self) -> None:
        """Read the parameters, load, create the node's entities (raise ValueError with the reason)."""
        raise NotImplementedError

    def activated(self) -> None:
        """Called after the host started."""

    def deactivated(self) -> None:
        """Called after the host stopped."""

    def released(self) -> None:
        """Called before the entities of configure are destroyed (cleanup, shutdown, a failed configure)."""

    # -- start ----------------------------------------------------------------------------------------
    def start(self) -> bool:
        """configure + activate (autostart); False if configure failed (its reason is logged)."""
        self._starting = True
        try:
            return self.trigger_configure() == SUCCESS and self.trigger_activate() == SUCCESS
        finally:
            self._starting = False

    # -- transitions ----------------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._created = self._entities()
        try:
            self.configure()
            self._check_overrides()
        except Exception as exc:            # ModelError, LayoutError, … name the bad key; another: a defect
            if not self.context.ok():       # Ctrl-C / SIGTERM during a configure (hydro launch's): no error
                self._release()
                return FAILURE
            self.last_error = str(exc) if isinstance(exc, EXPECTED) else f"{type(exc).__name__}: {exc}"
            self.get_logger().error(f"cannot start: {self.last_error}" if self._starting
                                    else f"configure failed: {self.last_error}")
            self._release()
            return FAILURE
        if self.host is not None:
            self.host.active = False
        guard_callbacks(self)               # its new callbacks end quietly when a Ctrl-C lands in them
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.host is not None:
            self.host.activate()
        self.active = True
        self.activated()
        self.get_logger().info("active")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        if self.host is not None:
            self.host.deactivate()
        self.deactivated()
        self.get_logger().info("inactive" + (": answering every state with neutral valves"
                                             if self.host is not None and self.host.neutral is not None else ""))
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._release()
        self.finished = True
        # end the process once the transition's answer is out (a timer, not from inside the service)
        self.create_timer(0.2, lambda: self.context.try_shutdown())
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._release()
        return SUCCESS                      # back to unconfigured

    def _check_overrides(self) -> None:
        """A value given at start (``-p``, a params file) for a parameter the node does not have is
        refused when it is in one of the node's groups (``gains.Kd`` beside ``gains.Kp``: a typo that
        would otherwise run the default gain silently) and logged otherwise (a shared ``/**`` file may
        hold other nodes' parameters, which ROS nodes ignore)."""
        declared = set(self._parameters)
        groups = {name.split(".", 1)[0] for name in declared if "." in name}
        for name in sorted(set(self._parameter_overrides) - declared):
            near = ([d for d in sorted(declared) if d.lower() == name.lower()]      # gains.kp for gains.Kp
                    or difflib.get_close_matches(name, sorted(declared), n=1))
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            if "." in name and name.split(".", 1)[0] in groups:
                raise ValueError(f"parameter '{name}' given, but this node has no such parameter{hint}")
            self.get_logger().warning(f"parameter '{name}' given, but this node has no such parameter{hint}: ignored")

    # -- entities -------------------------------------------------------------------------------------
    def _entities(self) -> dict:
        return {"subscriptions": set(self.subscriptions), "publishers": set(self.publishers),
                "timers": set(self.timers), "services": set(self.services), "clients": set(self.clients),
                "waitables": set(self.waitables), "callbacks": list(self._on_set_parameters_callbacks)}

    def _release(self) -> None:
        if self._created is None:
            return
        before, self._created = self._created, None
        try:
            self.released()
        finally:
            if self.host is not None:
                self.host.close()
            self.host = None
            for cb in list(self._on_set_parameters_callbacks):
                if cb not in before["callbacks"]:
                    self.remove_on_set_parameters_callback(cb)
            for kind, destroy in (("timers", self.destroy_timer), ("subscriptions", self.destroy_subscription),
                                  ("publishers", self.destroy_publisher), ("services", self.destroy_service),
                                  ("clients", self.destroy_client)):
                for entity in set(getattr(self, kind)) - before[kind]:
                    destroy(entity)
            for waitable in set(self.waitables) - before["waitables"]:     # action servers and clients
                self.remove_waitable(waitable)
                waitable.destroy()
