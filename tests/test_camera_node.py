"""camera_node over DDS as a separate process: joint_states stamped k·1 ms from this process give a
frame every 50 steps stamped exactly with that state's stamp, equal to the in-process render of the
same q; camera_info holds the config's K; camera/target the motion's position; a dropped frame
publishes nothing (the seeded pattern of hydro_sim.camera); bad parameters exit 2."""
import time

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import CAMERA_TARGET
from hydro_dynamics.eye_in_hand import EyeInHand, load_vision_config
from hydro_dynamics.robot import load_robot
from hydro_dynamics.target_motion import make_target
from hydro_sim.camera import RgbdCamera

from conftest import spin_until

pytestmark = [pytest.mark.dds, pytest.mark.timeout(180)]
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
NAMES = ["swing", "big_arm", "small_arm", "wrist", "gripper"]


def q_of(k):
    """A pose looking down near the seed's target (q2 + q3 + q4 ≈ −π/2), moving slowly with the step."""
    return np.array([0.1 + 1e-4 * k, 0.45, -1.3, -np.pi / 2 + 0.85, 0.2])


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_frames_every_50_steps_stamped_with_the_state(launch, ros):
    node, executor = ros
    got = {"rgb": {}, "depth": {}, "info": {}, "target": {}}
    node.create_subscription(Image, "camera/image_raw", lambda m: got["rgb"].__setitem__(stamp_ns(m), m), QOS)
    node.create_subscription(Image, "camera/depth/image_raw", lambda m: got["depth"].__setitem__(stamp_ns(m), m), QOS)
    node.create_subscription(CameraInfo, "camera/camera_info", lambda m: got["info"].__setitem__(stamp_ns(m), m), QOS)

    def on_target(m):
        (step, t), position = CAMERA_TARGET.read(m, 3)
        got["target"][step * 1_000_000] = (step, t, position)
    node.create_subscription(Float64MultiArray, "camera/target", on_target, QOS)
    pub = node.create_publisher(JointState, "joint_states", QOS)
    cam = launch("hydro_sim", "camera_node", "-p", "motion:=wc2")
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0
                      and node.count_publishers("camera/image_raw") > 0, 30), cam.log()
    time.sleep(0.5)                      # let the camera's writers match our readers
    steps = 201
    msg = JointState(name=NAMES)
    for k in range(steps):
        sec, nsec = divmod(k * 1_000_000, 1_000_000_000)           # the plant's stamp: k·10⁹/rate ns
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        msg.position = q_of(k).tolist()
        pub.publish(msg)
        if k % 25 == 0:
            executor.spin_once(timeout_sec=0.0)
    frames = [k * 1_000_000 for k in range(0, steps, 50)]             # steps 0, 50, 100, 150, 200
    assert spin_until(executor, lambda: all(set(got[t]) == set(frames) for t in got), 30), \
        (cam.log(), {t: sorted(got[t]) for t in got})
    # the same frames in-process, from the same q and target time
    cfg = load_vision_config("pbvs_arm5")
    eye = EyeInHand(cfg.camera, load_robot("pbvs_arm5"))
    ref_cam = RgbdCamera(eye, cfg.marker)
    motion = make_target(cfg.target, "wc2")
    for i, ns in enumerate(frames):
        k = ns // 1_000_000
        rgb, depth, info = got["rgb"][ns], got["depth"][ns], got["info"][ns]
        assert (rgb.encoding, rgb.width, rgb.height, rgb.step) == ("rgb8", 640, 480, 640 * 3)
        assert (depth.encoding, depth.width, depth.height, depth.step) == ("32FC1", 640, 480, 640 * 4)
        assert rgb.header.frame_id == depth.header.frame_id == info.header.frame_id == "camera"
        expected = ref_cam.render(q_of(k), motion.position(k / 1000.0), index=i)
        assert np.array_equal(np.frombuffer(rgb.data, np.uint8).reshape(480, 640, 3), expected.rgb)
        assert np.array_equal(np.frombuffer(depth.data, np.float32).reshape(480, 640), expected.depth)
        assert expected.corners is not None                         # the marker is in view
        assert list(info.k) == eye.K.ravel().tolist()
        assert (info.width, info.height, info.distortion_model) == (640, 480, "plumb_bob")
        assert list(info.d) == [0.0] * 5
        assert np.array_equal(np.reshape(info.p, (3, 4))[:, :3], eye.K)
        step, t, position = got["target"][ns]
        assert step == k and t == k / 1000.0
        assert np.array_equal(position, motion.position(t))


def test_bad_parameters_exit_2(launch):
    for args, what in [(("-p", "rate:=1001.0"), "must divide"), (("-p", "config:=no_such"), "no file"),
                       (("-p", "motion:=wc9"), "motion")]:
        node = launch("hydro_sim", "camera_node", *args)
        assert node.wait_exit(30) == 2, node.log()
        assert what in node.log(), node.log()


def test_dropped_frames_publish_nothing_and_follow_the_seeded_pattern(launch, ros, tmp_path):
    import yaml
    from hydro_dynamics.eye_in_hand import vision_config_path
    data = yaml.safe_load(vision_config_path("pbvs_arm5").read_text())
    data["camera"].update(drop_probability=0.5, seed=11)
    path = tmp_path / "drops.yaml"
    path.write_text(yaml.safe_dump(data))
    node, executor = ros
    got = set()
    node.create_subscription(Image, "camera/image_raw", lambda m: got.add(stamp_ns(m) // 50_000_000), QOS)
    pub = node.create_publisher(JointState, "joint_states", QOS)
    cam = launch("hydro_sim", "camera_node", "-p", f"config:={path}", "-p", "motion:=static")
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0
                      and node.count_publishers("camera/image_raw") > 0, 30), cam.log()
    time.sleep(0.5)
    frames = 12
    msg = JointState(name=NAMES)
    for i in range(frames):
        sec, nsec = divmod(i * 50_000_000, 1_000_000_000)               # only the frame steps 0, 50, …
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        msg.position = q_of(50 * i).tolist()
        pub.publish(msg)
        executor.spin_once(timeout_sec=0.0)
    cfg = load_vision_config(path)
    reference = RgbdCamera(EyeInHand(cfg.camera, load_robot("pbvs_arm5")), cfg.marker)
    kept = {i for i in range(frames) if not reference.dropped(i)}
    assert 0 < len(kept) < frames                                    # the pattern has both
    assert spin_until(executor, lambda: got == kept, 20), (sorted(got), sorted(kept), cam.log())
    spin_until(executor, lambda: False, 1.0)                          # nothing else arrives
    assert got == kept
