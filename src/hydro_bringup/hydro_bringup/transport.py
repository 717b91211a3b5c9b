"""The DDS transport of the experiments (``hydro experiment NAME --transport dds``): one
:class:`hydro_control.runner.RunSpec` executed as four node processes in lockstep — plant,
trajectory, feedforward (if the controller uses it), controller — in a private ROS_DOMAIN_ID, recorded
by this process into the log format of :func:`hydro_control.runner.run_closed_loop`, so an
experiment's metrics are computed the same way from either transport (docs/topics.md: the
four-process lockstep protocol makes the two logs equal sample by sample).

The recorder subscribes before any node starts; the plant starts first and re-publishes state 0
until the first command, the other nodes' outputs are transient-local with 1 s of history, so nothing
is missed whatever the discovery order. Every sample of every step must arrive: a missing one is an
error that names it (the run is not silently shortened).
"""
from __future__ import annotations

import itertools
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import HYDRAULICS, REFERENCE, VALVE_COMMAND
from hydro_common.node import make_executor
from hydro_control.registry import controller_class
from hydro_control.runner import RunLog, RunSpec
from hydro_sim.mismatch import as_text, parse
from hydro_sim.model import load_model

from .launcher import Process, node_command, private_domain_ids, terminate_cleanly

_domains = itertools.count()


class TransportError(RuntimeError):
    pass


def private_domain() -> int:
    """A ROS_DOMAIN_ID for one run: this process's id and a counter (runs may be in parallel), from
    launcher.private_domain_ids()."""
    ids = private_domain_ids()
    return ids[(os.getpid() * 11 + 17 * next(_domains)) % len(ids)]


def _robot_argument(robot, directory: Path) -> str:
    """The nodes' ``robot`` parameter: a name or path as it is, a (path, description) variant
    written to a YAML in ``directory`` (a relative URDF resolved against the original's folder)."""
    if not isinstance(robot, tuple):
        return str(robot)
    path, desc = robot
    desc = dict(desc)
    if isinstance(desc.get("urdf"), str) and not Path(desc["urdf"]).is_absolute():
        desc["urdf"] = str(Path(path).parent / desc["urdf"])
    out = directory / f"{desc.get('name', Path(path).stem)}.yaml"
    out.write_text(yaml.safe_dump(desc, sort_keys=False))
    return str(out)


def _plain(value):
    """Gains as YAML-safe Python numbers and lists."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    arr = np.asarray(value)
    return arr.tolist() if arr.dtype.kind in "fiub" else value


def scenario_nodes(spec: RunSpec, directory: Path, needs_feedforward: bool, timeout: float) -> list[dict]:
    """The four nodes of a run (name, package, executable, parameters)."""
    robot = _robot_argument(spec.robot, directory)
    gains = directory / "gains.yaml"
    gains.write_text(yaml.safe_dump({"gains": _plain(spec.gains)}))
    rate = 1.0 / spec.dt
    initial = [float(x) for x in spec.initial]
    plant = {"robot": robot, "rate": rate, "mode": "lockstep", "max_steps": int(spec.steps),
             "lockstep_timeout": float(timeout), "disturbance": spec.disturbance or ""}
    if spec.mismatch:                  # the machine only: the other nodes load the nominal model
        plant["mismatch"] = as_text(parse(spec.mismatch))
    if spec.sensors and spec.sensors != "ideal":
        plant["sensors"], plant["seed"] = spec.sensors, int(spec.seed)
    trajectory = {"robot": robot, "trajectory": spec.trajectory, "rate": rate, "mode": "lockstep"}
    if initial:
        plant["initial_positions"] = trajectory["initial_positions"] = initial
    nodes = [{"name": "plant", "package": "hydro_sim", "executable": "plant_node", "parameters": plant},
             {"name": "trajectory", "package": "hydro_control", "executable": "trajectory_node",
              "parameters": trajectory}]
    if needs_feedforward:
        nodes.append({"name": "feedforward", "package": "hydro_control", "executable": "feedforward_node",
                      "parameters": {"robot": robot, "method": spec.method}})
    nodes.append({"name": "controller", "package": "hydro_control", "executable": "controller_node",
                  "parameters": {"robot": robot, "controller": spec.controller, "gains_file": str(gains),
                                 "rate": rate, "mode": "lockstep", "decimation": int(spec.every)}})
    return nodes


def run_dds(spec: RunSpec, plant=None, model=None, log_dir=None, timeout: float = 300.0,
            step_timeout: float = 60.0, hosts: dict[str, list[str]] | None = None) -> dict:
    """Execute ``spec`` over DDS; returns the arrays of :class:`hydro_control.runner.RunLog`. The
    signature of :func:`hydro_control.runner.run_in_process`: ``plant`` is not used (the plant is
    a process), ``model`` is the model of ``spec.robot`` (for the reference's actuator lengths;
    hydro_sim.model.load_model if None). ``timeout``: wall seconds for the whole run; ``step_timeout``: the plant's lockstep
    timeout (a fresh install compiles the nodes' kernels on their first messages). ``hosts``: a
    command prefix per node name that runs it elsewhere — ``{"plant": ["ip", "netns", "exec", "A"]}``
    (tests/test_two_hosts.py: plant and controller side in two network namespaces), or an ``ssh``
    command line; the prefix must keep the node's process id (exec) so that stopping it works."""
    model = model if model is not None else load_model(spec.robot, spec.dt)
    n_act, nq = len(model.hyd.specs), model.n_mech
    needs_ff = controller_class(spec.controller).needs_feedforward
    work = Path(log_dir) if log_dir else Path(tempfile.mkdtemp(prefix="hydro-dds-"))
    work.mkdir(parents=True, exist_ok=True)
    ideal = not spec.sensors or spec.sensors == "ideal"
    truth = () if ideal else (
        ("truth_states", "ground_truth/hydraulics/state", lambda m: by_step(HYDRAULICS.read(m, n_act))),
        ("truth_joints", "ground_truth/joint_states", lambda m: (
            int(round((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9) / spec.dt)),
            (np.array(m.position, dtype=float), np.array(m.velocity, dtype=float))), JointState))
    got = record_lockstep(scenario_nodes(spec, work, needs_ff, step_timeout), spec.steps, work, n_act, nq,
                          spec.dt, timeout, hosts, extra=truth)
    states, joints, commands, refs = got["states"], got["joints"], got["commands"], got["refs"]
    steps = range(spec.steps)
    log = RunLog()
    for k in steps:
        t, rows = states[k]
        q, qd = joints[k]
        ref = refs[k]
        length_ref, _ = model.actuator_lengths(ref[0], ref[1])
        log.t.append(t), log.q.append(q), log.qd.append(qd), log.q_ref.append(ref[0].copy())
        log.length.append(rows["length"]), log.length_ref.append(length_ref), log.volts.append(commands[k])
        log.p_a.append(rows["p_a"]), log.p_b.append(rows["p_b"])
        if ideal:
            log.q_true.append(q), log.qd_true.append(qd), log.length_true.append(rows["length"])
        else:
            tq, tqd = got["truth_joints"][k]
            log.q_true.append(tq), log.qd_true.append(tqd)
            log.length_true.append(HYDRAULICS.rows_by_name(got["truth_states"][k])["length"])
    return log.arrays()


run_dds.name = "dds"


def by_step(read) -> tuple[int, np.ndarray]:
    """(step, values) of a stamped layout's read ((step, time), values)."""
    (step, _), values = read
    return step, values


def record_lockstep(nodes: list[dict], steps: int, work: Path, n_act: int, nq: int, dt: float, timeout: float,
                    hosts: dict[str, list[str]] | None = None, extra=()) -> dict:
    """Start ``nodes`` (the plant first, with ``max_steps``) as processes in a private domain and
    record the lockstep loop by step until the plant exits: ``states`` {k: (t, rows)}, ``joints``
    {k: (q, q̇)}, ``commands`` {k: volts}, ``refs`` {k: rows}, each complete for every step (else a
    TransportError naming what is missing), plus one dict per ``extra`` stream
    (name, topic, read(msg) → (step, value)[, message type]), transient-local like the computed streams. The node
    processes are always stopped; SIGTERM stops them too."""
    domain = private_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    got = {"states": {}, "joints": {}, "commands": {}, "refs": {}, **{name: {} for name, *_ in extra}}
    volatile = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    history = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node("hydro_experiment_recorder", context=context, start_parameter_services=False)
    executor = make_executor(context)
    executor.add_node(node)

    def on_state(msg):
        (step, t), values = HYDRAULICS.read(msg, n_act)
        got["states"][step] = (t, HYDRAULICS.rows_by_name(values))

    def on_joints(msg):
        step = int(round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9) / dt))
        qd = np.array(msg.velocity, dtype=float)
        got["joints"][step] = (np.array(msg.position, dtype=float), qd if qd.size else np.full(nq, np.nan))

    def keep(name, read):
        def on_message(msg):
            step, value = read(msg)
            got[name][step] = value
        return on_message

    node.create_subscription(Float64MultiArray, "hydraulics/state", on_state, volatile)
    node.create_subscription(JointState, "joint_states", on_joints, volatile)
    streams = [("commands", "valve_command", lambda m: by_step(VALVE_COMMAND.read(m, n_act))),
               ("refs", "reference", lambda m: by_step(REFERENCE.read(m, nq))), *extra]
    for name, topic, read, *kind in streams:           # (…, message type) when not Float64MultiArray
        node.create_subscription(kind[0] if kind else Float64MultiArray, topic, keep(name, read), history)
    procs: list[Process] = []
    terminate_cleanly()

    def spin_until(predicate, seconds):
        end = time.monotonic() + seconds
        while not predicate() and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        return predicate()

    def logs():
        return "\n".join(f"[{p.name}] {line}" for p in procs for line in p.lines[-10:])

    required = ("states", "joints", "commands", "refs")
    try:
        for i, desc in enumerate(nodes):
            params = work / f"{desc['name']}.params.yaml"
            params.write_text(yaml.safe_dump({"/**": {"ros__parameters": desc["parameters"]}}))
            cmd = [*(hosts or {}).get(desc["name"], []), *node_command(desc, None, params)]
            procs.append(Process(desc["name"], cmd, env, work / f"{desc['name']}.log", echo=False))
            if i == 0 and not spin_until(lambda: 0 in got["states"] and 0 in got["joints"], 120.0):
                raise TransportError(f"the plant did not publish its first state within 120 s:\n{logs()}")
        plant = procs[0].proc
        if not spin_until(lambda: plant.poll() is not None, timeout):
            raise TransportError(f"the run did not finish within {timeout:g} s "
                                 f"({len(got['commands'])} of {steps} commands):\n{logs()}")
        if plant.returncode != 0:
            raise TransportError(f"the plant exited with code {plant.returncode}:\n{logs()}")
        complete = lambda: all(k in got[name] for name in required for k in range(steps))  # noqa: E731
        if not spin_until(complete, 10.0):
            missing = {name: [k for k in range(steps) if k not in got[name]][:5] for name in required}
            raise TransportError(f"samples missing (first five per stream): {missing}\n{logs()}")
        if any("stepping with neutral valves" in line for line in procs[0].lines):
            raise TransportError(f"the plant stepped without a command (lockstep timeout):\n{logs()}")
    finally:
        for proc in reversed(procs):
            proc.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return got
