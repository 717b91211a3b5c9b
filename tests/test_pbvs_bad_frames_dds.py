"""The PBVS node trusts no frame (issue 22.3), over DDS: this test plays the plant (a joint state
per frame step, the arm still at the start pose) and the camera (the frame rendered from that pose,
and camera_info) for a lockstep PBVS node, and sends some frames bad — a consistent 320×240 rgb8
image (what the node accepted and placed the target ≈ 0.17 m off), a bgr8 one, a truncated one.

* every bad frame is a lost marker at once: the node answers its step with the next frame's
  references without waiting (frame_timeout is an hour here, so waiting would hang the test), logs
  the reason and counts it on /diagnostics;
* 0 mm effect on ``vision/target``: no target for a bad frame, and every good frame's target is the
  same vector bit for bit (the same image from the same pose: the bad frames changed nothing);
* the gap between frames (wall time from a frame sent to its step's references received) is
  measured and printed; it is not asserted (no timed assertions), the protocol above is;
* 1 000 images stamped in the future (rgb only, each a different far frame step, as the probe that
  grew the node from 152 to 335 MB) leave the node's RSS within 20 MB of what it was."""
import statistics
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray

from conftest import spin_until
from hydro_common.images import camera_info, image_message
from hydro_common.layout import REFERENCE, VISION_TARGET

pytestmark = [pytest.mark.dds, pytest.mark.timeout(300)]
RATE, EVERY = 1000.0, 50
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
IMAGES = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def dds_profile(monkeypatch):
    """The nodes' Fast DDS profile for this process's image writers too (before rclpy.init)."""
    from hydro_common.node import use_dds_profile
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    use_dds_profile()


def stamp(msg, step):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(step * 1e9 / RATE), 1_000_000_000)
    return msg


class PbvsRig:
    """A lockstep PBVS node, and this process as its plant and camera."""

    def __init__(self, launch, ros):
        from hydro_sim.camera import CameraRig
        from hydro_studies.pbvs_runs import Vision, start_pose
        self.node, self.executor = ros
        vision = Vision.build("pbvs_arm5", "static")
        self.q0 = start_pose(vision)
        rig = CameraRig(vision.config, vision.robot, RATE, "static")
        self.truth, self.frame = rig.render(0, self.q0)
        self.info = camera_info(rig.eye.K, rig.eye.width, rig.eye.height, "camera")
        self.names = list(vision.robot.joint_names)
        self.refs, self.targets, self.diag = {}, {}, []
        self.node.create_subscription(Float64MultiArray, "reference", self._on_reference, QOS)
        self.node.create_subscription(Float64MultiArray, "vision/target", self._on_target, QOS)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self.pub_state = self.node.create_publisher(JointState, "joint_states", QOS)
        self.pub_rgb = self.node.create_publisher(Image, "camera/image_raw", IMAGES)
        self.pub_depth = self.node.create_publisher(Image, "camera/depth/image_raw", IMAGES)
        self.pub_info = self.node.create_publisher(CameraInfo, "camera/camera_info", IMAGES)
        self.proc = launch("hydro_vision", "pbvs_node", "-p", f"rate:={RATE}", "-p", "frame_timeout:=3600.0")
        assert spin_until(self.executor, lambda: all(p.get_subscription_count() > 0 for p in
                          (self.pub_state, self.pub_rgb, self.pub_depth, self.pub_info))
                          and self.node.count_publishers("reference") > 0, 60), self.proc.log()
        time.sleep(0.5)                                   # let the node's writers match our readers

    def _on_reference(self, msg):
        self.refs.setdefault(REFERENCE.read(msg).stamp[0], time.monotonic())

    def _on_target(self, msg):
        (step, _), position = VISION_TARGET.read(msg, 3)
        self.targets[step] = np.asarray(position)

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.endswith("pbvs"):
                self.diag.append({v.key: v.value for v in status.values})

    def value(self, key):
        return int(self.diag[-1].get(key, 0)) if self.diag else 0

    def state(self, step):
        self.pub_state.publish(stamp(JointState(name=self.names, position=self.q0.tolist()), step))

    def images(self, step, rgb=None):
        """The frame of step (``rgb``: a bad colour image instead of the rendered one)."""
        self.pub_rgb.publish(stamp(rgb or image_message(self.frame.rgb, "rgb8"), step))
        self.pub_depth.publish(stamp(image_message(self.frame.depth, "32FC1"), step))
        info = stamp(self.info, step)
        self.pub_info.publish(info)

    def frame_step(self, step, rgb=None, timeout=60.0):
        """State and frame of step; returns the wall s until the references up to the next frame came."""
        tic = time.monotonic()
        self.state(step)
        self.images(step, rgb)
        assert spin_until(self.executor, lambda: step + EVERY in self.refs, timeout), (step, self.proc.log()[-3000:])
        return self.refs[step + EVERY] - tic

    def rss_mb(self):
        for line in Path(f"/proc/{self.proc.proc.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
        raise AssertionError("no VmRSS")


def half_size(frame):
    return image_message(np.ascontiguousarray(frame.rgb[::2, ::2]), "rgb8")


def bgr(frame):
    return image_message(np.ascontiguousarray(frame.rgb[..., ::-1]), "bgr8")


def truncated(frame):
    msg = image_message(frame.rgb, "rgb8")
    msg.data = msg.data[:-640 * 3]
    return msg


def test_a_bad_frame_is_a_lost_marker_at_once_and_does_not_move_the_target(dds_profile, launch, ros):
    rig = PbvsRig(launch, ros)
    bad = {3: half_size, 5: bgr, 7: truncated}
    gaps = {}
    for i in range(10):
        make = bad.get(i)
        gaps[i] = rig.frame_step(i * EVERY, make(rig.frame) if make else None)
    assert spin_until(rig.executor, lambda: rig.value("images rejected") >= 3, 10), (rig.diag[-1:], rig.proc.log())
    log = rig.proc.log()
    # every step answered, in order, none from the frame timeout
    assert set(range(0, 10 * EVERY + 1)) <= set(rig.refs), sorted(set(range(10 * EVERY + 1)) - set(rig.refs))[:10]
    assert "timeout" not in log and "Traceback" not in log
    assert "marker lost: camera/image_raw of step 150 rejected: 320×240 rgb8, the camera's images are 640×480" in log
    assert rig.value("images rejected") == 3 and rig.value("marker lost") == 3, rig.diag[-1]
    # 0 mm: no target from a bad frame, every other one the same as the first
    assert set(rig.targets) == {i * EVERY for i in range(10) if i not in bad}
    first = rig.targets[0]
    assert np.linalg.norm(first - rig.truth) < 1e-3
    assert max(np.linalg.norm(p - first) for p in rig.targets.values()) == 0.0
    normal = statistics.median(g for i, g in gaps.items() if i not in bad and i > 0)
    print(f"\nframe gaps (ms): normal {1e3 * normal:.1f}, bad frames "
          f"{', '.join(f'{1e3 * gaps[i]:.1f}' for i in bad)}; target error {1e3 * np.linalg.norm(first - rig.truth):.3f} mm")


def test_images_stamped_in_the_future_do_not_grow_the_node(dds_profile, launch, ros):
    rig = PbvsRig(launch, ros)
    for i in range(4):                                  # the loop runs; the node has allocated its frames
        rig.frame_step(i * EVERY)
    before = rig.rss_mb()
    image = image_message(rig.frame.rgb, "rgb8")
    n = 1000
    for k in range(n):                                  # each a different frame step, far ahead
        rig.pub_rgb.publish(stamp(image, (10_000 + 7 * k) * EVERY))
        if k % 5 == 4:                                  # paced: the node's reader keeps the last 10
            rig.pub_rgb.wait_for_all_acked(Duration(seconds=5))
            rig.executor.spin_once(timeout_sec=0.005)
    rig.frame_step(4 * EVERY)                           # the node read them all before this frame
    assert spin_until(rig.executor, lambda: rig.value("images rejected") >= 0.9 * n, 30), rig.diag[-1:]
    assert rig.value("camera/image_raw rejected") == rig.value("images rejected")     # each refused, with its reason
    after = rig.rss_mb()
    print(f"\nRSS {before:.1f} → {after:.1f} MB after {rig.value('images rejected')} future-stamped images")
    assert after - before < 20.0, (before, after)
    assert "ahead of the newest joint state" in rig.proc.log()
    rig.frame_step(5 * EVERY)                           # and the loop goes on
    assert {0, 50, 100, 150, 200, 250} <= set(rig.targets)
