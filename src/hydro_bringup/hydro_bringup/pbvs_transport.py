"""The PBVS closed loop as node processes in lockstep (``hydro experiment pbvs-closed-loop --transport
dds``): plant, camera, PBVS and backstepping controller (docs/topics.md "Camera and PBVS"), in a
private ROS_DOMAIN_ID, recorded by this process into the log of
:func:`hydro_studies.pbvs_runs.run_closed_loop`, which it equals sample by sample.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from hydro_common.layout import HYDRAULICS, REFERENCE, VALVE_COMMAND, VISION_TARGET

from .launcher import Process, node_command, terminate_cleanly
from .transport import TransportError, private_domain


def pbvs_nodes(robot: str, config: str, motion: str, planner: str, initial, steps: int, rate: float,
               timeout: float) -> list[dict]:
    plant = {"robot": robot, "rate": rate, "mode": "lockstep", "max_steps": int(steps),
             "lockstep_timeout": float(timeout), "initial_positions": [float(x) for x in initial]}
    return [{"name": "plant", "package": "hydro_sim", "executable": "plant_node", "parameters": plant},
            {"name": "camera", "package": "hydro_sim", "executable": "camera_node",
             "parameters": {"config": config, "motion": motion, "rate": rate}},
            {"name": "pbvs", "package": "hydro_vision", "executable": "pbvs_node",
             "parameters": {"config": config, "planner": planner, "rate": rate, "mode": "lockstep"}},
            {"name": "controller", "package": "hydro_control", "executable": "controller_node",
             "parameters": {"robot": robot, "controller": "backstepping", "rate": rate, "mode": "lockstep"}}]


def run_pbvs_dds(motion: str = "static", duration: float = 8.0, dt: float = 1e-3, planner: str = "bspline",
                 config: str = "pbvs_arm5", log_dir=None, timeout: float = 600.0, step_timeout: float = 60.0,
                 overrides: dict | None = None) -> dict:
    """The four processes for ``duration`` s; returns the arrays of run_closed_loop's log (the
    gripper and goal from the same models)."""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from hydro_common.node import make_executor
    from hydro_studies.pbvs_runs import Vision, start_pose

    work = Path(log_dir) if log_dir else Path(tempfile.mkdtemp(prefix="hydro-pbvs-"))
    work.mkdir(parents=True, exist_ok=True)
    if overrides:          # a variant of the vision config, written where the nodes can read it
        from hydro_dynamics.eye_in_hand import load_vision_config
        variant = load_vision_config(config, overrides).model_dump()
        config = str(work / "vision.yaml")
        Path(config).write_text(yaml.safe_dump(variant, sort_keys=False))
    vision = Vision.build(config, motion)
    q0 = start_pose(vision)
    steps = int(round(duration / dt))
    n_act = len(vision.robot.joint_names)
    domain = private_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    states, joints, commands, refs, estimates = {}, {}, {}, {}, {}
    volatile = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    history = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node("hydro_pbvs_recorder", context=context, start_parameter_services=False)
    executor = make_executor(context)
    executor.add_node(node)

    def on_state(msg):
        (step, t), values = HYDRAULICS.read(msg, n_act)
        states[step] = (t, HYDRAULICS.rows_by_name(values))

    def on_joints(msg):
        step = int(round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9) / dt))
        joints[step] = np.array(msg.position, dtype=float)

    def on_command(msg):
        (step, _), volts = VALVE_COMMAND.read(msg, n_act)
        commands[step] = volts

    def on_reference(msg):
        (step, _), rows = REFERENCE.read(msg, n_act)
        refs[step] = rows

    def on_estimate(msg):
        (step, _), p = VISION_TARGET.read(msg)
        estimates[step] = p

    node.create_subscription(Float64MultiArray, "hydraulics/state", on_state, volatile)
    node.create_subscription(JointState, "joint_states", on_joints, volatile)
    node.create_subscription(Float64MultiArray, "valve_command", on_command, history)
    node.create_subscription(Float64MultiArray, "reference", on_reference, history)
    node.create_subscription(Float64MultiArray, "vision/target", on_estimate, history)
    procs: list[Process] = []
    terminate_cleanly()

    def spin_until(predicate, seconds):
        end = time.monotonic() + seconds
        while not predicate() and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        return predicate()

    def logs():
        return "\n".join(f"[{p.name}] {line}" for p in procs for line in p.lines[-10:])

    try:
        for i, desc in enumerate(pbvs_nodes(vision.config.robot, config, motion, planner, q0, steps, 1.0 / dt,
                                            step_timeout)):
            params = work / f"{desc['name']}.params.yaml"
            params.write_text(yaml.safe_dump({"/**": {"ros__parameters": desc["parameters"]}}))
            procs.append(Process(desc["name"], node_command(desc, None, params), env, work / f"{desc['name']}.log",
                                 echo=False))
            if i == 0 and not spin_until(lambda: 0 in states and 0 in joints, 120.0):
                raise TransportError(f"the plant did not publish its first state within 120 s:\n{logs()}")
        plant = procs[0].proc
        if not spin_until(lambda: plant.poll() is not None, timeout):
            raise TransportError(f"the run did not finish within {timeout:g} s ({len(commands)} of {steps} "
                                 f"commands):\n{logs()}")
        if plant.returncode != 0:
            raise TransportError(f"the plant exited with code {plant.returncode}:\n{logs()}")
        complete = lambda: all(k in states and k in joints and k in commands and k in refs for k in range(steps))  # noqa: E731
        if not spin_until(complete, 10.0):
            missing = {name: [k for k in range(steps) if k not in buf][:5]
                       for name, buf in (("hydraulics/state", states), ("joint_states", joints),
                                         ("valve_command", commands), ("reference", refs))}
            raise TransportError(f"samples missing (first five per topic): {missing}\n{logs()}")
        if any("stepping with neutral valves" in line for line in procs[0].lines):
            raise TransportError(f"the plant stepped without a command (lockstep timeout):\n{logs()}")
    finally:
        for proc in reversed(procs):
            proc.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    out = {k: [] for k in ("t", "q", "q_d", "volts", "gripper", "goal", "target", "estimate", "p_a", "p_b")}
    offset = np.asarray(vision.config.planner["goal_offset"], dtype=float)
    n_frame = vision.frame_period(dt)
    for k in range(steps):
        _, rows = states[k]
        truth = vision.target.position(k / (1.0 / dt))
        out["t"].append(k / (1.0 / dt)), out["q"].append(joints[k]), out["q_d"].append(refs[k]), out["volts"].append(commands[k])
        out["gripper"].append(vision.robot.ee_pose(joints[k])[:3, 3].copy())
        out["goal"].append(truth + offset), out["target"].append(truth)
        est = estimates.get(k) if k % n_frame == 0 else None
        out["estimate"].append(np.full(3, np.nan) if est is None else est)
        out["p_a"].append(rows["p_a"]), out["p_b"].append(rows["p_b"])
    log = {k: np.asarray(v) for k, v in out.items()}
    log["distance"] = np.linalg.norm(log["gripper"] - log["goal"], axis=1)
    return log
