"""The PBVS closed loop as node processes in lockstep (``hydro experiment pbvs-closed-loop --transport
dds``): plant, camera, PBVS and backstepping controller (docs/topics.md "Camera and PBVS"), in a
private ROS_DOMAIN_ID, recorded by this process into the log of
:func:`hydro_studies.pbvs_runs.run_closed_loop`, which it equals sample by sample.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import yaml

from hydro_common.layout import VISION_TARGET
from hydro_dynamics.eye_in_hand import load_vision_config
from hydro_studies.pbvs_runs import Vision, start_pose

from .transport import by_step, record_lockstep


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
    work = Path(log_dir) if log_dir else Path(tempfile.mkdtemp(prefix="hydro-pbvs-"))
    work.mkdir(parents=True, exist_ok=True)
    if overrides:          # a variant of the vision config, written where the nodes can read it
        variant = load_vision_config(config, overrides).model_dump()
        config = str(work / "vision.yaml")
        Path(config).write_text(yaml.safe_dump(variant, sort_keys=False))
    vision = Vision.build(config, motion)
    q0 = start_pose(vision)
    steps = int(round(duration / dt))
    n = len(vision.robot.joint_names)
    nodes = pbvs_nodes(vision.config.robot, config, motion, planner, q0, steps, 1.0 / dt, step_timeout)
    got = record_lockstep(nodes, steps, work, n, n, dt, timeout,
                          extra=[("estimates", "vision/target", lambda m: by_step(VISION_TARGET.read(m)))])
    states, joints, commands, refs, estimates = (got[k] for k in ("states", "joints", "commands", "refs", "estimates"))
    out = {k: [] for k in ("t", "q", "q_d", "volts", "gripper", "goal", "target", "estimate", "p_a", "p_b")}
    offset = np.asarray(vision.config.planner["goal_offset"], dtype=float)
    n_frame = vision.frame_period(dt)
    for k in range(steps):
        _, rows = states[k]
        truth = vision.target.position(k / (1.0 / dt))
        q = joints[k][0]
        out["t"].append(k / (1.0 / dt)), out["q"].append(q), out["q_d"].append(refs[k]), out["volts"].append(commands[k])
        out["gripper"].append(vision.robot.ee_pose(q)[:3, 3].copy())
        out["goal"].append(truth + offset), out["target"].append(truth)
        est = estimates.get(k) if k % n_frame == 0 else None
        out["estimate"].append(np.full(3, np.nan) if est is None else est)
        out["p_a"].append(rows["p_a"]), out["p_b"].append(rows["p_b"])
    log = {k: np.asarray(v) for k, v in out.items()}
    log["distance"] = np.linalg.norm(log["gripper"] - log["goal"], axis=1)
    return log
