"""In-process closed loop: a controller class against a plant, step by step exactly as the lockstep
process graph runs it (state k → reference, feedforward and command for step k → plant advances to
k + 1), for tests and fast experiment sweeps. No rclpy. The controller is driven through the same
step host as the controller node (hydro_common.steps.StepCore: which step computes, decimation and
hold), so this run and the DDS graph compute the same steps from the same inputs by construction.
The motion supervisor (hydro_control.supervisor) checks every control step here as in the node: on
by default, its defaults derived from the controller's model.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hydro_common.steps import Port, StepCore
from hydro_dynamics.feedforward import load_feedforward
from hydro_sim.disturbances import make_disturbance
from hydro_sim.mismatch import machine_description
from hydro_sim.model import load_model
from hydro_sim.plant import load_plant
from hydro_sim.sensors import Machine

from .base import Measurement
from .registry import make_controller
from .supervisor import Supervisor
from .trajectories import make_reference


@dataclass
class RunLog:
    """Arrays over the steps of a run (row k: the state of step k and the command computed from it).
    ``q``, ``qd``, ``length``, ``p_a``, ``p_b`` are what the machine's sensors gave the controller
    (the topics' values); ``q_true``, ``qd_true``, ``length_true`` the plant's exact state (the
    ``ground_truth/*`` topics), which the metrics use. With ideal sensors the two are equal."""
    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qd: list = field(default_factory=list)
    q_ref: list = field(default_factory=list)
    length: list = field(default_factory=list)
    length_ref: list = field(default_factory=list)
    volts: list = field(default_factory=list)
    p_a: list = field(default_factory=list)
    p_b: list = field(default_factory=list)
    q_true: list = field(default_factory=list)
    qd_true: list = field(default_factory=list)
    length_true: list = field(default_factory=list)

    def arrays(self) -> dict:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


def run_closed_loop(plant, controller, reference, steps: int, feedforward=None, every: int = 1,
                    disturbance=None, model=None, monitor=None, supervisor=True) -> dict:
    """Run ``steps`` plant periods. ``plant``: a hydro_sim.sensors.Machine (the plant behind its
    sensors, valve electronics and delays) or a bare plant (ideal sensors). ``reference(t)`` →
    (rows, nq) array (q_d, q̇_d, q̈_d[, q⃛_d]); ``feedforward(reference_rows)`` → (2, nq) or None;
    the controller is updated every ``every`` plant periods (a slower control rate, e.g. the
    thesis' 10 ms) and its command held between. The reference of step k is taken at t = k·dt,
    as the trajectory node stamps it (the plant's own clock, a sum of dt, differs from it in the
    last bits). ``disturbance(plant)`` (hydro_sim.disturbances) sets the plant's external load
    before each step, as the plant node does. ``model`` (default the plant) maps the reference to
    actuator lengths for the log (``length_ref``); ``monitor(plant)`` is called with the true plant
    at every logged step (an experiment's own records: the supply pressure, …). ``supervisor``:
    True (default) the motion supervisor with its defaults on the controller's model, a mapping of
    overrides, a :class:`~hydro_control.supervisor.Supervisor` (to read its trip afterwards), or
    None/False: none — as the controller node's ``supervisor.*`` parameters."""
    machine = plant if isinstance(plant, Machine) else Machine(plant)
    plant = machine.plant
    model = plant if model is None else model
    log = RunLog()
    k0 = int(round(plant.t / plant.dt))
    # a Controller estimates what the machine does not measure (Controller.control); any object
    # with update(measurement, reference, feedforward) is driven as it is
    control = getattr(controller, "control", None) or controller.update
    supervisor = supervised(supervisor, controller, model)
    joints = getattr(controller, "uses_joint_states", True)

    def compute(step, t, i):
        law = lambda: control(i["hydraulics/state"], i["reference"], i.get("feedforward"))  # noqa: E731
        return law() if supervisor is None else supervisor.supervise(i["hydraulics/state"], i["reference"], law, step, joints)
    ports = (Port("reference"),) + ((Port("feedforward"),) if feedforward is not None else ())
    core = StepCore(Port("hydraulics/state"), ports, dt=plant.dt, decimation=every, neutral=np.zeros(len(plant.hyd.specs)),
                    compute=compute)
    for k in range(k0, k0 + steps):
        reading = machine.measure()
        m = Measurement.from_outputs(plant.t, reading)
        ref = reference(k * plant.dt)
        core.offer("reference", k, k * plant.dt, ref)
        if feedforward is not None and k % every == 0:
            core.offer("feedforward", k, k * plant.dt, feedforward(ref))
        [command] = core.offer("hydraulics/state", k, plant.t, m)
        volts = command.value
        length_ref, _ = model.actuator_lengths(ref[0], ref[1])
        true = machine.truth
        log.t.append(plant.t), log.q.append(m.q), log.qd.append(m.qd), log.q_ref.append(ref[0].copy())
        log.length.append(m.length), log.length_ref.append(np.array(length_ref)), log.volts.append(np.array(volts))
        log.p_a.append(m.p_a), log.p_b.append(m.p_b)
        log.q_true.append(true.q), log.qd_true.append(true.qd), log.length_true.append(true.length)
        if monitor is not None:
            monitor(plant)
        if disturbance is not None:
            disturbance(plant)
        machine.set_valves(volts)
        machine.step()
    return log.arrays()


def supervised(supervisor, controller, model):
    """The run's :class:`Supervisor` (or None) from run_closed_loop's ``supervisor`` argument: on the
    controller's model (the nominal one; else ``model``); a trip's reset restarts the controller."""
    if supervisor is None or supervisor is False:
        return None
    if not isinstance(supervisor, Supervisor):
        supervisor = Supervisor(getattr(controller, "model", None) or model,
                                None if supervisor is True else dict(supervisor))
    if supervisor.restart is None:
        supervisor.restart = lambda: [getattr(controller, name, lambda: None)() for name in ("reset", "reset_estimator")]
    return supervisor


@dataclass
class RunSpec:
    """One closed-loop run as data — what the in-process runner (:func:`run_in_process`) and the
    four-process DDS transport (``hydro_bringup.transport.run_dds``: plant, trajectory, feedforward
    and controller nodes in lockstep) both execute, so the two give the same log sample by sample.

    ``robot``: a config/robots name, a YAML path or a (path, description) pair
    (hydro_sim.plant.variant_description) — the nominal description: the *model* the controller,
    feedforward and trajectory get; ``mismatch``: how the *machine* the plant simulates differs from
    it (hydro_sim.mismatch: a set name such as ``typical``, ``key=value,…`` text or a mapping; the
    plant node's parameter); ``sensors``: the machine's sensor set (``ideal`` or a set of the robot
    YAML's ``sensors:``, e.g. ``rig``) and ``seed`` its noise seed; ``gains``: the controller's gains
    with every ``calibrate`` already resolved (numbers, identified on the machine), so both
    transports use the same values; ``every``: the controller runs every ``every`` plant periods
    and holds its command between (the controller node's ``decimation``); ``trajectory``: a name of
    :mod:`hydro_control.trajectories`."""
    robot: Any
    controller: str
    gains: dict
    trajectory: str
    steps: int
    initial: tuple = ()
    every: int = 1
    dt: float = 1e-3
    method: str = "nerm"
    disturbance: str | None = None        # hydro_sim.disturbances name (the plant node's parameter)
    mismatch: Any = None                  # hydro_sim.mismatch (the plant node's parameter)
    sensors: str = "ideal"                # hydro_sim.sensors set (the plant node's parameter)
    seed: int = 0                         # the sensors' noise seed (the plant node's parameter)
    supervisor: Any = None                # hydro_control.supervisor overrides (None: its defaults; False: off)


def load_machine(spec: RunSpec):
    """The machine of a RunSpec: the plant of the robot with the mismatch applied, behind its sensors."""
    robot = machine_description(spec.robot, spec.mismatch)
    plant = load_plant(robot, spec.dt, list(spec.initial))
    return Machine(plant, spec.sensors, spec.seed, description=robot[1])


def run_in_process(spec: RunSpec, plant=None, model=None) -> dict:
    """Execute a :class:`RunSpec` in this process. ``plant``: the machine (default
    :func:`load_machine`; a bare plant is taken with ideal sensors); ``model``: the nominal plant
    model the controller gets (default loaded from ``spec.robot``, never the machine)."""
    machine = plant if plant is not None else load_machine(spec)
    model = model if model is not None else load_model(spec.robot, spec.dt)
    controller = make_controller(spec.controller, model, dict(spec.gains), spec.dt * spec.every)
    feedforward = load_feedforward(spec.robot, spec.method).compute if controller.needs_feedforward else None
    reference = make_reference(model, spec.trajectory, q0=spec.initial or None)
    true_plant = getattr(machine, "plant", machine)
    return run_closed_loop(machine, controller, reference, spec.steps, feedforward, spec.every,
                           make_disturbance(spec.disturbance, true_plant), model=model,
                           supervisor=True if spec.supervisor is None else spec.supervisor)
