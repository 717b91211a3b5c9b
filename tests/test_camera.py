"""The simulated eye-in-hand RGB-D camera (seed 003 eq. 3–4, §5): its pose on pbvs_arm5 against an
independent D-H product of the YAML's table, the target motions of eq. 49–50, and the renderer
(hydro_sim.camera) against cv2.projectPoints, the analytic plane depth and its options."""
import numpy as np
import pytest
import yaml

import cv2
from hydro_common.paths import robots_directory
from hydro_dynamics.eye_in_hand import (EyeInHand, base_T_marker, load_vision_config, marker_corners,
                                        rotation_vector, transform)
from hydro_dynamics.robot import load_robot
from hydro_dynamics.target_motion import make_target
from hydro_common.errors import ModelError
from hydro_sim.camera import BLACK, FLOOR, WHITE, RgbdCamera

CFG = load_vision_config("pbvs_arm5")
ROBOT = load_robot("pbvs_arm5")
EYE = EyeInHand.from_config(CFG, ROBOT)


def dh(theta, d, a, alpha):
    """Standard D-H link transform Rz(θ)·Tz(d)·Tx(a)·Rx(α), written out."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0, sa, ca, d], [0, 0, 0, 1]])


def dh_frame(q, rows):
    """The product of the first ``rows`` D-H transforms of config/robots/pbvs_arm5.yaml."""
    table = yaml.safe_load((robots_directory() / "pbvs_arm5.yaml").read_text())["kinematics"]["dh"]
    T = np.eye(4)
    for i in range(rows):
        theta = table["direction"][i] * q[i] + table["theta_offset"][i]
        T = T @ dh(theta, table["d"][i], table["a"][i], table["alpha"][i])
    return T


def look_at(target, height, tilt=(0.0, 0.0, 0.0), offset=(0.0, 0.0)):
    """A camera pose height above the target, optical axis down, then turned by a rotation vector
    ``tilt`` (camera frame) and shifted horizontally by ``offset``."""
    R = np.diag([1.0, -1.0, -1.0]) @ rotation_vector(tilt)
    return transform(R, np.asarray(target) + np.r_[offset[0], offset[1], height])


def camera(**options):
    return RgbdCamera(EYE, CFG.marker, CFG.camera.model_copy(update=options))


TARGET = np.array([0.10, 0.70, -0.70])


# -- the camera on the arm (eq. 3–4) ------------------------------------------------------------------------
def test_frame4_is_the_dh_frame_4_its_z_axis_points_the_gripper_and_the_camera_follows_eq4():
    rng = np.random.default_rng(12)
    a4 = yaml.safe_load((robots_directory() / "pbvs_arm5.yaml").read_text())["kinematics"]["dh"]["d"][4]
    for _ in range(25):
        q = rng.uniform(ROBOT.model.lowerPositionLimit, ROBOT.model.upperPositionLimit)
        frame4 = EYE.base_T_frame4(q)
        assert np.allclose(frame4, dh_frame(q, 4), rtol=0, atol=1e-13)          # observed 5.6e-16
        ee = ROBOT.ee_pose(q)
        # the end frame's origin is a4 along frame 4's z: z is the gripper's pointing direction
        assert np.allclose(frame4 @ [0, 0, a4, 1], ee[:, 3], rtol=0, atol=1e-13)
        assert np.allclose(frame4[:3, 2], ee[:3, 2], rtol=0, atol=1e-13)
        # frame 4 does not move with the gripper roll q5
        q5 = q.copy()
        q5[4] += 1.0
        assert np.allclose(EYE.base_T_frame4(q5), frame4, rtol=0, atol=1e-15)
        # eq. 4: base_T_camera = (Π_{i=0..3} ⁱT_i+1) · ⁴T_camera, ⁴T_camera = translation (d_cam, 0, h_cam)
        mount = np.eye(4)
        mount[:3, 3] = [CFG.camera.d_cam, 0.0, CFG.camera.h_cam]
        assert np.allclose(EYE.base_T_camera(q), dh_frame(q, 4) @ mount, rtol=0, atol=1e-13)


def test_intrinsics_are_the_configs():
    c = CFG.camera
    assert EYE.K.tolist() == [[c.fx, 0.0, c.cx], [0.0, c.fy, c.cy], [0.0, 0.0, 1.0]]
    assert (EYE.width, EYE.height) == (640, 480)


def test_calibration_errors_have_the_seeds_magnitudes():
    """§5.3: joint offsets −3°, −10°, 17°, −17°; camera pose error 10 mm and 10°."""
    wrong = EyeInHand.from_config(CFG, ROBOT, calibration_error=True)
    q = np.array([0.2, 0.4, -1.1, -0.9, 0.3])
    offsets = np.radians([-3.0, -10.0, 17.0, -17.0, 0.0])
    assert np.allclose(wrong.base_T_frame4(q), EYE.base_T_frame4(q + offsets), rtol=0, atol=1e-14)
    # the camera in frame 4: 10 mm and 10° from the true mount
    err = np.linalg.solve(EYE.frame4_T_camera, wrong.frame4_T_camera)
    assert np.linalg.norm(err[:3, 3]) == pytest.approx(0.010, abs=1e-12)
    angle = np.degrees(np.arccos((np.trace(err[:3, :3]) - 1.0) / 2.0))
    assert angle == pytest.approx(10.0, abs=1e-9)
    with pytest.raises(ModelError, match="joint_offsets"):
        EyeInHand(CFG.camera, ROBOT, joint_offsets=[0.0] * 6)


def test_bad_vision_config_names_the_key(tmp_path):
    from hydro_dynamics.eye_in_hand import vision_config_path
    data = yaml.safe_load(vision_config_path("pbvs_arm5").read_text())
    data["camera"]["fx"] = -1.0
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ModelError, match=r"camera\.fx"):
        load_vision_config(path)
    with pytest.raises(ModelError, match="no file"):
        load_vision_config("no_such_robot")
    with pytest.raises(ModelError, match=r"target\.motion"):
        load_vision_config("pbvs_arm5", {"target": {"motion": "wc3"}})


# -- target motions (eq. 49–50) ----------------------------------------------------------------------------
def test_wc1_is_eq49_as_printed_and_jumps_at_10_s():
    wc1 = make_target(CFG.target, "wc1")
    for t in np.linspace(0.0, 10.0, 41):
        mm = [100 + 50 * np.cos(0.2 * np.pi * t), 650 + 50 * np.sin(0.2 * np.pi * t), -700]
        assert np.allclose(wc1(t) * 1e3, mm, rtol=0, atol=1e-9)
    for t in (10.001, 15.0, 20.0):
        assert np.allclose(wc1(t) * 1e3, [100, 700, -700], rtol=0, atol=1e-9)
    # the seed's rest point is not where its circle ends: a 70.7 mm jump at t = 10 s
    assert np.linalg.norm(wc1(10.0 + 1e-9) - wc1(10.0)) * 1e3 == pytest.approx(50 * np.sqrt(2), abs=1e-5)
    # the continuous reading (sin and cos exchanged) ends on the rest point
    cont = make_target(CFG.target, "wc1_continuous")
    assert np.allclose(cont(10.0), [0.10, 0.70, -0.70], atol=1e-12)
    assert np.allclose(cont(12.0), [0.10, 0.70, -0.70], atol=1e-12)
    steps = np.diff([cont(t) for t in np.arange(0.0, 20.0, 0.001)], axis=0)
    assert np.max(np.linalg.norm(steps, axis=1)) < 0.05 * 0.2 * np.pi * 0.001 * 1.001   # speed ≤ rω


def test_wc2_is_eq50_two_turns_with_bounded_deterministic_noise():
    wc2 = make_target(CFG.target, "wc2")
    ts = np.arange(0.0, 20.0, 0.01)
    p = np.array([wc2(t) for t in ts])
    circle = np.c_[0.10 + 0.05 * np.cos(0.2 * np.pi * ts), 0.65 + 0.05 * np.sin(0.2 * np.pi * ts), -0.70 * np.ones_like(ts)]
    n = p - circle
    assert np.all(np.abs(n[:, :2]) <= 0.001) and np.all(n[:, 2] == 0.0)
    assert np.std(n[:, 0]) > 0.0004                              # uniform on ±1 mm: σ = 0.58 mm
    # deterministic: a new motion with the same seed gives the same positions, in any order of t
    again = make_target(CFG.target, "wc2")
    assert all(np.array_equal(again(t), wc2(t)) for t in ts[::-7])
    # piecewise constant over a camera frame
    assert np.array_equal(wc2(0.051) - wc2.circle(0.051), wc2(0.099) - wc2.circle(0.099))
    # two turns in 20 s (0.2π rad/s)
    assert np.allclose(wc2.circle(20.0), wc2.circle(0.0), atol=1e-12)
    assert np.allclose(wc2.circle(5.0), [0.05, 0.65, -0.70], atol=1e-12)
    static = make_target(CFG.target, "static")
    assert np.array_equal(static(3.0), np.array([0.10, 0.70, -0.70]))


# -- the renderer ------------------------------------------------------------------------------------------
def test_frontal_view_puts_the_edges_exactly_where_the_pinhole_does():
    """Camera 0.5 m above the marker, axes aligned: along the centre row, the black square's left and
    right edges measured by their coverage (an edge from level A to B at e gives pixels j…b the
    fractions (I − A)/(B − A) summing to b + ½ − e, for any anti-aliasing kernel as wide as a pixel)
    are where the pinhole puts them, u = cx − fx·(dx ∓ s/2)/0.5 for a camera shifted by dx."""
    cam = camera()
    for dx in (0.0, 0.0123, -0.031, 0.0771):
        f = cam.render_pose(look_at(TARGET, 0.5, offset=(dx, 0.0)), base_T_marker(TARGET))
        row = f.rgb[240, :, 0].astype(float)
        u_marker = CFG.camera.cx - CFG.camera.fx * dx / 0.5   # the camera moved +x: the marker moves −u
        half = CFG.camera.fx * CFG.marker.size / 2 / 0.5
        for edge, inside_right in ((u_marker - half, True), (u_marker + half, False)):
            k = int(round(edge))
            j = np.arange(k - 4, k + 5)
            a_level, b_level = (WHITE, BLACK) if inside_right else (BLACK, WHITE)
            frac = (row[j] - a_level) / (b_level - a_level)
            assert frac[0] == pytest.approx(0, abs=1e-9) and frac[-1] == pytest.approx(1, abs=1e-9)
            measured = j[-1] + 0.5 - frac.sum()
            assert measured == pytest.approx(edge, abs=0.03)            # observed ≤ 0.0028 px
        assert row[int(u_marker - half) + 3] == BLACK                   # inside the black border
        assert row[5] == FLOOR


def test_rendered_corners_coincide_with_projectpoints():
    """Over random views 0.3–0.9 m, tilted up to 20°, the corners measured in the image (ArUco, with
    the edge line fit of hydro_vision.marker) are cv2.projectPoints of the 3-D corners."""
    from hydro_vision.marker import MarkerEstimator
    est = MarkerEstimator(EYE.K, CFG.marker)
    cam = camera()
    rng = np.random.default_rng(3)
    errors = []
    while len(errors) < 60:
        f = cam.render_pose(look_at(TARGET, rng.uniform(0.3, 0.9), rng.uniform(-0.35, 0.35, 3),
                                    rng.uniform(-0.08, 0.08, 2)), base_T_marker(TARGET, rng.uniform(-3, 3)))
        R, t = f.camera_T_marker[:3, :3], f.camera_T_marker[:3, 3]
        ref, _ = cv2.projectPoints(marker_corners(CFG.marker.size), cv2.Rodrigues(R)[0], t, EYE.K, None)
        ref = ref.reshape(4, 2)
        if not np.all((ref > 4) & (ref < [636, 476])):
            continue
        r = est.detect(f.rgb)
        assert r.found, r.reason
        errors.append(np.abs(r.corners - ref).max())
    assert np.max(errors) < 0.5                 # observed 0.12 px
    assert np.median(errors) < 0.1              # observed 0.016 px


def test_depth_is_the_z_depth_of_the_floor_plane():
    """Every sampled pixel's depth, back-projected (p = d·K⁻¹[u, v, 1]) and carried to the base frame,
    lies on the plane z = target height; 0 outside the depth range and where no floor is seen."""
    cam = camera()
    rng = np.random.default_rng(8)
    for _ in range(5):
        pose = look_at(TARGET, rng.uniform(0.3, 1.5), rng.uniform(-0.6, 0.6, 3))
        f = cam.render_pose(pose, base_T_marker(TARGET))
        assert f.depth.dtype == np.float32 and f.depth.shape == (480, 640)
        u, v = rng.integers(0, 640, 200), rng.integers(0, 480, 200)
        d = f.depth[v, u].astype(float)
        assert np.all(d > 0)
        p_cam = (np.linalg.inv(EYE.K) @ np.c_[u, v, np.ones_like(u)].T) * d
        p_base = pose[:3, :3] @ p_cam + pose[:3, 3:4]
        assert np.allclose(p_base[2], TARGET[2], rtol=0, atol=1e-6 * d.max())   # float32: observed 1.0e-7·d
    # far above: beyond the 4 m range, no return
    assert np.all(cam.render_pose(look_at(TARGET, 4.5), base_T_marker(TARGET)).depth == 0)
    # looking at the horizon: the sky has no return, the floor does
    f = cam.render_pose(look_at(TARGET, 0.5, (np.pi / 2 - 0.1, 0.0, 0.0)), base_T_marker(TARGET))
    assert np.all(f.depth[:50] == 0) and np.all(f.depth[-50:] > 0)
    assert np.all(f.depth[f.depth > 0] <= 4.0) and np.all(f.depth[f.depth > 0] >= 0.1)


def test_marker_out_of_view_behind_or_from_below_is_not_drawn():
    cam = camera()
    aside = cam.render_pose(look_at(TARGET, 0.5, offset=(1.0, 0.0)), base_T_marker(TARGET))
    assert np.all(np.isin(aside.rgb, [FLOOR]))
    up = transform(np.diag([1.0, 1.0, 1.0]), TARGET + [0, 0, 0.5])    # looking up, 0.5 m above
    assert cam.render_pose(up, base_T_marker(TARGET)).corners is None
    below = look_at(TARGET, -0.5) @ transform(np.diag([1.0, -1.0, -1.0]))  # under the floor, looking up at it
    f = cam.render_pose(below, base_T_marker(TARGET))
    assert f.corners is None and not np.any(f.rgb == BLACK)


def test_dropped_frames_are_deterministic_and_at_the_configured_rate():
    cam = camera(drop_probability=0.3, seed=5)
    drops = np.array([cam.dropped(i) for i in range(2000)])
    assert abs(drops.mean() - 0.3) < 4 * np.sqrt(0.3 * 0.7 / 2000)       # binomial, 4σ
    assert np.array_equal(drops, [camera(drop_probability=0.3, seed=5).dropped(i) for i in range(2000)])
    assert not np.array_equal(drops, [camera(drop_probability=0.3, seed=6).dropped(i) for i in range(2000)])
    q = np.zeros(5)
    assert cam.render(q, TARGET, int(np.flatnonzero(drops)[0])) is None
    assert cam.render(q, TARGET, int(np.flatnonzero(~drops)[0])) is not None
    assert not any(camera().dropped(i) for i in range(500))
    assert all(camera(drop_probability=1.0).dropped(i) for i in range(500))


def test_noise_and_blur_options():
    pose, marker = look_at(TARGET, 0.5), base_T_marker(TARGET)
    clean = camera().render_pose(pose, marker)
    noisy = camera(pixel_noise=4.0, depth_noise=0.003).render_pose(pose, marker, index=7)
    floor = (clean.rgb[..., 0] == FLOOR)
    diff = noisy.rgb[..., 0].astype(float) - clean.rgb[..., 0]
    assert np.std(diff[floor]) == pytest.approx(np.sqrt(16 + 1 / 12), rel=0.03)   # σ, rounded: observed 0.2 % off
    assert abs(np.mean(diff[floor])) < 0.05
    assert np.array_equal(noisy.rgb[..., 0], noisy.rgb[..., 2])       # a grey scene: the same in R, G, B
    ddiff = noisy.depth.astype(float) - clean.depth
    assert np.std(ddiff) == pytest.approx(0.003, rel=0.03) and abs(np.mean(ddiff)) < 5e-5   # observed 0.003 %, −6e-6
    # the same frame index gives the same image; another index other noise
    again = camera(pixel_noise=4.0, depth_noise=0.003).render_pose(pose, marker, index=7)
    assert np.array_equal(again.rgb, noisy.rgb) and np.array_equal(again.depth, noisy.depth)
    other = camera(pixel_noise=4.0, depth_noise=0.003).render_pose(pose, marker, index=8)
    assert not np.array_equal(other.rgb, noisy.rgb)
    # blur widens the edges: the largest horizontal step falls from the full contrast
    blurred = camera(blur=1.5).render_pose(pose, marker)
    step = lambda img: np.abs(np.diff(img[..., 0].astype(float), axis=1)).max()
    assert step(clean.rgb) > 0.8 * (WHITE - BLACK) and step(blurred.rgb) < 0.4 * (WHITE - BLACK)   # observed 0.97, 0.27
