"""Issue 12, the PBVS loop: camera → PBVS → backstepping controller → pbvs_arm5 plant, in process
(hydro_studies.pbvs_runs) and as four node processes in lockstep (hydro_bringup.pbvs_transport),
which must give the same log sample by sample — also when frames are dropped (the PBVS node's
frame timeout then stands for the in-process "no frame"); and the seed's planner comparison."""
import math

import numpy as np
import pytest

from hydro_bringup.pbvs_transport import run_pbvs_dds
from hydro_studies.pbvs_runs import jerk_by_differences, run_closed_loop, run_planner

pytestmark = pytest.mark.timeout(600)
KEYS = ("t", "q", "q_d", "volts", "p_a", "p_b", "estimate", "gripper", "goal", "distance")


@pytest.mark.dds
@pytest.mark.slow
@pytest.mark.parametrize("drop", [0.0, 0.4])
def test_dds_pbvs_loop_equals_the_in_process_loop(drop, tmp_path):
    overrides = {"camera": {"drop_probability": drop, "seed": 5}} if drop else None
    a = run_closed_loop("wc1_continuous", duration=0.4, overrides=overrides)
    b = run_pbvs_dds("wc1_continuous", duration=0.4, overrides=overrides, log_dir=tmp_path, timeout=300)
    for key in KEYS:
        assert a[key].shape == b[key].shape, key
        assert np.array_equal(a[key], b[key], equal_nan=True), (key, np.nanmax(np.abs(a[key] - b[key])))
    frames = a["estimate"][::50]
    lost = int(np.isnan(frames[:, 0]).sum())
    if drop:
        assert 1 <= lost < len(frames), lost              # some frames dropped (seeded), the loop went on
        assert "marker lost" in (tmp_path / "pbvs.log").read_text()
    else:
        assert lost == 0
    # the reference never jumps: per step, q_d moves by at most its velocity bound times dt
    q_d = a["q_d"][:, 0, :]
    assert np.max(np.abs(np.diff(q_d, axis=0))) < 2e-3          # rad per 1 ms step (observed 3e-4)


def test_static_target_is_reached_within_a_millimetre():
    """The seed's rig: a steady-state perturbation of about 1 mm; valves within ±10 V."""
    log = run_closed_loop("static", duration=4.0)
    t, d = log["t"], log["distance"]
    assert d[0] > 0.15                                           # it starts 0.2 m away
    last = t >= t[-1] - 1.0
    assert np.mean(d[last]) < 1e-3 and np.ptp(d[last]) < 1e-3   # observed 0.06 mm, ripple 0.03 mm
    assert np.max(np.abs(log["volts"])) < 10.0
    # the estimate of the static target agrees with the truth (depth + pixel ray, eq. 5–7)
    est = log["estimate"][~np.isnan(log["estimate"][:, 0])]
    assert np.max(np.linalg.norm(est - log["target"][0], axis=1)) < 1e-3       # observed 0.02 mm


def test_bspline_plan_is_smooth_where_the_baseline_is_not():
    """Seed 003 §5.3 (working condition I, shortened, no calibration errors): both planners track the
    circle and settle on the resting target, the B-spline plan's joint-1 jerk stays bounded while
    the eq.-48 baseline's (velocity steps at every frame) is orders of magnitude larger."""
    overrides = {"target": {"hold_time": 3.0}}
    runs = {p: run_planner(p, "wc1_continuous", 6.0, calibration_error=False, overrides=overrides)
            for p in ("bspline", "baseline")}
    jerk = {}
    for planner, run in runs.items():
        t = run["t"]
        assert np.mean(run["distance"][t >= 5.5]) < 1e-3, planner        # settled on the goal
        j = np.abs(jerk_by_differences(run["q_d"][:, 0, 0], 1e-3)) * 180 / math.pi
        jerk[planner] = np.nanmax(j[t >= 1.5])                               # after the approach
    assert jerk["bspline"] < 2000                              # °/s³ (observed ≈ 1000: the stop at 3 s)
    assert jerk["baseline"] > 100 * jerk["bspline"], jerk


@pytest.mark.slow
def test_the_planner_experiment_writes_its_metrics_table_and_plots(tmp_path):
    """hydro experiment pbvs-wc1 --short: every (speed limit, motion, calibration, planner) run in
    metrics.json with the issue's keys, the table and the seed's figures; the B-spline plan's jerk
    below the baseline's in every condition."""
    from hydro_studies.experiments import available
    runs = available()["pbvs-wc1"].run(tmp_path, short=True)
    assert len(runs) == 16
    for r in runs:
        assert {"planner", "max_jerk_deg_s3", "steady_error_mm", "dynamic_error_mm", "v_max"} <= r.keys()
    for r in runs:
        if r["planner"] == "bspline":
            twin = next(b for b in runs if b["planner"] == "baseline" and
                        all(b[k] == r[k] for k in ("v_max", "motion", "calibration_error")))
            assert r["max_jerk_tracking_deg_s3"] < twin["max_jerk_tracking_deg_s3"], (r, twin)
    assert (tmp_path / "table.md").is_file() and (tmp_path / "metrics.json").is_file()
    assert len(list(tmp_path.glob("*.png"))) == 8


@pytest.mark.dds
@pytest.mark.slow
def test_realtime_pbvs_loop_approaches_the_target(launch, ros):
    """Realtime (plant at 200 Hz on the wall clock, a frame every 10 steps): the PBVS node answers
    each state with the next reference and the backstepping controller drives the gripper towards
    its goal, 0.2 m away at the start."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from conftest import spin_until
    from hydro_studies.pbvs_runs import Vision, start_pose

    node, executor = ros
    vision = Vision.build("pbvs_arm5", "static")
    q0 = start_pose(vision)
    goal = vision.target.position(0.0) + np.asarray(vision.config.planner["goal_offset"])
    distances = []
    node.create_subscription(JointState, "joint_states",
                             lambda m: distances.append(np.linalg.norm(vision.robot.ee_pose(np.array(m.position))[:3, 3] - goal)),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    common = ("-p", "mode:=realtime", "-p", "rate:=200.0")
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", *common,
                   "-p", f"initial_positions:={[float(x) for x in q0]}")
    camera = launch("hydro_sim", "camera_node", "-p", "rate:=200.0", "-p", "motion:=static")
    pbvs = launch("hydro_vision", "pbvs_node", *common)
    ctrl = launch("hydro_control", "controller_node", "-p", "robot:=pbvs_arm5", "-p", "controller:=backstepping",
                  *common, "-p", "max_input_age:=0.2")
    logs = lambda: "".join(p.log()[-1500:] for p in (plant, camera, pbvs, ctrl))      # noqa: E731
    assert np.linalg.norm(vision.robot.ee_pose(q0)[:3, 3] - goal) > 0.15      # where it starts
    assert spin_until(executor, lambda: len(distances) > 50, 60), logs()
    assert spin_until(executor, lambda: distances[-1] < 0.005, 60), (distances[-1], logs())  # within 5 mm
    assert "Traceback" not in logs()


def test_jerk_by_differences_is_the_third_derivative():
    """The stencil against a closed form: q = t³ has q⃛ = 6 everywhere (exact for a cubic)."""
    dt = 1e-3
    t = np.arange(200) * dt
    j = jerk_by_differences(t**3, dt)
    assert np.all(np.isnan(j[[0, 1, -1]]))
    assert np.allclose(j[2:-1], 6.0, rtol=1e-6)                # observed 2e-9 (rounding of t³)
