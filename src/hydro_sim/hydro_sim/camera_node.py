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
images, so a lockstep reader can tell a dropped frame from a late one. The step protocol is the step
host's (hydro_common.steps) with a decimation of N and nothing held between frames: a repeated
state (the waiting lockstep plant re-sends its state every 0.5 s) is answered again with the same
frame, so a reader that matched late still gets it. States between frames cost only the read of
their stamp (the raw message's first bytes; deserialised only on frame steps).

Parameters (start only): ``config`` (config/vision name or YAML path, default ``pbvs_arm5``),
``motion`` (overrides ``target.motion``; empty: the config's), ``rate`` (the plant's steps per
second, default 1000). /diagnostics carries the frame count, the dropped frames and the mean render
and publish times per frame. The images are published as they are (the Health publisher's
finiteness check reads a message's data as float64, which an image's bytes are not).
"""
from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray

from hydro_common.checks import as_float, one_of
from hydro_common.images import camera_info, image_message
from hydro_common.layout import CAMERA_FRAME, CAMERA_TARGET
from hydro_common.node import array_message, run_node, use_dds_profile
from hydro_common.parameters import declare
from hydro_common.step_node import StepHost, raw_stamp_step, read_joints
from hydro_dynamics.eye_in_hand import load_vision_config
from hydro_dynamics.robot import load_robot
from hydro_dynamics.target_motion import MOTIONS

from .camera import CameraRig

FRAME_ID = "camera"


class CameraNode(Node):
    def __init__(self, **kwargs):
        super().__init__("camera", **kwargs)
        config = load_vision_config(declare(self, "config", "pbvs_arm5", "config/vision name or YAML path (start only)"))
        motion = declare(self, "motion", "", "target motion, overrides target.motion (start only)", check=one_of("", *MOTIONS))
        self.rate = declare(self, "rate", 1000.0, "the plant's steps per second (start only)", check=as_float(0.0, 1e6))
        robot = load_robot(config.robot)
        self.rig, self.names = CameraRig(config, robot, self.rate, motion or None), list(robot.joint_names)
        self.host = StepHost(self, values=self.rig.stats)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_rgb, self.pub_depth = (self.create_publisher(Image, topic, qos) for topic in
                                        ("camera/image_raw", "camera/depth/image_raw"))
        self.pub_info, self.pub_target, self.pub_frame = (self.health.publisher(kind, topic, qos) for kind, topic in (
            (CameraInfo, "camera/camera_info"), (Float64MultiArray, "camera/target"), (Float64MultiArray, "camera/frame")))
        self.info = camera_info(self.rig.eye.K, self.rig.eye.width, self.rig.eye.height, FRAME_ID)
        self._rgb, self._depth, self._target, self._frame = Image(), Image(), None, None
        self.host.clock(JointState, "joint_states", lambda raw: (*raw_stamp_step(raw, self.rate), raw), raw=True)
        self.host.start(self._publish, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
                        compute=self._render, decimation=self.rig.every, hold=False, dt=1.0 / self.rate)
        self.get_logger().info(f"{config.robot}: {config.camera.width}×{config.camera.height}, a frame every "
                               f"{self.rig.every} steps of {self.rate:g} Hz, target {self.rig.target.motion}")

    def _render(self, step, t, inputs):
        """Frame step/N from the state's q (deserialised only now, on a frame step)."""
        msg = deserialize_message(inputs["joint_states"], JointState)
        try:
            return (msg.header.stamp, *self.rig.render(step, read_joints(msg, self.names, self.rate)[2]))
        except ValueError as exc:
            return self.health.count("joint_states rejected", str(exc))

    def _publish(self, emit):
        tic, (stamp, target, frame) = time.perf_counter(), emit.value
        if frame is not None:
            for m in (self._rgb, self._depth, self.info):
                m.header.stamp, m.header.frame_id = stamp, FRAME_ID
            self.pub_rgb.publish(image_message(frame.rgb, "rgb8", self._rgb))
            self.pub_depth.publish(image_message(frame.depth, "32FC1", self._depth))
            self.pub_info.publish(self.info)
            self._target = array_message(CAMERA_TARGET, target, stamp=(emit.step, emit.t), msg=self._target)
            self.pub_target.publish(self._target)
            self.rig.published += 1
        # camera/frame: this frame's index and whether its images went out (after them)
        self._frame = array_message(CAMERA_FRAME, [float(emit.step // self.rig.every), float(frame is not None)],
                                    stamp=(emit.step, emit.t), msg=self._frame)
        self.pub_frame.publish(self._frame)
        self.rig.publish_time += time.perf_counter() - tic


def main(args=None):
    use_dds_profile()                 # large images: a short heartbeat (config/dds/fastdds.xml)
    return run_node(CameraNode, "camera", args)


if __name__ == "__main__":
    sys.exit(main())
