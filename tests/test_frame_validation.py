"""The PBVS node's frames trust no image (issue 22.3, no DDS): hydro_vision.servo.FrameParts checks
each image against the camera (camera_info's size, the encoding, the data length, a frame-step
stamp near the newest joint state) — a bad image makes its frame a lost marker at once, with the
reason (the loop does not wait out frame_timeout for the rest of it), an image stamped far ahead is
refused, and the buffer of incomplete frames stays bounded whatever the stamps; VisualServo turns a
rejected frame into a lost marker and uses a good one as before (the rendered frame's target within
a millimetre of the truth, where the 320×240 image of the same view lands ≈ 0.17 m off)."""
from types import SimpleNamespace

import numpy as np
import pytest

from hydro_common.images import image_message
from hydro_common.layout import CAMERA_FRAME
from hydro_common.node import array_message

RATE, EVERY, SIZE = 1000.0, 50, (640, 480)
RGB, DEPTH, NOTE = "camera/image_raw", "camera/depth/image_raw", "camera/frame"


def stamped(msg, step):
    ns = round(step * 1e9 / RATE)
    msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    return msg


def rgb(step, width=640, height=480, encoding="rgb8", value=0):
    return stamped(image_message(np.full((height, width, 3), value, np.uint8), encoding), step)


def depth(step, width=640, height=480):
    return stamped(image_message(np.ones((height, width), np.float32), "32FC1"), step)


def parts(newest=0):
    from hydro_vision.servo import FrameParts
    p = FrameParts(RATE, EVERY, SIZE)
    p.newest = newest
    return p


def test_a_good_frame_is_given_whole_once():
    p = parts()
    assert p.take(RGB, rgb(50)) is None
    step, colour, z, reason = p.take(DEPTH, depth(50))
    assert (step, colour.shape, z.shape, reason) == (50, (480, 640, 3), (480, 640), None)
    assert p.take(RGB, rgb(50)) is None and p.take(DEPTH, depth(50)) is None      # re-sent copies: ignored
    assert p.old == 2 and p.rejected == 0 and p.parts == {}


@pytest.mark.parametrize("bad, why", [
    (lambda s: rgb(s, 320, 240), "320×240 rgb8, the camera's images are 640×480"),
    (lambda s: rgb(s, encoding="bgr8"), "encoding 'bgr8', expected 'rgb8'"),
    (lambda s: depth(s, 640, 240), "640×240 32FC1, the camera's images are 640×480"),
    (lambda s: rgb(s, encoding="32FC1"), "encoding '32FC1', expected 'rgb8'"),
])
def test_a_bad_image_makes_its_frame_lost_at_once_with_the_reason(bad, why):
    p = parts()
    msg = bad(100)
    topic = DEPTH if why.startswith("640×240") else RGB
    frame = p.take(topic, msg)
    assert frame[:3] == (100, None, None) and why in frame[3] and f"{topic} of step 100 rejected" in frame[3]
    other = depth(100) if topic == RGB else rgb(100)
    assert p.take(DEPTH if topic == RGB else RGB, other) is None       # the frame was given (lost): its other part is old
    assert p.rejected == 1 and p.parts == {}


def test_a_truncated_or_mis_stepped_image_is_a_lost_frame():
    p = parts()
    short = rgb(50)
    short.data = short.data[:-3]
    assert "921597 bytes do not fit" in p.take(RGB, short)[3]
    wrong_step = rgb(100)
    wrong_step.step = 640 * 3 + 2
    assert "step 1922" in p.take(RGB, wrong_step)[3]


def test_the_first_part_of_a_frame_decides():
    """A good colour image then a bad copy of it: the good one stays; the frame completes with the depth."""
    p = parts()
    assert p.take(RGB, rgb(50, value=7)) is None
    frame = p.take(RGB, rgb(50, 320, 240))
    assert frame[:3] == (50, None, None)           # a bad part completes the frame lost even after a good one
    p = parts()
    assert p.take(RGB, rgb(50, value=7)) is None and p.take(RGB, rgb(50, value=9)) is None
    assert p.take(DEPTH, depth(50))[1][0, 0, 0] == 7


@pytest.mark.parametrize("step, why", [
    (49, "stamp of step 49 is not a frame step (one every 50 steps)"),
    (250, "stamp of step 250 is 150 steps ahead of the newest joint state (step 100; at most 2 frames ahead)"),
    (10**9, "ahead of the newest joint state"),
])
def test_an_image_stamped_off_the_frames_or_far_ahead_is_refused_and_changes_nothing(step, why):
    p = parts(newest=100)
    with pytest.raises(ValueError, match=why.replace("(", r"\(").replace(")", r"\)")):
        p.take(RGB, rgb(step))
    assert p.parts == {} and p.given == -1 and p.rejected == 1
    assert p.take(RGB, rgb(200)) is None and p.take(DEPTH, depth(200))[0] == 200     # 2 frames ahead: fine


def test_a_stamp_that_is_no_step_is_refused():
    p = parts()
    msg = rgb(50)
    msg.header.stamp.nanosec += 1
    with pytest.raises(ValueError, match="is not a step of 1000 Hz"):
        p.take(RGB, msg)


def test_an_image_stamped_in_the_past_is_ignored():
    p = parts(newest=10_000)
    assert p.take(RGB, rgb(10_000)) is None and p.take(DEPTH, depth(10_000))[0] == 10_000
    for step in (0, 50, 9_950, 10_000):
        assert p.take(RGB, rgb(step, 320, 240)) is None         # before the given frame: nothing happens
    assert p.old == 4 and p.parts == {} and p.given == 10_000


def test_the_buffer_of_incomplete_frames_is_bounded_whatever_the_stamps():
    """Before any joint state every stamp is placeable: at most PENDING incomplete frames are kept,
    the oldest ones — the camera's next frames win over images stamped far ahead."""
    from hydro_vision.servo import FrameParts
    p = parts(newest=-1)
    refused = 0
    for i in range(1, 1001):
        try:
            p.take(RGB, rgb(i * 10**6 * EVERY))
        except ValueError as exc:
            assert "older frames are still incomplete" in str(exc)
            refused += 1
    assert len(p.parts) == FrameParts.PENDING and refused == 1000 - FrameParts.PENDING
    assert p.take(RGB, rgb(50)) is None and len(p.parts) == FrameParts.PENDING     # an older one: the newest goes
    assert max(p.parts) == 3 * 10**6 * EVERY
    assert p.take(DEPTH, depth(50))[0] == 50 and p.parts.keys() == {10**6 * EVERY, 2 * 10**6 * EVERY, 3 * 10**6 * EVERY}


def test_a_dropped_frame_note_completes_the_frame_lost():
    p = parts()
    assert p.take(RGB, rgb(50)) is None
    note = array_message(CAMERA_FRAME, [1.0, 0.0], stamp=(50, 0.05))
    assert p.take(NOTE, note) == (50, None, None, "frame of step 50 dropped by the camera")
    assert p.take(NOTE, array_message(CAMERA_FRAME, [2.0, 1.0], stamp=(100, 0.1))) is None    # sent: nothing


def test_camera_info_sets_the_size_and_refuses_a_bad_one():
    from hydro_dynamics.eye_in_hand import load_vision_config
    from hydro_vision.servo import VisualServo
    servo = VisualServo(load_vision_config("pbvs_arm5"), "bspline", RATE)
    K = servo.estimator.K.ravel().tolist()
    assert servo.parts.size == SIZE
    assert servo.camera_info(SimpleNamespace(width=640, height=480, k=K)) is None        # as configured
    assert servo.camera_info(SimpleNamespace(width=320, height=240, k=K)) == "camera_info: images 320×240"
    assert servo.parts.size == (320, 240)
    for bad in (SimpleNamespace(width=0, height=240, k=K), SimpleNamespace(width=640, height=480, k=[0.0] * 9),
                SimpleNamespace(width=640, height=480, k=[np.nan] * 9)):
        with pytest.raises(ValueError):
            servo.camera_info(bad)
    assert servo.parts.size == (320, 240)


@pytest.fixture(scope="module")
def view():
    """The servo, a rendered frame of the target seen from the start pose, and the true target."""
    from hydro_sim.camera import CameraRig
    from hydro_studies.pbvs_runs import Vision, start_pose
    from hydro_vision.servo import VisualServo
    vision = Vision.build("pbvs_arm5", "static")
    q0 = start_pose(vision)
    truth, frame = CameraRig(vision.config, vision.robot, RATE, "static").render(0, q0)
    return vision, q0, np.asarray(truth), frame, VisualServo


def test_a_rejected_frame_is_a_lost_marker_and_a_good_one_finds_the_target(view):
    vision, q0, truth, frame, VisualServo = view
    servo = VisualServo(vision.config, "bspline", RATE)
    servo.begin(0, q0)
    for step in range(0, 3 * EVERY + 1):
        servo.keep_q((step, step / RATE, q0))
    # the consistent half-size image of the same view: what the node used to accept
    half = image_message(np.ascontiguousarray(frame.rgb[::2, ::2]), "rgb8")
    found = servo.estimator.detect(frame.rgb[::2, ::2], frame.depth[::2, ::2])
    wrong = np.linalg.norm(servo.eye.base_T_camera(q0)[:3, :3] @ found.position + servo.eye.base_T_camera(q0)[:3, 3] - truth)
    assert wrong > 0.1                      # the half-size view read with the full-size K: ~0.17 m off
    lost = servo.parts.take(RGB, stamped(half, 50))
    _, used = servo.on_step(50, lost, due=False)
    assert used == (50, None) and servo.lost == 1 and "320×240 rgb8" in servo.last_reason
    assert servo.parts.take(RGB, stamped(image_message(frame.rgb, "rgb8"), 100)) is None
    good = servo.parts.take(DEPTH, stamped(image_message(frame.depth, "32FC1"), 100))
    _, (step, position) = servo.on_step(100, good, due=False)
    assert step == 100 and np.linalg.norm(position - truth) < 1e-3
    assert servo.stats()["images rejected"] == 1
