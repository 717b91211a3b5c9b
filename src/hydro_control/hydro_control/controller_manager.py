"""The controllers of one controller node and the switch between them at run time, as ros2_control's
controller manager keeps them (no rclpy; hydro_control.manager_services serves it as the
controller_manager_msgs services of the node).

* A controller is **loaded** under a name: a hydro_control.registry type (``backstepping``) or an
  alias with a type and a gains file (``soft`` = ``pid_position`` with ``pid_position_bench``). Its
  state follows ros2_control's: ``unconfigured`` (loaded) → ``inactive`` (configured: built on the
  node's nominal model with its gains, ``calibrate`` identified once per manager) ⇄ ``active``.
* **One controller at a time is active**: every law claims all valves (ControllerState
  ``claimed_interfaces``: ``<actuator>/valve_command``). :meth:`ControllerManager.switch` has
  SwitchController's semantics (ros2_control jazzy): STRICT refuses the whole request at the first
  bad entry (unknown, unconfigured, a conflict) and switches nothing; BEST_EFFORT (also strictness 0,
  AUTO and FORCE_AUTO, as upstream jazzy treats them) drops the bad entries, an entry already in its
  target state is no error, and the answer is false only if every entry of a non-empty list was
  dropped. Activating while another stays active is a conflict (both claim the valves): deactivate
  it in the same request. With none active the node sends neutral valves (the machine holds).
* **Bumpless**: the switch takes effect at the next control step (:meth:`compute`, one executor
  thread: between two steps). The incoming law continues the outgoing one's velocity estimates
  (Controller.take_estimator), then ``start(measurement, last_command, reference, feedforward,
  previous)`` initialises its state from the step's measurement, the last command and what the
  outgoing law learnt when it is the same law (hydro_control.base.Controller.start; the per-law
  choices and their bounds: docs/DESIGN.md "Switching controllers"); its ``update`` of that step
  is the first command.
* **Supervised**: with a :attr:`ControllerManager.supervisor` (hydro_control.supervisor; the
  controller node attaches one) every control step goes through it: the active law's command while
  the loop is under control, neutral valves from a trip until its reset (the law then starts
  afresh: :meth:`ControllerManager.reset`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .base import CALIBRATE, Controller, GainError
from .calibration import calibrate
from .registry import CONTROLLERS, load_gains, model_name

UNCONFIGURED, INACTIVE, ACTIVE = "unconfigured", "inactive", "active"
#: SwitchController.strictness (controller_manager_msgs)
BEST_EFFORT, STRICT, AUTO, FORCE_AUTO = 1, 2, 3, 4


class ManagerError(ValueError):
    """A request the manager refuses; the message is the one-line reason."""


@dataclass
class Loaded:
    """One loaded controller: its name, registry type, gains file ('' the type's defaults), state
    and (once configured) the law."""
    name: str
    type: str
    gains_file: str = ""
    state: str = UNCONFIGURED
    controller: Controller | None = None
    inputs: tuple = field(default=())        # the inputs its law reads (topics), once configured


def inputs_of(cls) -> tuple:
    """The topics a controller class reads: hydraulics/state, reference and, if it uses them,
    joint_states and feedforward."""
    return (("hydraulics/state",) + (("joint_states",) if cls.uses_joint_states else ())
            + ("reference",) + (("feedforward",) if cls.needs_feedforward else ()))


class ControllerManager:
    """The loaded controllers of one node on ``model`` (the nominal model), run every ``dt`` s.
    ``inputs``: the topics the node subscribes (a law that needs another is refused at load);
    None: any. ``calibration``: a hydro_control.calibration result at hand (else identified on
    ``model`` when a gains file first says ``calibrate``)."""

    def __init__(self, model, dt: float, *, inputs=None, calibration=None):
        self.model, self.dt = model, float(dt)
        self.inputs = None if inputs is None else set(inputs)
        self.calibration = calibration
        self.loaded: dict[str, Loaded] = {}
        self.n = len(model.hyd.specs)
        self.valves = [f"{name}/valve_command" for name in model.hyd.names]
        self.last_command = np.zeros(self.n)
        self._law = None                 # the law that computed the last command (None: neutral)
        self._take_over = False          # a switch activated a law: start() at the next compute
        self.took_over = False           # the last compute was an incoming law's first command
        self.log = None                  # log(text): told the step a switch takes effect
        self.supervisor = None           # hydro_control.supervisor.Supervisor of every compute (None: none)

    # -- load / configure / unload ---------------------------------------------------------------
    def load(self, name: str, type: str | None = None, gains_file: str = "") -> Loaded:
        """Load ``name`` (unconfigured): a registry type, or an alias of ``type`` with ``gains_file``."""
        if not name:
            raise ManagerError("a controller needs a name")
        if name in self.loaded:
            raise ManagerError(f"a controller named {name!r} is already loaded ({self.loaded[name].state})")
        kind = type or name
        if kind not in CONTROLLERS:
            what = f"{name!r}: type {kind!r}" if type else f"{name!r}"
            raise ManagerError(f"cannot load {what}: not a hydro_control.registry type (one of "
                               f"{', '.join(CONTROLLERS)}), and no alias with a type")
        missing = [i for i in inputs_of(CONTROLLERS[kind]) if self.inputs is not None and i not in self.inputs]
        if missing:
            raise ManagerError(f"cannot load {name!r}: {kind} reads {', '.join(missing)}, which this node does "
                               "not subscribe (list it in the node's controllers parameter at start)")
        self.loaded[name] = entry = Loaded(name, kind, gains_file or "")
        return entry

    def configure(self, name: str, gains: dict | None = None) -> Controller:
        """Build the law of ``name`` (unconfigured or inactive → inactive) with its gains file,
        overlaid by ``gains`` (a mapping, e.g. the node's parameters); GainError/ManagerError name
        the bad key. An active controller is not reconfigured."""
        entry = self._get(name)
        if entry.state == ACTIVE:
            raise ManagerError(f"cannot configure {name!r}: it is active (deactivate it first)")
        base = self._gains(entry)
        if gains:
            base.update(gains)
        cls = CONTROLLERS[entry.type]
        entry.controller = cls(self.model, base, self.dt)
        entry.inputs, entry.state = inputs_of(cls), INACTIVE
        return entry.controller

    def _gains(self, entry: Loaded) -> dict:
        robot = model_name(self.model)
        gains = load_gains(entry.type, entry.gains_file or None, robot=robot)
        if any(isinstance(v, str) and v == CALIBRATE for v in gains.values()):
            if self.calibration is None:
                self.calibration = calibrate(self.model)      # once per manager (slow: a model identification)
            gains = load_gains(entry.type, entry.gains_file or None, robot=robot, calibration=self.calibration)
        return gains

    def unload(self, name: str) -> None:
        """Forget ``name`` (not while active, as ros2_control)."""
        entry = self._get(name)
        if entry.state == ACTIVE:
            raise ManagerError(f"cannot unload {name!r}: it is active (deactivate it first)")
        del self.loaded[name]

    def _get(self, name: str) -> Loaded:
        if name not in self.loaded:
            raise ManagerError(f"no controller named {name!r} is loaded (loaded: {', '.join(self.loaded) or 'none'})")
        return self.loaded[name]

    # -- switch ------------------------------------------------------------------------------------
    @property
    def active(self) -> Loaded | None:
        return next((e for e in self.loaded.values() if e.state == ACTIVE), None)

    def switch(self, activate=(), deactivate=(), strictness: int = BEST_EFFORT) -> tuple[bool, str]:
        """SwitchController (module docstring): (ok, message). Applied at once to the states; the
        incoming law takes the valves at the next :meth:`compute`."""
        strict = strictness == STRICT
        notes, dropped = [], {"activate": 0, "deactivate": 0}

        def bad(kind, reason):
            if strict:
                raise ManagerError(reason + " (STRICT: nothing switched)")
            notes.append(reason)
            dropped[kind] += 1

        try:
            off = []
            for name in dict.fromkeys(deactivate):
                entry = self.loaded.get(name)
                if entry is None:
                    bad("deactivate", f"cannot deactivate {name!r}: not loaded")
                elif entry.state != ACTIVE and name not in activate:
                    if strict:
                        bad("deactivate", f"cannot deactivate {name!r}: it is not active ({entry.state})")
                    notes.append(f"{name!r} is {entry.state} already")
                else:
                    off.append(name)
            current = self.active
            staying = current.name if current is not None and current.name not in off else None
            on = []
            for name in dict.fromkeys(activate):
                entry = self.loaded.get(name)
                if entry is None:
                    bad("activate", f"cannot activate {name!r}: not loaded")
                elif entry.state == UNCONFIGURED:
                    bad("activate", f"cannot activate {name!r}: unconfigured (configure it first)")
                elif name == staying:
                    if strict:
                        bad("activate", f"cannot activate {name!r}: it is active already")
                    notes.append(f"{name!r} is active already")
                elif staying is not None or on:
                    holder = staying or on[0]
                    bad("activate", f"cannot activate {name!r}: {holder!r} commands the valves (deactivate it "
                                    "in the same request)")
                else:
                    on.append(name)
        except ManagerError as exc:
            return False, str(exc)
        for kind, names in (("activate", activate), ("deactivate", deactivate)):
            if names and dropped[kind] == len(set(names)):
                return False, "; ".join(notes)
        for name in off:
            self.loaded[name].state = INACTIVE
        for name in on:
            self.loaded[name].state = ACTIVE
        if on or off:
            self._take_over = bool(on)
        done = ", ".join([f"activated {n!r}" for n in on] + [f"deactivated {n!r}" for n in off]) or "nothing to switch"
        return True, "; ".join([done] + notes)

    # -- the control step ----------------------------------------------------------------------------
    def compute(self, measurement, reference=None, feedforward=None, step=None) -> np.ndarray:
        """The valve command of this control step (``step``: its number, for the log): the active
        law's (neutral with none), through the :attr:`supervisor` if there is one. At the first
        step after a switch the incoming law takes over bumplessly (module docstring)."""
        if self.supervisor is None:
            return self._compute(measurement, reference, feedforward, step)
        entry, self.took_over = self.active, False
        joints = entry is None or entry.controller.uses_joint_states
        volts = self.supervisor.supervise(measurement, reference, lambda: self._compute(measurement, reference, feedforward,
                                                                                  step), step, joints)
        self.last_command = np.asarray(volts, dtype=float)
        return self.last_command

    def _compute(self, measurement, reference, feedforward, step) -> np.ndarray:
        entry, self.took_over = self.active, False
        if entry is None:
            volts, self._law = np.zeros(self.n), None
        else:
            law = entry.controller
            if self._take_over and law is not self._law:
                self.took_over = True
                if self.log is not None:
                    self.log(f"{entry.name} commands the valves from step {step}")
                law.take_estimator(self._law)
                m = law.estimate(measurement)
                law.start(m, self.last_command.copy(), reference, feedforward, previous=self._law)
                volts = law.update(m, reference, feedforward)
            else:
                volts = law.control(measurement, reference, feedforward)
            self._law = law
        self._take_over = False
        self.last_command = np.asarray(volts, dtype=float)
        return self.last_command

    def reset(self) -> None:
        """Start afresh (stale inputs, a lifecycle activate): the active law and its estimator reset,
        no take-over pending, the last command neutral."""
        entry = self.active
        if entry is not None:
            entry.controller.reset()
            entry.controller.reset_estimator()
            self._law = entry.controller
        self._take_over = False
        self.last_command = np.zeros(self.n)

    def needed_inputs(self) -> set:
        """The topics the loaded controllers read (what the node subscribes)."""
        return set().union(*(inputs_of(CONTROLLERS[e.type]) for e in self.loaded.values()))

    @property
    def reference_rows(self) -> int:
        """The reference rows the active law needs (3 with none)."""
        entry = self.active
        return entry.controller.reference_rows if entry is not None else 3

    def describe(self, entry: Loaded) -> dict:
        """ControllerState's fields of one entry (controller_manager_msgs/ControllerState)."""
        return {"name": entry.name, "state": entry.state, "type": f"hydro_control/{entry.type}",
                "claimed_interfaces": list(self.valves) if entry.state == ACTIVE else [],
                "required_command_interfaces": list(self.valves),
                "required_state_interfaces": list(entry.inputs or inputs_of(CONTROLLERS[entry.type]))}


__all__ = ["ControllerManager", "Loaded", "ManagerError", "GainError", "inputs_of", "UNCONFIGURED", "INACTIVE",
           "ACTIVE", "BEST_EFFORT", "STRICT", "AUTO", "FORCE_AUTO"]
