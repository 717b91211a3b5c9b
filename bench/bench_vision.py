#!/usr/bin/env python3
"""Vision benchmark (issue 12): the simulated eye-in-hand RGB-D camera and the ArUco target estimate
on pbvs_arm5's 640×480 camera (config/vision/pbvs_arm5.yaml).

* render time per frame (hydro_sim.camera), with the options off and on;
* the in-process closed-loop budget: the pbvs_arm5 plant at 1 kHz with a render every 50 steps
  (the planner and controller come on top; goal of the loop: ≥ 5× real time);
* detection + pose (hydro_vision.marker) frames per second (goal ≥ 100 Hz; the seed ran 20 Hz);
* the position error against the rendered ground truth at 0.5 m over random views (goal ≤ 1 mm
  median), for the PnP pose and for the seed's depth + pixel-ray position, clean and noisy;
* camera_node's time per frame (stamp read, render, messages, publish) with a subscriber process
  receiving the images over DDS.

Prints, asserts nothing.    .venv/bin/python bench/bench_vision.py [--views 200]
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

import numpy as np

from hydro_dynamics.eye_in_hand import EyeInHand, base_T_marker, load_vision_config, rotation_vector, transform
from hydro_dynamics.robot import load_robot
from hydro_sim.camera import RgbdCamera
from hydro_vision.marker import MarkerEstimator

CFG = load_vision_config("pbvs_arm5")
ROBOT = load_robot("pbvs_arm5")
EYE = EyeInHand(CFG.camera, ROBOT)
TARGET = np.array(CFG.target.static_position)
Q = np.array([0.1, 0.45, -1.3, -np.pi / 2 + 0.85, 0.2])          # looking down, ≈ 0.6 m above the floor
NOISY = dict(pixel_noise=4.0, blur=1.0, depth_noise=0.002)


def camera(**options):
    return RgbdCamera(EYE, CFG.marker, CFG.camera.model_copy(update=options))


def views(cam, count, height=0.5, seed=1):
    """Frames of random views ``height`` above the marker (tilted ≤ 0.3 rad, shifted ≤ 8 cm, the
    marker turned at random), the whole marker in the image."""
    rng = np.random.default_rng(seed)
    frames = []
    while len(frames) < count:
        R = np.diag([1.0, -1.0, -1.0]) @ rotation_vector(rng.uniform(-0.3, 0.3, 3))
        pose = transform(R, TARGET + np.r_[rng.uniform(-0.08, 0.08, 2), height])
        f = cam.render_pose(pose, base_T_marker(TARGET, rng.uniform(-np.pi, np.pi)), index=len(frames))
        if f.corners is not None and np.all((f.corners > 8) & (f.corners < [632, 472])):
            frames.append(f)
    return frames


def per_call(fn, n, repeats=3):
    """Median over ``repeats`` of the mean time (s) of n calls."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(n):
            fn(i)
        out.append((time.perf_counter() - t0) / n)
    return statistics.median(out)


def bench_render():
    print("\n## Render, 640×480 (hydro_sim.camera, median of 3 × 200 frames)\n")
    print("| options | ms per frame |")
    print("|---|---:|")
    target = TARGET
    for label, opts in (("none (default)", {}), ("pixel noise σ 4, blur σ 1 px, depth noise σ 2 mm", NOISY),
                        ("drop probability 0.2", dict(drop_probability=0.2))):
        cam = camera(**opts)
        assert cam.render(Q, target, 0) is not None or opts
        print(f"| {label} | {1e3 * per_call(lambda i: cam.render(Q, target, i), 200):.2f} |")


def bench_loop():
    from hydro_sim.plant import load_plant
    plant = load_plant("pbvs_arm5", dt=1e-3)
    cam = camera()
    n = len(plant.hyd.specs)
    for _ in range(20):
        plant.step(np.zeros(n))
    steps = 2000

    def run(render):
        t0 = time.perf_counter()
        for k in range(steps):
            plant.step(0.3 * np.sin(2 * np.pi * 0.5 * plant.t + np.arange(n)))
            if render and k % 50 == 0:
                cam.render(plant.y[:plant.n_mech], TARGET, k // 50)   # q: the first n_mech states
        return steps * 1e-3 / (time.perf_counter() - t0)

    alone = statistics.median(run(False) for _ in range(3))
    both = statistics.median(run(True) for _ in range(3))
    print("\n## In-process budget: pbvs_arm5 plant at 1 kHz, a 640×480 render every 50 steps (20 Hz)\n")
    print("| loop | real-time factor |")
    print("|---|---:|")
    print(f"| plant alone | {alone:.1f}× |")
    print(f"| plant + camera | {both:.1f}× |")


def bench_detection(count):
    print(f"\n## Detection + pose (hydro_vision.marker) and the error at 0.5 m, {count} random views\n")
    print("| images | refinement | detect + pose, Hz | PnP error median / max, mm | depth + ray error median / max, mm |")
    print("|---|---|---:|---:|---:|")
    for label, opts, seed in (("clean", {}, 1), ("σ 4 grey, blur σ 1 px, depth σ 2 mm", dict(NOISY, seed=4), 3)):
        frames = views(camera(**opts), count, seed=seed)
        for refine in ("lines", "subpix"):
            est = MarkerEstimator(EYE.K, CFG.marker, refine=refine)
            results = [est.detect(f.rgb, f.depth) for f in frames]
            missed = sum(not r.found for r in results)
            pnp = [np.linalg.norm(r.pnp_position - f.camera_T_marker[:3, 3]) for r, f in zip(results, frames) if r.found]
            dep = [np.linalg.norm(r.position - f.camera_T_marker[:3, 3]) for r, f in zip(results, frames)
                   if r.found and r.position is not None]
            dt = per_call(lambda i: est.detect(frames[i % len(frames)].rgb, frames[i % len(frames)].depth), len(frames))
            miss = f" ({missed} missed)" if missed else ""
            print(f"| {label}{miss} | {refine} | {1 / dt:.0f} | {1e3 * np.median(pnp):.3f} / {1e3 * np.max(pnp):.3f} | "
                  f"{1e3 * np.median(dep):.3f} / {1e3 * np.max(dep):.3f} |")


SUBSCRIBER = r"""
import sys, rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
rclpy.init()
node = Node("bench_vision_subscriber")
count = [0]
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
node.create_subscription(Image, "camera/image_raw", lambda m: count.__setitem__(0, count[0] + 1), qos)
node.create_subscription(Image, "camera/depth/image_raw", lambda m: None, qos)
print("ready", flush=True)
try:
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)
        if count[0]:
            print(count[0], flush=True)
except (KeyboardInterrupt, Exception):     # SIGTERM: rclpy's handler shuts the context down
    pass
"""


def bench_node(frames=100):
    """camera_node in this process (its own context and domain), a subscriber in another."""
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    domain = 1 + (os.getpid() * 23) % 100
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    sub = subprocess.Popen([sys.executable, "-c", SUBSCRIBER], env=env, stdout=subprocess.PIPE, text=True)
    try:
        sub.stdout.readline()
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        from hydro_sim.camera_node import CameraNode
        node = CameraNode(context=context)
        end = time.monotonic() + 20
        while node.pub_rgb.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.5)
        msg = JointState(name=list(ROBOT.joint_names), position=Q.tolist())
        raws = []
        for i in range(frames):
            sec, nsec = divmod(i * 50 * 1_000_000, 1_000_000_000)
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
            raws.append(serialize_message(msg))
        on_raw = node.host.callbacks["joint_states"]          # what the subscription calls
        on_raw(raws[0])
        times = []
        for raw in raws[1:]:
            t0 = time.perf_counter()
            on_raw(raw)
            times.append(time.perf_counter() - t0)
            time.sleep(0.01)                       # 100 frames/s: 5× the camera's 20 Hz
        # states between frames: raws[1] (step 50, sec 0) with nanosec of steps 51 … 98
        between = per_call(lambda i: on_raw(raws[1][:8] + ((51 + i % 48) * 1_000_000).to_bytes(4, "little")
                                                 + raws[1][12:]), 2000)
        values = node.rig.stats()
        node.destroy_node()
        rclpy.shutdown(context=context)
    finally:
        sub.terminate()
        out, _ = sub.communicate(timeout=10)
    received = [int(x) for x in out.split() if x.isdigit()]
    print("\n## camera_node per frame (in-process call, a subscriber process receiving the images over DDS)\n")
    print("| quantity | value |")
    print("|---|---:|")
    print(f"| frame (stamp, render, messages, publish), median / max | {1e3 * np.median(times):.2f} / "
          f"{1e3 * np.max(times):.2f} ms |")
    print(f"| of which render (mean) / messages + publish (mean) | {values['render ms (mean)']} / "
          f"{values['publish ms (mean)']} ms |")
    print(f"| a state between frames (stamp read only) | {1e6 * between:.1f} µs |")
    print(f"| images received by the subscriber | {received[-1] if received else 0} of {frames} |")


def bench_pbvs(frames=100):
    """What pbvs_node does per frame, without the transport: the two Image messages decoded
    (hydro_vision.servo.image_array), detection + the depth/ray position (eq. 5–7), one planner update and
    the N = 50 references up to the next frame written into Float64MultiArray messages."""
    from sensor_msgs.msg import Image

    from hydro_common.layout import REFERENCE
    from hydro_common.node import array_message
    from hydro_common.images import image_message
    from hydro_vision.marker import base_T_target
    from hydro_vision.pbvs import PbvsPlanner
    from hydro_vision.servo import image_array

    from hydro_studies.pbvs_runs import Vision, start_pose
    q = start_pose(Vision.build("pbvs_arm5", "static"))      # the PBVS runs' start: the target in view
    cam = camera()
    est = MarkerEstimator(EYE.K, CFG.marker)
    frame = cam.render(q, TARGET, 0)
    rgb_msg, depth_msg = image_message(frame.rgb, "rgb8", Image()), image_message(frame.depth, "32FC1", Image())
    plan = PbvsPlanner.from_config(CFG.model_dump(), q, 0.0, robot=ROBOT)
    times, msg = [], None
    for i in range(frames):
        tic = time.perf_counter()
        rgb, depth = image_array(rgb_msg, "rgb8", np.uint8, 3), image_array(depth_msg, "32FC1", np.float32, 1)
        found = est.detect(rgb, depth)
        p = base_T_target(EYE.base_T_camera(q), found.position)[:3, 3]
        plan.update_target(i * 0.05, p)
        for k in range(50):
            t = i * 0.05 + (k + 1) * 1e-3
            msg = array_message(REFERENCE, plan.reference(t), stamp=(i * 50 + k + 1, t), msg=msg)
        times.append(time.perf_counter() - tic)
    print("\n## pbvs_node per frame: image messages → detection → plan → the next 50 references (in process)\n")
    print("| quantity | value |")
    print("|---|---:|")
    print(f"| per frame, median / max | {1e3 * np.median(times):.2f} / {1e3 * np.max(times):.2f} ms |")
    print(f"| frames per second it can take | {1 / np.median(times):.0f} Hz (goal ≥ 100 Hz) |")


def bench_closed_loop(duration=4.0):
    """The whole in-process PBVS loop (hydro_studies.pbvs_runs.run_closed_loop): plant, camera,
    detection, planner, backstepping controller — the real-time factor and the share of vision."""
    from hydro_studies.pbvs_runs import run_closed_loop
    run_closed_loop("static", duration=0.2)                   # kernels compiled, caches warm
    log = run_closed_loop("static", duration=duration)
    print(f"\n## The in-process PBVS closed loop ({duration:g} s, static target)\n")
    print("| quantity | value |")
    print("|---|---:|")
    print(f"| real-time factor | {duration / log['wall_time']:.1f}× (goal ≥ 5×) |")
    print(f"| camera + detection share | {100 * log['vision_time'] / log['wall_time']:.0f} % |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--views", type=int, default=200)
    args = parser.parse_args()
    bench_render()
    bench_loop()
    bench_detection(args.views)
    bench_node()
    bench_pbvs()
    bench_closed_loop()


if __name__ == "__main__":
    main()
