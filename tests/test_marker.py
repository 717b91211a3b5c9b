"""ArUco detection and the target position (hydro_vision.marker, seed 003 eq. 5–7): render → detect
round trips against the rendered ground truth, with and without noise; the "not found" results; the
z-depth form of eq. 5 against the seed's range form; the chain base_T_target = base_T_camera ·
camera_T_target (eq. 7) on the arm."""
import numpy as np
import pytest

from hydro_dynamics.eye_in_hand import EyeInHand, base_T_marker, load_vision_config, transform
from hydro_dynamics.robot import load_robot
from hydro_sim.camera import RgbdCamera
from hydro_vision.marker import MarkerEstimator, base_T_target, diagonal_intersection, point_from_depth

from test_camera import CFG, EYE, ROBOT, TARGET, camera, look_at

ESTIMATOR = MarkerEstimator(EYE.K, CFG.marker)


def views(cam, count, height=0.5, tilt=0.3, seed=1):
    """Frames of random views ``height`` above the marker (tilted up to ``tilt`` rad, shifted up to
    8 cm, marker turned at random) with the whole marker in the image."""
    rng = np.random.default_rng(seed)
    frames = []
    while len(frames) < count:
        f = cam.render_pose(look_at(TARGET, height, rng.uniform(-tilt, tilt, 3), rng.uniform(-0.08, 0.08, 2)),
                            base_T_marker(TARGET, rng.uniform(-np.pi, np.pi)), index=len(frames))
        if f.corners is not None and np.all((f.corners > 8) & (f.corners < [632, 472])):
            frames.append(f)
    return frames


def errors(frames, estimator=ESTIMATOR):
    """(PnP position errors, depth-based position errors), m, against camera_T_marker's translation."""
    pnp, depth = [], []
    for f in frames:
        r = estimator.detect(f.rgb, f.depth)
        assert r.found, r.reason
        truth = f.camera_T_marker[:3, 3]
        pnp.append(np.linalg.norm(r.pnp_position - truth))
        depth.append(np.linalg.norm(r.position - truth))
    return np.array(pnp), np.array(depth)


def test_round_trip_at_half_a_metre_is_well_below_a_millimetre():
    frames = views(camera(), 80)
    pnp, depth = errors(frames)
    # the goal is ≤ 1 mm median
    assert np.median(pnp) < 0.4e-3 and np.max(pnp) < 3e-3        # observed 0.036 mm, 0.31 mm
    assert np.median(depth) < 0.4e-3 and np.max(depth) < 1.5e-3   # observed 0.041 mm, 0.13 mm
    # the PnP orientation too (the seed uses only the position): the marker's normal
    normal = [ESTIMATOR.detect(f.rgb).camera_T_marker[:3, 2] @ f.camera_T_marker[:3, 2] for f in frames]
    angles = np.degrees(np.arccos(np.minimum(normal, 1.0)))
    assert np.median(angles) < 1.0 and np.max(angles) < 10.0      # observed 0.10°, 1.7° (near-frontal views)


def test_opencv_subpix_alone_is_biased_and_the_line_fit_removes_it():
    frames = views(camera(), 40, seed=2)
    subpix = MarkerEstimator(EYE.K, CFG.marker, refine="subpix")
    bias = [np.abs(subpix.detect(f.rgb).corners - f.corners).max() for f in frames]
    fit = [np.abs(ESTIMATOR.detect(f.rgb).corners - f.corners).max() for f in frames]
    assert np.median(bias) > 0.1                 # observed 0.20 px: CORNER_REFINE_SUBPIX alone
    assert np.median(fit) < 0.1                  # observed 0.017 px


def test_round_trip_with_noise_and_blur():
    """Pixel noise σ 4 grey levels, blur σ 1 px, depth noise σ 2 mm: still about a millimetre."""
    cam = camera(pixel_noise=4.0, blur=1.0, depth_noise=0.002, seed=4)
    pnp, depth = errors(views(cam, 60, seed=3))
    assert np.median(pnp) < 0.4e-3 and np.max(pnp) < 2e-3        # observed 0.037 mm, 0.20 mm
    # the depth median of 25 pixels of σ 2 mm: σ ≈ 1.25·2/5 = 0.5 mm; the goal is ≤ 1 mm median
    assert np.median(depth) < 1e-3 and np.max(depth) < 5e-3       # observed 0.26 mm, 0.91 mm


def test_not_found_results():
    cam = camera()
    aside = cam.render_pose(look_at(TARGET, 0.5, offset=(0.5, 0.0)), base_T_marker(TARGET))
    r = ESTIMATOR.detect(aside.rgb, aside.depth)
    assert not r.found and r.corners is None and r.position is None and r.pnp_position is None
    assert "marker 7 not seen" in r.reason
    # another marker of the dictionary in view: not ours
    other = RgbdCamera(EYE, CFG.marker.model_copy(update={"id": 3}))
    f = other.render_pose(look_at(TARGET, 0.5), base_T_marker(TARGET))
    r = ESTIMATOR.detect(f.rgb, f.depth)
    assert not r.found and r.others == [3] and "saw [3]" in r.reason
    # found, but no depth at its centre (beyond the range): the PnP pose without the depth position
    far = camera(depth_range=[0.1, 0.4]).render_pose(look_at(TARGET, 0.5), base_T_marker(TARGET))
    r = ESTIMATOR.detect(far.rgb, far.depth)
    assert r.found and r.position is None and r.depth is None and "no valid depth" in r.reason
    assert np.linalg.norm(r.pnp_position - far.camera_T_marker[:3, 3]) < 1e-3
    # an image without depth: the pose only
    assert ESTIMATOR.detect(far.rgb).position is None


def test_eq5_z_depth_against_the_seeds_range_form():
    """For a z-depth d, p = d·K⁻¹[u, v, 1]; the seed's d·K⁻¹[u, v, 1]/‖K⁻¹[u, v, 1]‖ is the point only
    when d is the range along the ray — with a z-depth it falls short by cos(angle off axis)."""
    K_inv = np.linalg.inv(EYE.K)
    p = np.array([0.21, -0.13, 0.6])                          # a point in the camera frame
    u, v, _ = EYE.K @ p / p[2]
    assert np.allclose(point_from_depth(K_inv, u, v, p[2], "z"), p, atol=1e-15)
    assert np.allclose(point_from_depth(K_inv, u, v, np.linalg.norm(p), "range"), p, atol=1e-15)
    short = point_from_depth(K_inv, u, v, p[2], "range")      # the seed's form fed a z-depth
    assert np.linalg.norm(short) == pytest.approx(p[2])
    corner = point_from_depth(K_inv, 0.0, 0.0, 1.0, "range")  # at the image corner: 16 % short in z
    assert 1.0 - corner[2] == pytest.approx(0.16, abs=0.01)
    with pytest.raises(ValueError):
        point_from_depth(K_inv, u, v, 1.0, "ray")


def test_diagonal_intersection_is_the_projected_centre():
    f = views(camera(), 1, tilt=0.5, seed=5)[0]
    centre = EYE.project(f.camera_T_marker[:3, 3])[0]
    assert np.allclose(diagonal_intersection(f.corners), centre, atol=1e-9)   # observed 6e-14 px
    assert np.linalg.norm(f.corners.mean(axis=0) - centre) > 1.0   # the corners' mean is not: 2.8 px off


def test_eq7_chain_on_the_arm_recovers_the_target_in_the_base_frame():
    """Render from the arm's pose q (camera pointed down by q2 + q3 + q4 ≈ −π/2), detect, and
    base_T_target = base_T_camera(q) · camera_T_target gives the target within a millimetre; with
    the seed's calibration errors in the estimator's model, it is off by about 15 cm."""
    cam = RgbdCamera(EYE, CFG.marker)
    wrong = EyeInHand.from_config(CFG, ROBOT, calibration_error=True)
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = np.array([rng.uniform(-0.5, 0.5), rng.uniform(0.2, 0.6), rng.uniform(-1.6, -1.0), 0.0, rng.uniform(-1, 1)])
        q[3] = -np.pi / 2 - q[1] - q[2] + rng.uniform(-0.15, 0.15)
        pose = EYE.base_T_camera(q)
        target = pose[:3, 3] + 0.5 * pose[:3, 2] / -pose[2, 2]   # 0.5 m below, along the optical axis
        f = cam.render(q, target)
        r = ESTIMATOR.detect(f.rgb, f.depth)
        assert r.found, r.reason
        for estimate in (r.position, r.pnp_position):     # observed ≤ 0.21 mm
            assert np.linalg.norm(base_T_target(EYE.base_T_camera(q), estimate)[:3, 3] - target) < 2e-3
        assert np.linalg.norm(base_T_target(pose, r.camera_T_marker)[:3, 3] - target) < 2e-3
        off = base_T_target(wrong.base_T_camera(q), r.position)[:3, 3] - target
        assert np.linalg.norm(off) > 0.05                 # observed 143–162 mm


def test_bad_estimator_arguments():
    with pytest.raises(ValueError, match="refine"):
        MarkerEstimator(EYE.K, CFG.marker, refine="apriltag")
    with pytest.raises(ValueError, match="depth_window"):
        MarkerEstimator(EYE.K, CFG.marker, depth_window=4)
    with pytest.raises(ValueError, match="K"):
        MarkerEstimator(np.eye(2), CFG.marker)
    with pytest.raises(ValueError, match="dictionary"):
        MarkerEstimator(EYE.K, CFG.marker.model_copy(update={"dictionary": "DICT_9X9_1"}))
