"""pbvs_node — seed 003's position-based visual servoing as a node (thin rclpy adapter around
:mod:`hydro_vision.marker` and :mod:`hydro_vision.pbvs`; topic contract: docs/topics.md, "Camera and
PBVS").

Subscribes ``camera/image_raw`` (rgb8), ``camera/depth/image_raw`` (32FC1), ``camera/camera_info``
(its K, when received, replaces the config's; its width × height the config's image size) and
``joint_states``; every image is checked against the camera (size, encoding, data length, a stamp
on a frame step at most two frames past the newest joint state; hydro_vision.servo.FrameParts): a
bad one makes its frame a lost marker at once, with the reason in the log, and at most four
incomplete frames are buffered; a frame is the colour and depth
image of one stamp and the joint state of that stamp (the camera node renders from it), so the
believed camera pose base_T_camera(q) (eq. 4) is the one of the instant the image was taken. The
target position (ArUco centre, depth + pixel ray, eq. 5–7) goes to the planner (``planner``:
``bspline``, seed 003's pipeline, or ``baseline``, eq. 48) and out on ``vision/target`` (stamped
with the frame's step). Publishes ``reference`` (rows q_d … q⃛_d) and ``desired_joint_states``.

The step protocol is the step host's (hydro_common.steps) with a lead of one step and the frame as
an input needed every N steps. Lockstep: the first joint state (the plant's step 0, re-sent while
the plant waits) makes the planner (hydro_vision.servo), starting at rest at that q, and the
reference of that step is published; frame i (step iN) then gives the references of steps
iN + 1 … (i + 1)N at once — the plan of t ∈ (iT, (i + 1)T] uses the frames up to i — so the
controller never waits for a render except once per frame. A frame the
camera announces as dropped (``camera/frame``) is a lost marker for the planner, at once and the
same whatever the machine's load; a frame neither seen nor announced ``frame_timeout`` wall seconds
after the plant moved past its step (a camera that died) is one too, with a warning. Realtime: each joint state k is answered with the reference of step
k + 1; frames update the plan when they come.

A managed node (hydro_common.lifecycle): configure loads the vision config and the planner,
activate starts servoing from the next joint state, deactivate publishes nothing.

Parameters (start only): ``config`` (config/vision name or YAML path), ``planner``, ``rate`` (the
plant's steps per second), ``mode`` (lockstep | realtime), ``frame_timeout`` (s).
"""
from __future__ import annotations

from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray

from hydro_common.checks import as_float, one_of
from hydro_common.layout import VISION_TARGET
from hydro_common.lifecycle import ManagedNode
from hydro_common.node import array_message, output_qos, run_node, use_dds_profile
from hydro_common.parameters import declare
from hydro_common.step_node import ReferenceOutput, StepHost, read_joints
from hydro_dynamics.eye_in_hand import load_vision_config

from .servo import PLANNERS, FrameParts, VisualServo


class PbvsNode(ManagedNode):
    NAME = "pbvs"

    def configure(self):
        config = load_vision_config(declare(self, "config", "pbvs_arm5", "config/vision name or YAML path (start only)"))
        planner = declare(self, "planner", "bspline", "bspline | baseline (start only)", check=one_of(*PLANNERS))
        self.rate = declare(self, "rate", 1000.0, "the plant's steps per second (start only)", check=as_float(0.0, 1e6))
        self.mode = declare(self, "mode", "lockstep", "lockstep | realtime (start only)", check=one_of("lockstep", "realtime"))
        timeout = declare(self, "frame_timeout", 30.0, "wall s: a frame neither seen nor announced after the plant "
                          "reached its step is lost (lockstep; start only)", check=as_float(0.0))
        self.servo = VisualServo(config, planner, self.rate)
        self.names, every = list(self.servo.robot.joint_names), self.servo.every
        self.host = StepHost(self, values=self.servo.stats)
        self.out = ReferenceOutput(self.health, self.names, 1.0 / self.rate)
        self.pub_target, self._target = self.health.publisher(Float64MultiArray, "vision/target", output_qos()), None
        images = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        for topic in FrameParts.TOPICS:
            self.create_subscription(Float64MultiArray if topic == "camera/frame" else Image, topic,
                                     lambda m, topic=topic: self._on_part(topic, m), images)
        self.create_subscription(CameraInfo, "camera/camera_info", self._on_info, images)
        self.host.clock(JointState, "joint_states", lambda m: self.servo.keep_q(read_joints(m, self.names, self.rate)),
                        every=every)
        self.host.virtual("frame", every=every, timeout=timeout)
        self.host.start(self.out.publish, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
                        compute=self._compute, start=lambda step, t, q: [self.servo.begin(step, q)],
                        mode=self.mode, lead=1, dt=1.0 / self.rate, start_waits=self.mode == "lockstep")
        self.get_logger().info(f"{config.robot}: PBVS ({planner}), a frame every {every} steps, {self.mode}")

    def _on_info(self, msg):
        try:
            if (news := self.servo.camera_info(msg)) is not None:
                self.get_logger().info(news)
        except ValueError as exc:
            self.health.count("camera_info rejected", str(exc))

    def _on_part(self, topic, msg):
        try:
            frame = self.servo.parts.take(topic, msg)
        except ValueError as exc:
            return self.health.count(f"{topic} rejected", str(exc))
        if frame is not None:
            self.host.feed("frame", frame[0], frame[0] / self.rate, frame)

    def _compute(self, step, t, inputs):
        due = self.mode == "lockstep" and step % self.servo.every == 0     # and still missing: given up
        rows, used = self.servo.on_step(step, inputs["frame"], due)
        if used is not None and used[1] is None:
            self.health.count("marker lost", self.servo.last_reason or "no marker")
        elif used is not None:
            self._target = array_message(VISION_TARGET, used[1], stamp=(used[0], used[0] / self.rate), msg=self._target)
            self.pub_target.publish(self._target)
        return rows


def main(args=None):
    use_dds_profile()                 # large images: a short heartbeat (config/dds/fastdds.xml)
    return run_node(PbvsNode, "pbvs", args)


if __name__ == "__main__":
    raise SystemExit(main())
