"""Seed 003's visual servoing per step, as pbvs_node runs it (no rclpy): a frame — the colour and
depth image of one stamp and the joint state of that stamp — gives the target position (ArUco
centre, depth + pixel ray, eq. 5–7, seen from the believed camera pose base_T_camera(q), eq. 4),
which updates the planner (``bspline``: seed 003's pipeline, or ``baseline``, eq. 48); the reference
of any step is the plan's at t = step / rate."""
from __future__ import annotations

import time

import numpy as np

from hydro_common.layout import CAMERA_FRAME
from hydro_common.steps import stamp_step
from hydro_dynamics.eye_in_hand import EyeInHand, steps_per_frame
from hydro_dynamics.robot import load_robot

from .marker import MarkerEstimator, base_T_target
from .pbvs import BaselinePlanner, PbvsPlanner

PLANNERS = {"bspline": PbvsPlanner, "baseline": BaselinePlanner}


def image_array(msg, encoding: str, dtype, channels: int) -> np.ndarray:
    """The pixels of a sensor_msgs/Image (any object with its fields) as an (H, W[, C]) array, checked
    against the expected encoding; ValueError with the reason otherwise."""
    if msg.encoding != encoding:
        raise ValueError(f"encoding {msg.encoding!r}, expected {encoding!r}")
    itemsize = np.dtype(dtype).itemsize
    if msg.step != msg.width * channels * itemsize or len(msg.data) != msg.height * msg.step:
        raise ValueError(f"{msg.width}×{msg.height} {encoding}: step {msg.step} and {len(msg.data)} bytes do not fit")
    arr = np.frombuffer(msg.data, dtype=np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<"))
    return arr.reshape((msg.height, msg.width, channels) if channels > 1 else (msg.height, msg.width))


class FrameParts:
    """A frame's colour and depth image arrive as two messages (and the camera's note when it dropped
    the frame as a third): ``add(step, kind, value)`` (kind ``rgb``, ``depth`` or ``dropped``) returns
    (step, rgb, depth) once the frame of ``step`` is whole — rgb and depth None for a dropped one —
    and None before; a frame is given once, parts of older frames are forgotten. :meth:`take` reads
    the message of one of :data:`TOPICS` (any object with the ROS message's fields) and adds it."""

    TOPICS = {"camera/image_raw": ("rgb", "rgb8", np.uint8, 3), "camera/depth/image_raw": ("depth", "32FC1", np.float32, 1),
              "camera/frame": ("dropped",)}

    def __init__(self, rate: float):
        self.parts: dict[int, dict] = {}
        self.given, self.rate = -1, float(rate)

    def take(self, topic: str, msg):
        """ValueError with the reason for a message that cannot be read."""
        kind, *layout = self.TOPICS[topic]
        if kind == "dropped":                    # the camera's note, after the images: [index, sent]
            (step, _), (_, sent) = CAMERA_FRAME.read(msg, 2)
            return None if sent else self.add(step, kind, None)
        step, _ = stamp_step(msg.header.stamp, self.rate)
        return self.add(step, kind, image_array(msg, *layout))

    def add(self, step: int, kind: str, value):
        if step <= self.given:
            return None
        got = self.parts.setdefault(step, {})
        got[kind] = value
        if kind != "dropped" and not ("rgb" in got and "depth" in got):
            return None
        self.given = step
        self.parts = {k: v for k, v in self.parts.items() if k > step}
        return step, got.get("rgb"), got.get("depth")


class VisualServo:
    """``begin(step, q)`` starts the plan at rest at q; ``frame(step, rgb, depth, q)`` (or with
    ``rgb=None`` and a ``lost`` reason: a dropped or missing frame) updates it and returns the target
    position or None (marker lost, with :attr:`last_reason`); ``reference(step)`` is the plan's rows
    q_d … q⃛_d at step / rate; :meth:`on_step` is the node's step (the reference of the next one,
    after the newest frame). Counts frames, lost markers and the time spent per frame."""

    def __init__(self, config, planner: str, rate: float):
        self.config, self.kind, self.rate = config, planner, float(rate)
        self.every = steps_per_frame(config.camera, self.rate)
        self.frame_step, self.frame_q = -1, {}      # the newest frame used; q at the frame steps
        self.robot = load_robot(config.robot)
        self.eye = EyeInHand(config.camera, self.robot)        # the nominal model: what the node believes
        self.estimator = MarkerEstimator(self.eye.K, config.marker)
        self.plan = None
        self.frames = self.lost = 0
        self.frame_time = 0.0
        self.last_reason = None

    def set_intrinsics(self, K) -> bool:
        """Use the camera's K (camera_info) when it differs from the config's; ValueError if it is bad."""
        K = np.asarray(K, dtype=float).reshape(3, 3)
        if np.allclose(K, self.estimator.K):
            return False
        self.estimator = MarkerEstimator(K, self.config.marker)
        return True

    def begin(self, step: int, q) -> np.ndarray:
        self.plan = PLANNERS[self.kind].from_config(self.config.model_dump(), np.asarray(q, float), step / self.rate,
                                                    robot=self.robot)
        return self.reference(step)

    def frame(self, step: int, rgb, depth, q, lost: str | None = None):
        tic = time.perf_counter()
        position, self.last_reason = None, lost
        if rgb is not None:
            found = self.estimator.detect(rgb, depth)
            if found.found and found.position is not None:
                position = base_T_target(self.eye.base_T_camera(q), found.position)[:3, 3].copy()
            else:
                self.last_reason = found.reason
        self.plan.update_target(step / self.rate, position)
        self.frames += 1
        self.lost += position is None
        self.frame_time += time.perf_counter() - tic
        return position

    def keep_q(self, reading):
        """Keep the joint state (step, t, q) of a frame step — the believed camera pose of that frame
        (eq. 4) — and return it."""
        step, _, q = reading
        if step % self.every == 0:
            self.frame_q = {k: v for k, v in self.frame_q.items() if k > step - 4 * self.every} | {step: q}
        return reading

    def on_step(self, step: int, frame, due: bool):
        """(reference of step + 1, (frame step, position or None) if a frame was used, else None):
        ``frame`` = (frame step, rgb, depth) is used if newer than the last one; ``due``: the frame
        of this step was needed and given up (never came) — a lost marker."""
        if frame is None and due:
            frame = (step, None, None)
        used = None
        if frame is not None and frame[0] > self.frame_step:
            (f, rgb, depth), q = frame, self.frame_q.get(frame[0])
            self.frame_step = f
            lost = None if rgb is not None and q is not None else f"frame of step {f} dropped or lost"
            used = (f, self.frame(f, rgb if q is not None else None, depth, q, lost=lost))
        return self.reference(step + 1), used

    def reference(self, step: int) -> np.ndarray:
        return self.plan.reference(step / self.rate)

    def stats(self) -> dict:
        return {"frames": self.frames, "marker lost": self.lost,
                "frame ms (mean)": f"{1e3 * self.frame_time / max(self.frames, 1):.3f}"}
