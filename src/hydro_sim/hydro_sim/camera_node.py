"""camera_node — the simulated eye-in-hand RGB-D camera (thin rclpy adapter around
:mod:`hydro_sim.camera`; topic contract: docs/topics.md, "Camera and PBVS").

Subscribes ``joint_states`` (the plant's, stamped with the simulation time step/rate in integer ns).
Every N = rate / camera.rate steps (50 at 1 kHz and 20 Hz) it renders frame i = k/N from that
state's q with the target where ``target.motion`` puts it at t_k = k/rate, and publishes, all stamped
with that state's header stamp (frame ``camera``):

* ``camera/image_raw`` (sensor_msgs/Image ``rgb8``), ``camera/depth/image_raw`` (``32FC1``, z-depth in
  m, 0 = no return), ``camera/camera_info`` (K, P, plumb_bob D = 0);
* ``camera/target`` (Float64MultiArray, hydro_common.layout.CAMERA_TARGET: the true target position
  in the base frame, stamped (k, t_k)), for logging.

Every frame is announced on ``camera/frame`` (CAMERA_FRAME: its index and 1 if its images were
sent, 0 if it was dropped — ``camera.drop_probability`` — and nothing else was published), after its
images, so a lockstep reader can tell a dropped frame from a late one. A repeated state (the waiting
lockstep plant re-sends its state every 0.5 s) is answered again with the same frame, so a reader
that matched late still gets it. States between frames cost only the read of their stamp (the
raw message's first bytes; deserialised only on frame steps).

Parameters (start only): ``config`` (config/vision name or YAML path, default ``pbvs_arm5``),
``motion`` (overrides ``target.motion``; empty: the config's), ``rate`` (the plant's steps per
second, default 1000). /diagnostics carries the frame count, the dropped frames and the mean render
and publish times per frame.
"""
from __future__ import annotations

import array
import struct
import sys
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import CAMERA_FRAME, CAMERA_TARGET
from hydro_common.node import Health, array_message, as_float, declare, one_of, run_node, use_dds_profile
from hydro_dynamics.eye_in_hand import EyeInHand, load_vision_config
from hydro_dynamics.robot import load_robot
from hydro_dynamics.target_motion import MOTIONS, make_target

from .camera import RgbdCamera

FRAME_ID = "camera"


def image_message(array_: np.ndarray, encoding: str, msg: Image | None = None) -> Image:
    """An Image holding ``array_`` (H×W×C uint8 or H×W float32): the data copied once into an
    array('B') — the setter's fast path (a bytes object would be checked value by value)."""
    msg = msg or Image()
    arr = np.ascontiguousarray(array_)
    msg.height, msg.width = arr.shape[:2]
    msg.encoding = encoding
    msg.is_bigendian = int(sys.byteorder == "big")
    msg.step = arr.strides[0]
    data = array.array("B")
    data.frombytes(arr.reshape(-1).view(np.uint8).data)      # one copy (0.1 ms; tobytes() + array: 0.7 ms)
    msg.data = data
    return msg


def stamp_of_raw(raw: bytes) -> tuple[int, int]:
    """(sec, nanosec) of a serialised message that starts with a std_msgs/Header (CDR: 4 bytes of
    encapsulation, then int32 sec and uint32 nanosec)."""
    order = "<" if raw[1] & 1 else ">"
    return struct.unpack_from(order + "iI", raw, 4)


class CameraNode(Node):
    def __init__(self, **kwargs):
        super().__init__("camera", **kwargs)
        config = declare(self, "config", "pbvs_arm5", "config/vision name or YAML path (start only)")
        motion = declare(self, "motion", "", "target motion, overrides target.motion (start only)",
                         check=one_of("", *MOTIONS))
        self.rate = declare(self, "rate", 1000.0, "the plant's steps per second (start only)", check=as_float(0.0, 1e6))
        self.config = load_vision_config(config)
        cam = self.config.camera
        ratio = self.rate / cam.rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"parameter 'rate' = {self.rate:g}: camera.rate {cam.rate:g} Hz must divide it "
                             f"(a frame every whole number of steps)")
        self.every = int(round(ratio))
        self.robot = load_robot(self.config.robot)
        self.eye = EyeInHand(cam, self.robot)                     # the truth: no calibration errors
        self.camera = RgbdCamera(self.eye, self.config.marker)
        self.target = make_target(self.config.target, motion or None)
        self.names = list(self.robot.joint_names)
        self.frames = self.dropped = self.published = 0
        self.render_time = self.publish_time = 0.0
        self.health = Health(self, values=self._values)
        images = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # images are published as they are: the Health publisher's finiteness check reads .data as
        # float64 (Float64MultiArray), which an Image's bytes are not; the depth holds no NaN
        self.pub_rgb = self.create_publisher(Image, "camera/image_raw", images)
        self.pub_depth = self.create_publisher(Image, "camera/depth/image_raw", images)
        self.pub_info = self.health.publisher(CameraInfo, "camera/camera_info", images)
        self.pub_target = self.health.publisher(Float64MultiArray, "camera/target", images)
        self.pub_frame = self.health.publisher(Float64MultiArray, "camera/frame", images)
        self._frame = None
        self.info = self._camera_info()
        self._rgb, self._depth, self._target = Image(), Image(), None
        self._last = None                                         # (step, frame or None) of the last render
        self.create_subscription(JointState, "joint_states", self._on_raw,
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        self.get_logger().info(f"{self.config.robot}: {cam.width}×{cam.height} at {cam.rate:g} Hz (every "
                               f"{self.every} steps of {self.rate:g} Hz), marker {self.config.marker.dictionary} "
                               f"id {self.config.marker.id}, target {self.target.motion}")

    def _camera_info(self) -> CameraInfo:
        K = self.eye.K
        info = CameraInfo()
        info.header.frame_id = FRAME_ID
        info.width, info.height = self.eye.width, self.eye.height
        info.distortion_model = "plumb_bob"
        info.d = [0.0] * 5
        info.k = K.ravel().tolist()
        info.r = np.eye(3).ravel().tolist()
        info.p = np.c_[K, np.zeros(3)].ravel().tolist()
        return info

    def _values(self) -> dict:
        return {"frames rendered": self.frames, "frames dropped": self.dropped, "frames published": self.published,
                "render ms (mean)": f"{1e3 * self.render_time / max(self.frames, 1):.3f}",
                "publish ms (mean)": f"{1e3 * self.publish_time / max(self.published, 1):.3f}"}

    def _on_raw(self, raw: bytes):
        try:
            sec, nsec = stamp_of_raw(raw)
        except (struct.error, IndexError):
            self.health.count("joint_states rejected", "not a stamped message")
            return
        ns = sec * 1_000_000_000 + nsec
        step = round(ns * self.rate / 1e9)
        if step % self.every:
            return
        if sec < 0 or round(step * 1e9 / self.rate) != ns:
            self.health.count("joint_states rejected", f"stamp {sec}.{nsec:09d} s is not a step of {self.rate:g} Hz")
            return
        self._on_frame_state(deserialize_message(raw, JointState), step)

    def _on_frame_state(self, msg: JointState, step: int):
        q = self._positions(msg)
        if q is None:
            return
        t0 = time.perf_counter()
        t = step / self.rate
        index = step // self.every
        target = self.target.position(t)
        if self._last is not None and self._last[0] == step:
            frame = self._last[1]                                 # a repeated state: the same frame
        else:
            frame = self.camera.render(q, target, index)
            self._last = (step, frame)
            self.frames += 1
            self.dropped += frame is None
            self.render_time += time.perf_counter() - t0
        t1 = time.perf_counter()
        if frame is None:
            self._announce(step, t, index, sent=False)
            return
        stamp = msg.header.stamp
        for m in (self._rgb, self._depth, self.info):
            m.header.stamp = stamp
            m.header.frame_id = FRAME_ID
        image_message(frame.rgb, "rgb8", self._rgb)
        image_message(frame.depth, "32FC1", self._depth)
        self.pub_rgb.publish(self._rgb)
        self.pub_depth.publish(self._depth)
        self.pub_info.publish(self.info)
        self._target = array_message(CAMERA_TARGET, target, stamp=(step, t), msg=self._target)
        self.pub_target.publish(self._target)
        self._announce(step, t, index, sent=True)
        self.published += 1
        self.publish_time += time.perf_counter() - t1

    def _announce(self, step: int, t: float, index: int, sent: bool) -> None:
        """camera/frame: this frame's index and whether its images went out (after them)."""
        self._frame = array_message(CAMERA_FRAME, [float(index), 1.0 if sent else 0.0], stamp=(step, t), msg=self._frame)
        self.pub_frame.publish(self._frame)

    def _positions(self, msg: JointState) -> np.ndarray | None:
        """q in the model's joint order (by name when the message names its joints), or None."""
        q = np.asarray(msg.position, dtype=float)
        if len(msg.name):
            index = {n: i for i, n in enumerate(msg.name)}
            missing = [n for n in self.names if n not in index]
            if missing or len(msg.name) != len(q):
                self.health.count("joint_states rejected", f"joints {missing} missing or names/positions sizes differ")
                return None
            q = q[[index[n] for n in self.names]]
        if q.shape != (len(self.names),) or not np.all(np.isfinite(q)):
            self.health.count("joint_states rejected", f"need {len(self.names)} finite positions, got {q.tolist()}")
            return None
        return q


def main(args=None):
    use_dds_profile()                 # large images: a short heartbeat (config/dds/fastdds.xml)
    return run_node(CameraNode, "camera", args)


if __name__ == "__main__":
    sys.exit(main())
