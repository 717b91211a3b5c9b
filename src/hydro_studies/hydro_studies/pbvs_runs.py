"""The PBVS runs of seed 003 (§5) in one process, no rclpy: the simulated eye-in-hand camera
(hydro_sim.camera) renders a frame every N plant steps from the arm's true pose, the ArUco
estimator (hydro_vision.marker) finds the target, the believed camera pose (with the seed's
calibration errors when asked) puts it in the base frame (eq. 7), and the planner — seed 003's
B-spline pipeline or the eq.-48 baseline (hydro_vision.pbvs) — turns it into the reference.

* :func:`run_planner` — the seed's comparison (§5.3, "simulation excluding the backstepping
  controller"): the joints follow the plan exactly, q_true = q_d − joint offsets (the joint
  sensors' zero errors: the plan is in the believed joint coordinates).
* :func:`run_closed_loop` — the full loop: camera → PBVS → backstepping controller → plant, in
  the order the lockstep process graph runs it (docs/topics.md "Camera and PBVS"): at a frame step
  k = iN the reference of step k is taken first (from the frames up to i − 1), then frame i is
  rendered from state k and given to the planner, so the DDS transport gives the same log.

Both return a dict of arrays over the control steps (row k: step k).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from hydro_control.backstepping import BacksteppingController
from hydro_control.base import Measurement
from hydro_control.registry import load_gains
from hydro_dynamics.eye_in_hand import EyeInHand, load_vision_config
from hydro_dynamics.robot import load_robot
from hydro_dynamics.target_motion import make_target
from hydro_sim.camera import RgbdCamera
from hydro_sim.model import load_model
from hydro_sim.plant import load_plant
from hydro_vision.ik import Arm5
from hydro_vision.marker import MarkerEstimator, base_T_target
from hydro_vision.pbvs import BaselinePlanner, PbvsPlanner

PLANNERS = {"bspline": PbvsPlanner, "baseline": BaselinePlanner}


@dataclass
class Vision:
    """The camera, the estimator and the believed camera pose of one run."""
    config: object
    robot: object
    camera: object          # hydro_sim.camera.RgbdCamera (the truth)
    believed: EyeInHand     # the estimator's camera pose (calibration errors if asked)
    estimator: MarkerEstimator
    target: object          # hydro_dynamics.target_motion.TargetMotion
    offsets: np.ndarray     # joint offsets of the believed model (rad), zeros without errors

    @classmethod
    def build(cls, config="pbvs_arm5", motion=None, calibration_error=False, overrides=None):
        cfg = load_vision_config(config, overrides)
        robot = load_robot(cfg.robot)
        true_eye = EyeInHand.from_config(cfg, robot)
        believed = EyeInHand.from_config(cfg, robot, calibration_error=calibration_error)
        return cls(cfg, robot, RgbdCamera(true_eye, cfg.marker, cfg.camera), believed,
                   MarkerEstimator(true_eye.K, cfg.marker), make_target(cfg.target, motion),
                   believed.joint_offsets.copy())

    def frame_period(self, dt: float) -> int:
        n = self.config.camera.rate * dt
        steps = int(round(1.0 / n))
        if abs(steps * n - 1.0) > 1e-9:
            raise ValueError(f"the camera rate {self.config.camera.rate:g} Hz must divide the control rate {1 / dt:g} Hz")
        return steps

    def observe(self, q_true, t: float, index: int):
        """(estimated target position in the base frame or None, true target position, detection).
        The believed camera pose is the nominal model at the joint sensors' reading q_true + e (e
        the joint offsets): ``believed.base_T_camera(q_true)`` adds e itself."""
        truth = self.target.position(t)
        frame = self.camera.render(q_true, truth, index)
        if frame is None:                                   # a dropped frame
            return None, truth, None
        found = self.estimator.detect(frame.rgb, frame.depth)
        if not found.found or found.position is None:
            return None, truth, found
        return base_T_target(self.believed.base_T_camera(q_true), found.position)[:3, 3].copy(), truth, found


def start_pose(vision: Vision, t0: float = 0.0, away=(0.12, -0.12, 0.10)) -> np.ndarray:
    """A start pose that sees the target: the gripper pointing down at ``away`` (m) from the goal
    above the target's position at t0 (the well-constrained IK, hydro_vision.ik)."""
    arm = Arm5.from_robot(vision.robot)
    goal = vision.target.position(t0) + np.asarray(vision.config.planner["goal_offset"], dtype=float)
    q = np.zeros(vision.robot.nq)
    result = arm.solve(goal + np.asarray(away), direction=np.array([0.0, 0.0, -1.0]), q_ref=q[:4])
    q[:4] = result.q
    return q


def _goal(vision: Vision, truth) -> np.ndarray:
    return truth + np.asarray(vision.config.planner["goal_offset"], dtype=float)


def run_planner(planner: str = "bspline", motion: str = "wc1", duration: float = 20.0, dt: float = 1e-3,
                calibration_error: bool = True, config="pbvs_arm5", overrides=None) -> dict:
    """The seed's planner comparison (§5.3): the joints follow the plan exactly."""
    vision = Vision.build(config, motion, calibration_error, overrides)
    n_frame = vision.frame_period(dt)
    q0 = start_pose(vision)
    plan = PLANNERS[planner].from_config(vision.config.model_dump(), q0 + vision.offsets, 0.0, robot=vision.robot)
    steps = int(round(duration / dt))
    rate = 1.0 / dt
    log = {k: [] for k in ("t", "q_d", "q", "gripper", "goal", "target", "estimate", "status", "believed")}
    q_true = q0.copy()
    wall = time.perf_counter()
    for k in range(steps + 1):
        t = k / rate                  # as the nodes stamp it: step / rate (k·dt differs in the last bit)
        ref = plan.reference(t)
        q_true = ref[0] - vision.offsets
        truth = vision.target.position(t)
        estimate = None
        if k % n_frame == 0:
            estimate, truth, _ = vision.observe(q_true, t, k // n_frame)
            step = plan.update_target(t, estimate)
            log["status"].append((t, step.status))
        log["t"].append(t), log["q_d"].append(ref), log["q"].append(q_true)
        log["gripper"].append(vision.robot.ee_pose(q_true)[:3, 3].copy())
        log["goal"].append(_goal(vision, truth)), log["target"].append(truth)
        log["estimate"].append(np.full(3, np.nan) if estimate is None else estimate)
        # the servo error the planner sees: its own gripper (nominal FK of the joint readings)
        # against the goal it believes (from the estimates) — free of the calibration bias
        log["believed"].append(np.nan if plan.goal is None else float(np.linalg.norm(plan.gripper(ref[0]) - plan.goal)))
    out = {k: np.asarray(v) for k, v in log.items() if k != "status"}
    out["distance"] = np.linalg.norm(out["gripper"] - out["goal"], axis=1)
    out["wall_time"] = time.perf_counter() - wall
    out["lost_frames"] = sum(1 for _, s in log["status"] if s != "tracking")
    return out


def run_closed_loop(motion: str = "static", duration: float = 8.0, dt: float = 1e-3, planner: str = "bspline",
                    config="pbvs_arm5", overrides=None, gains=None, q_start=None) -> dict:
    """camera → PBVS → backstepping controller → pbvs_arm5 plant, in process (module docstring)."""

    vision = Vision.build(config, motion, False, overrides)
    n_frame = vision.frame_period(dt)
    q0 = start_pose(vision) if q_start is None else np.asarray(q_start, dtype=float)
    plant = load_plant(vision.config.robot, dt=dt, initial=list(q0))
    model = load_model(vision.config.robot, dt=dt)          # the nominal model: no state, no integrator
    controller = BacksteppingController(model, gains or load_gains("backstepping", robot=vision.config.robot), dt)
    q_first = plant.outputs().q.copy()
    plan = PLANNERS[planner].from_config(vision.config.model_dump(), q_first, 0.0, robot=vision.robot)
    steps = int(round(duration / dt))
    rate = 1.0 / dt
    log = {k: [] for k in ("t", "q", "q_d", "volts", "gripper", "goal", "target", "estimate", "p_a", "p_b")}
    volts = np.zeros(len(plant.hyd.specs))
    wall = time.perf_counter()
    render_time = 0.0
    for k in range(steps):
        t = k / rate                  # as the nodes stamp it: step / rate (k·dt differs in the last bit)
        m = Measurement.from_plant(plant)
        ref = plan.reference(t)
        truth = vision.target.position(t)
        estimate = None
        if k % n_frame == 0:            # after the reference of this step (lockstep order)
            tic = time.perf_counter()
            estimate, truth, _ = vision.observe(m.q, t, k // n_frame)
            render_time += time.perf_counter() - tic
            plan.update_target(t, estimate)
        volts = controller.update(m, ref, None)
        log["t"].append(t), log["q"].append(m.q), log["q_d"].append(ref), log["volts"].append(volts.copy())
        log["gripper"].append(vision.robot.ee_pose(m.q)[:3, 3].copy())
        log["goal"].append(_goal(vision, truth)), log["target"].append(truth)
        log["estimate"].append(np.full(3, np.nan) if estimate is None else estimate)
        log["p_a"].append(m.p_a), log["p_b"].append(m.p_b)
        plant.step(volts)
    out = {k: np.asarray(v) for k, v in log.items()}
    out["distance"] = np.linalg.norm(out["gripper"] - out["goal"], axis=1)
    out["wall_time"] = time.perf_counter() - wall
    out["vision_time"] = render_time
    return out


def jerk_by_differences(q, dt: float) -> np.ndarray:
    """Third differences of a sampled signal (the seed's 'angular jerk approximately obtained by
    difference'), aligned to the signal's samples (padded with NaN at the ends)."""
    q = np.asarray(q, dtype=float)
    j = np.full_like(q, np.nan)
    j[2:-1] = (q[3:] - 3 * q[2:-1] + 3 * q[1:-2] - q[:-3]) / dt**3
    return j
