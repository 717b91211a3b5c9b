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


def image_array(msg, encoding: str, dtype, channels: int, size=None) -> np.ndarray:
    """The pixels of a sensor_msgs/Image (any object with its fields) as an (H, W[, C]) array, checked
    against the expected encoding and ``size`` (width, height: the camera_info's; None: any);
    ValueError with the reason otherwise."""
    if msg.encoding != encoding:
        raise ValueError(f"encoding {msg.encoding!r}, expected {encoding!r}")
    if size is not None and (msg.width, msg.height) != tuple(size):
        raise ValueError(f"{msg.width}×{msg.height} {encoding}, the camera's images are {size[0]}×{size[1]} (camera_info)")
    itemsize = np.dtype(dtype).itemsize
    if msg.step != msg.width * channels * itemsize or len(msg.data) != msg.height * msg.step:
        raise ValueError(f"{msg.width}×{msg.height} {encoding}: step {msg.step} and {len(msg.data)} bytes do not fit")
    arr = np.frombuffer(msg.data, dtype=np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<"))
    return arr.reshape((msg.height, msg.width, channels) if channels > 1 else (msg.height, msg.width))


class FrameParts:
    """A frame's colour and depth image arrive as two messages (and the camera's note when it dropped
    the frame as a third): ``add(step, kind, value)`` (kind ``rgb``, ``depth``, ``dropped`` or
    ``bad``) returns (step, rgb, depth, reason) once the frame of ``step`` is whole — rgb and depth
    None and the reason for a dropped or rejected one — and None before; a frame is given once, parts
    of older frames are forgotten. :meth:`take` reads the message of one of :data:`TOPICS` (any object
    with the ROS message's fields) and adds it.

    Every image is checked against the camera (``size``: camera_info's width × height, :meth:`expect`;
    the encoding; the data length): a bad one completes its frame at once as lost, with the reason,
    so the loop never waits for the rest of a frame that cannot be used. Its stamp must be a frame
    step (every ``every`` steps) at most :data:`AHEAD` frames past the newest joint state seen
    (:attr:`newest`, set by the servo), else the image is refused (ValueError) and nothing changes;
    at most :data:`PENDING` incomplete frames are kept (a newer one than those is refused), so the
    buffer stays bounded whatever is stamped on the images; a part of a frame already given (a copy
    the camera re-sent, a stamp in the past) is ignored (:attr:`old`)."""

    TOPICS = {"camera/image_raw": ("rgb", "rgb8", np.uint8, 3), "camera/depth/image_raw": ("depth", "32FC1", np.float32, 1),
              "camera/frame": ("dropped",)}
    AHEAD, PENDING = 2, 4

    def __init__(self, rate: float, every: int = 1, size=None):
        self.parts: dict[int, dict] = {}
        self.given, self.rate, self.every = -1, float(rate), int(every)
        self.size = None if size is None else (int(size[0]), int(size[1]))
        self.newest = -1                     # the newest joint state's step (-1: none yet)
        self.rejected = self.old = 0

    def expect(self, width: int, height: int) -> None:
        self.size = (int(width), int(height))

    def take(self, topic: str, msg):
        """ValueError with the reason for a message that cannot be placed in a frame."""
        kind, *layout = self.TOPICS[topic]
        if kind == "dropped":                    # the camera's note, after the images: [index, sent]
            (step, _), (_, sent) = CAMERA_FRAME.read(msg, 2)
            return None if sent else self.add(step, kind, f"frame of step {step} dropped by the camera")
        try:
            step = self._frame_step(msg.header.stamp)
        except ValueError:
            self.rejected += 1
            raise
        if step <= self.given:
            self.old += 1
            return None
        try:
            return self.add(step, kind, image_array(msg, *layout, size=self.size))
        except ValueError as exc:
            self.rejected += 1
            return self.add(step, "bad", f"{topic} of step {step} rejected: {exc}")

    def _frame_step(self, stamp) -> int:
        step, _ = stamp_step(stamp, self.rate)
        if step % self.every:
            raise ValueError(f"stamp of step {step} is not a frame step (one every {self.every} steps)")
        if self.newest >= 0 and step > self.newest + self.AHEAD * self.every:
            raise ValueError(f"stamp of step {step} is {step - self.newest} steps ahead of the newest joint state "
                             f"(step {self.newest}; at most {self.AHEAD} frames ahead)")
        return step

    def add(self, step: int, kind: str, value):
        if step <= self.given:
            return None
        if step not in self.parts and len(self.parts) >= self.PENDING and step > max(self.parts):
            self.rejected += 1
            raise ValueError(f"frame of step {step}: {self.PENDING} older frames are still incomplete "
                             f"(steps {sorted(self.parts)})")
        got = self.parts.setdefault(step, {})
        got.setdefault(kind, value)              # a second copy of a part: the first stays
        if kind in ("rgb", "depth") and not ("rgb" in got and "depth" in got):
            if len(self.parts) > self.PENDING:   # an older frame came after newer ones: drop the newest
                del self.parts[max(self.parts)]
            return None
        self.given = step
        self.parts = {k: v for k, v in self.parts.items() if k > step}
        reason = got.get("bad") or got.get("dropped")
        return (step, None, None, reason) if reason else (step, got["rgb"], got["depth"], None)


class VisualServo:
    """``begin(step, q)`` starts the plan at rest at q; ``frame(step, rgb, depth, q)`` (or with
    ``rgb=None`` and a ``lost`` reason: a dropped or missing frame) updates it and returns the target
    position or None (marker lost, with :attr:`last_reason`); ``reference(step)`` is the plan's rows
    q_d … q⃛_d at step / rate; :meth:`on_step` is the node's step (the reference of the next one,
    after the newest frame). :attr:`parts` gathers the frames (:class:`FrameParts`, sized by the
    config's camera until :meth:`camera_info` says otherwise). Counts frames, lost markers, rejected
    images and the time spent per frame."""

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
        self.parts = FrameParts(self.rate, self.every, (config.camera.width, config.camera.height))

    def set_intrinsics(self, K) -> bool:
        """Use the camera's K (camera_info) when it differs from the config's; ValueError if it is bad."""
        K = np.asarray(K, dtype=float).reshape(3, 3)
        if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ValueError(f"K = {K.tolist()} is not a camera matrix")
        if np.allclose(K, self.estimator.K):
            return False
        self.estimator = MarkerEstimator(K, self.config.marker)
        return True

    def camera_info(self, msg) -> str | None:
        """A camera_info message (its width, height and K): the images are checked against its size
        from now on and its K replaces the believed one; returns what changed (a line to log) or
        None; ValueError if it is bad (nothing changes then)."""
        size = (int(msg.width), int(msg.height))
        if min(size) <= 0:
            raise ValueError(f"image size {size[0]}×{size[1]}")
        changed = self.set_intrinsics(msg.k)
        news = [f"K = {np.reshape(msg.k, (3, 3)).tolist()}"] if changed else []
        if size != self.parts.size:
            news.append(f"images {size[0]}×{size[1]}")
        self.parts.expect(*size)
        return f"camera_info: {', '.join(news)}" if news else None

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
        self.parts.newest = max(self.parts.newest, step)
        if step % self.every == 0:
            self.frame_q = {k: v for k, v in self.frame_q.items() if k > step - 4 * self.every} | {step: q}
        return reading

    def on_step(self, step: int, frame, due: bool):
        """(reference of step + 1, (frame step, position or None) if a frame was used, else None):
        ``frame`` = (frame step, rgb, depth[, reason]) is used if newer than the last one (rgb None:
        lost, for the reason); ``due``: the frame of this step was needed and given up (never came) —
        a lost marker."""
        if frame is None and due:
            frame = (step, None, None, f"no frame of step {step} came")
        used = None
        if frame is not None and frame[0] > self.frame_step:
            (f, rgb, depth, *why), q = frame, self.frame_q.get(frame[0])
            self.frame_step = f
            lost = None if rgb is not None and q is not None else (
                (why[0] if why and why[0] else f"frame of step {f} dropped or lost") if rgb is None
                else f"no joint state of frame step {f}")
            used = (f, self.frame(f, rgb if q is not None else None, depth, q, lost=lost))
        return self.reference(step + 1), used

    def reference(self, step: int) -> np.ndarray:
        return self.plan.reference(step / self.rate)

    def stats(self) -> dict:
        return {"frames": self.frames, "marker lost": self.lost, "images rejected": self.parts.rejected,
                "frame ms (mean)": f"{1e3 * self.frame_time / max(self.frames, 1):.3f}"}
