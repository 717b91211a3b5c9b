"""pbvs_node — seed 003's position-based visual servoing as a node (thin rclpy adapter around
:mod:`hydro_vision.marker` and :mod:`hydro_vision.pbvs`; topic contract: docs/topics.md, "Camera and
PBVS").

Subscribes ``camera/image_raw`` (rgb8), ``camera/depth/image_raw`` (32FC1), ``camera/camera_info``
(its K, when received, replaces the config's) and ``joint_states``; a frame is the colour and depth
image of one stamp and the joint state of that stamp (the camera node renders from it), so the
believed camera pose base_T_camera(q) (eq. 4) is the one of the instant the image was taken. The
target position (ArUco centre, depth + pixel ray, eq. 5–7) goes to the planner (``planner``:
``bspline``, seed 003's pipeline, or ``baseline``, eq. 48) and out on ``vision/target`` (stamped
with the frame's step). Publishes ``reference`` (rows q_d … q⃛_d) and ``desired_joint_states``.

Lockstep: the first joint state (the plant's step 0, re-sent while the plant waits) makes the
planner, starting at rest at that q, and the reference of that step is published; frame i (step iN)
then gives the references of steps iN + 1 … (i + 1)N at once — the plan of t ∈ (iT, (i + 1)T] uses
the frames up to i — so the controller never waits for a render except once per frame. A frame the
camera announces as dropped (``camera/frame``) is a lost marker for the planner, at once and the
same whatever the machine's load; a frame neither seen nor announced ``frame_timeout`` wall seconds
after the plant moved past its step (a camera that died) is one too, with a warning. Realtime: each joint state k is answered with the reference of step
k + 1; frames update the plan when they come.

Parameters (start only): ``config`` (config/vision name or YAML path), ``planner``, ``rate`` (the
plant's steps per second), ``mode`` (lockstep | realtime), ``frame_timeout`` (s).
"""
from __future__ import annotations

import sys
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import CAMERA_FRAME, REFERENCE, VISION_TARGET, LayoutError
from hydro_common.node import (Health, array_message, as_float, declare, one_of, output_qos, run_node, time_stamp,
                               use_dds_profile)
from hydro_dynamics.eye_in_hand import EyeInHand, load_vision_config
from hydro_dynamics.robot import load_robot

from .marker import MarkerEstimator, base_T_target
from .pbvs import BaselinePlanner, PbvsPlanner

PLANNERS = {"bspline": PbvsPlanner, "baseline": BaselinePlanner}


def image_array(msg: Image, encoding: str, dtype, channels: int) -> np.ndarray:
    """The pixels of an Image as an (H, W[, C]) array, checked against the expected encoding."""
    if msg.encoding != encoding:
        raise ValueError(f"encoding {msg.encoding!r}, expected {encoding!r}")
    itemsize = np.dtype(dtype).itemsize
    if msg.step != msg.width * channels * itemsize or len(msg.data) != msg.height * msg.step:
        raise ValueError(f"{msg.width}×{msg.height} {encoding}: step {msg.step} and {len(msg.data)} bytes do not fit")
    arr = np.frombuffer(msg.data, dtype=np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<"))
    return arr.reshape((msg.height, msg.width, channels) if channels > 1 else (msg.height, msg.width))


class PbvsNode(Node):
    def __init__(self, **kwargs):
        super().__init__("pbvs", **kwargs)
        config = declare(self, "config", "pbvs_arm5", "config/vision name or YAML path (start only)")
        self.planner_kind = declare(self, "planner", "bspline", "bspline | baseline (start only)",
                                    check=one_of(*PLANNERS))
        self.rate = declare(self, "rate", 1000.0, "the plant's steps per second (start only)", check=as_float(0.0, 1e6))
        self.mode = declare(self, "mode", "lockstep", "lockstep | realtime (start only)",
                            check=one_of("lockstep", "realtime"))
        self.frame_timeout = declare(self, "frame_timeout", 30.0, "wall s: a frame neither seen nor announced "
                                     "after the plant moved on is lost (lockstep; start only)", check=as_float(0.0))
        self.config = load_vision_config(config)
        ratio = self.rate / self.config.camera.rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"parameter 'rate' = {self.rate:g}: camera.rate {self.config.camera.rate:g} Hz must divide it")
        self.every = int(round(ratio))
        self.robot = load_robot(self.config.robot)
        self.eye = EyeInHand(self.config.camera, self.robot)       # the nominal model: what the node believes
        self.estimator = MarkerEstimator(self.eye.K, self.config.marker)
        self.names = list(self.robot.joint_names)
        self.plan = None
        self.last_step = -1            # the newest step whose reference is out
        self.frame_step = -self.every  # the newest frame given to the planner (the first is step 0)
        self.joints: dict[int, np.ndarray] = {}
        self.images: dict[int, dict] = {}
        self.waiting_since = None      # (frame step, wall time) the plant moved past a frame not yet seen
        self._last_state = None        # the step of the newest joint state
        self._sent: dict[int, np.ndarray] = {}   # the references of the last steps, by step
        self.health = Health(self, values=lambda: {"frames": self.frames, "marker lost": self.lost,
                                                   "frame ms (mean)": f"{1e3 * self.frame_time / max(self.frames, 1):.3f}"})
        self.frames = self.lost = 0
        self.frame_time = 0.0
        self.pub = self.health.publisher(Float64MultiArray, "reference", output_qos())
        self.pub_js = self.health.publisher(JointState, "desired_joint_states", output_qos())
        self.pub_target = self.health.publisher(Float64MultiArray, "vision/target", output_qos())
        self._msg, self._js, self._target = None, JointState(name=self.names), None
        images = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(Image, "camera/image_raw", lambda m: self._on_image(m, "rgb"), images)
        self.create_subscription(Image, "camera/depth/image_raw", lambda m: self._on_image(m, "depth"), images)
        self.create_subscription(CameraInfo, "camera/camera_info", self._on_info, images)
        self.create_subscription(Float64MultiArray, "camera/frame", self._on_frame_note, images)
        self.create_subscription(JointState, "joint_states", self._on_joints,
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        if self.mode == "lockstep":
            self.create_timer(0.05, self._check_lost)
        self.get_logger().info(f"{self.config.robot}: PBVS ({self.planner_kind}), a frame every {self.every} steps, "
                               f"{self.mode}")

    # -- inputs -------------------------------------------------------------------------------------
    def _step_of(self, stamp) -> int | None:
        ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        step = round(ns * self.rate / 1e9)
        return step if round(step * 1e9 / self.rate) == ns and stamp.sec >= 0 else None

    def _on_info(self, msg: CameraInfo):
        K = np.asarray(msg.k, dtype=float).reshape(3, 3)
        if not np.allclose(K, self.estimator.K):
            try:
                self.estimator = MarkerEstimator(K, self.config.marker)
                self.get_logger().info(f"camera_info: K = {K.tolist()}")
            except ValueError as exc:
                self.health.count("camera_info rejected", str(exc))

    def _on_joints(self, msg: JointState):
        step = self._step_of(msg.header.stamp)
        q = np.asarray(msg.position, dtype=float)
        if step is None or q.shape != (len(self.names),) or not np.all(np.isfinite(q)):
            self.health.count("joint_states rejected", f"stamp not a step of {self.rate:g} Hz or {len(self.names)} "
                              f"finite positions needed")
            return
        if len(msg.name) and list(msg.name) != self.names:
            self.health.count("joint_states rejected", f"joints {list(msg.name)}, expected {self.names}")
            return
        if step % self.every == 0:
            self.joints[step] = q
        if self.plan is None:
            self.plan = PLANNERS[self.planner_kind].from_config(self.config.model_dump(), q, step / self.rate,
                                                                robot=self.robot)
            # lockstep: the first reference goes out with the first frame (_frame publishes the
            # references up to a frame's step before giving it to the planner), so the plant waits
            # at its first step, re-sending that state — and the camera that frame — until this
            # node has the frame: one a reader matched too late for is not lost
            self.last_step = step - 1
            if self.mode == "realtime":
                self.publish_until(step)
            self.get_logger().info(f"planning from step {step}")
        if self.mode == "realtime":
            self.publish_until(step + 1)
        elif step == self._last_state and step <= self.last_step:
            self.republish(step)   # the waiting plant re-sends its state: a late reader gets the reference again
        elif step > self.frame_step + self.every and self.waiting_since is None:
            self.waiting_since = (self.frame_step + self.every, time.monotonic())
        self._last_state = step
        self._try_frame()

    def _on_frame_note(self, msg: Float64MultiArray):
        try:
            (step, _), (_, sent) = CAMERA_FRAME.read(msg, 2)
        except LayoutError as exc:
            self.health.count("camera/frame rejected", str(exc))
            return
        if not sent and step > self.frame_step:
            self.images.setdefault(step, {})["dropped"] = True
            self._try_frame()

    def _on_image(self, msg: Image, kind: str):
        step = self._step_of(msg.header.stamp)
        if step is None:
            self.health.count(f"{kind} image rejected", f"stamp is not a step of {self.rate:g} Hz")
            return
        try:
            arr = image_array(msg, "rgb8", np.uint8, 3) if kind == "rgb" else image_array(msg, "32FC1", np.float32, 1)
        except ValueError as exc:
            self.health.count(f"{kind} image rejected", str(exc))
            return
        self.images.setdefault(step, {})[kind] = arr
        self._try_frame()

    # -- frames and references ------------------------------------------------------------------------
    def _try_frame(self):
        for step in sorted(self.images):
            got = self.images[step]
            if step <= self.frame_step:
                del self.images[step]                     # a repeated frame: already used
                continue
            if self.plan is None or step not in self.joints:
                return
            if got.get("dropped"):
                del self.images[step]
                self._frame(step, None, None, None, lost_reason=f"frame of step {step} dropped by the camera")
                continue
            if "rgb" not in got or "depth" not in got:
                return
            del self.images[step]
            self._frame(step, got["rgb"], got["depth"], self.joints[step])

    def _frame(self, step: int, rgb, depth, q, lost_reason: str | None = None):
        tic = time.perf_counter()
        t = step / self.rate
        position = None
        if rgb is not None:
            found = self.estimator.detect(rgb, depth)
            if found.found and found.position is not None:
                position = base_T_target(self.eye.base_T_camera(q), found.position)[:3, 3].copy()
            else:
                lost_reason = found.reason
        if self.mode == "lockstep":
            self.publish_until(step)                   # the references before this frame (normally out)
        self.plan.update_target(t, position)
        self.frame_step, self.waiting_since = step, None
        self.frames += 1
        if position is None:
            self.lost += 1
            self.health.count("marker lost", lost_reason or "no marker")
        else:
            self._target = array_message(VISION_TARGET, position, stamp=(step, t), msg=self._target)
            self.pub_target.publish(self._target)
        if self.mode == "lockstep":
            self.publish_until(step + self.every)
        for k in [k for k in self.joints if k <= step]:
            del self.joints[k]
        self.frame_time += time.perf_counter() - tic

    def _check_lost(self):
        """Lockstep: a frame that never came (dropped) is a lost marker after ``frame_timeout``."""
        if self.waiting_since is None or self.plan is None:
            return
        step, since = self.waiting_since
        if step <= self.frame_step:
            self.waiting_since = None
        elif time.monotonic() - since > self.frame_timeout:
            pending = {k: sorted(v) for k, v in self.images.items()}
            self.get_logger().warning(f"no frame for step {step} within {self.frame_timeout:g} s (images waiting: "
                                      f"{pending}): is the camera running?")
            self._frame(step, None, None, None, lost_reason=f"no frame for step {step} within {self.frame_timeout:g} s")

    def republish(self, step: int):
        """The reference of ``step`` again, as sent (the baseline integrates forward: a past step
        is not re-evaluated)."""
        rows = self._sent.get(step)
        if rows is not None:
            self._msg = array_message(REFERENCE, rows, stamp=(step, step / self.rate), msg=self._msg)
            self.pub.publish(self._msg)

    def publish_until(self, step: int):
        """The references of every step after the last one sent, up to ``step``."""
        for k in range(self.last_step + 1, step + 1):
            t = k / self.rate
            rows = self.plan.reference(t)
            self._sent[k] = rows
            self._msg = array_message(REFERENCE, rows, stamp=(k, t), msg=self._msg)
            self.pub.publish(self._msg)
            self._js.header.stamp.sec, self._js.header.stamp.nanosec = time_stamp(t)
            self._js.position, self._js.velocity, self._js.effort = rows[0].tolist(), rows[1].tolist(), rows[2].tolist()
            self.pub_js.publish(self._js)
        self.last_step = max(self.last_step, step)
        for k in [k for k in self._sent if k < self.last_step - 2 * self.every]:
            del self._sent[k]


def main(args=None):
    use_dds_profile()                 # large images: a short heartbeat (config/dds/fastdds.xml)
    return run_node(PbvsNode, "pbvs", args)


if __name__ == "__main__":
    sys.exit(main())
