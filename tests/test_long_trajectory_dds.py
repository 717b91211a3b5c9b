"""No callback stalls the loop (issue 22.4), over DDS: the lockstep loop of test_follow_joint_trajectory
(plant, controller, trajectory as processes; pbvs_arm5) receives 10 000-point trajectories while it
runs — on the joint_trajectory topic one accepted and one refused (beyond the limits: the whole
check runs), and as FollowJointTrajectory goals one accepted and one refused. Asserted, the
protocol: the plant never steps without a command (no 'no command for step' warning, at its default
lockstep_timeout of 1 s, where the per-point checks stalled the loop 14–20 s), each trajectory is
accepted or refused with its reason, the references go on with none missing, and an accepted one
is followed, through its points, from the step its log line names. Measured and printed, not
asserted (no timed assertions; this machine is shared): the largest gap between the publication
times of consecutive references (their DDS source timestamps) around each, and in a stretch of the
loop alone. Measured on this 2-core machine at load 9–16 (other test runs beside it): topic
15–45 ms, goal 20–35 ms, the loop alone 7–27 ms, median step 1.4–4.4 ms; before the checks ran
beside the loop (609d2bc's code, same run, same load): 320–470 ms."""
import re

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hydro_common.layout import REFERENCE
from test_follow_joint_trajectory import NAMES, QOS, START, Loop, make_goal, seconds

pytestmark = [pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(600)]
N = 10_000


def long_points(t0, amplitude):
    """N points from t0 on, 1 ms apart, a slow sine on every joint but the gripper (q, q̇, q̈)."""
    t = t0 + 0.001 * np.arange(N)
    w = np.array([1.0, 1.0, 1.0, 1.0, 0.0]) * amplitude
    pts = []
    for i, ti in enumerate(t):
        s, c = np.sin(ti - t0), np.cos(ti - t0)
        pts.append(JointTrajectoryPoint(positions=(np.asarray(START) + w * s).tolist(),
                                        velocities=(w * c * (i < N - 1)).tolist(),
                                        accelerations=(-w * s).tolist(), time_from_start=seconds(ti)))
    return pts


def test_ten_thousand_points_do_not_stall_the_loop(launch, ros):
    loop = Loop(launch, ros)
    # each reference's publication time at the trajectory node (its DDS source timestamp): what this
    # process does meanwhile (serialising a 10 000-point goal: 50-100 ms) does not shift it
    arrivals, positions = {}, {}

    def on_reference(msg, info):
        (step, _), rows = REFERENCE.read(msg)
        arrivals.setdefault(step, info["source_timestamp"] * 1e-9)
        positions.setdefault(step, rows[0])
    loop.node.create_subscription(Float64MultiArray, "reference", on_reference, QOS)
    # the plant's default lockstep_timeout again (the Loop starts it at 60 s for a first compile)
    client = loop.node.create_client(SetParameters, "/plant/set_parameters")
    assert loop.spin(lambda: client.service_is_ready(), 30)
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.0)
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name="lockstep_timeout", value=value)]))
    assert loop.spin(future.done, 30) and future.result().results[0].successful
    assert loop.spin(lambda: len(arrivals) > 500)
    plant, _, trajectory = loop.procs
    pub = loop.node.create_publisher(JointTrajectory, "joint_trajectory", QOS)
    assert loop.spin(lambda: pub.get_subscription_count() > 0, 30)

    def gap_around(send, done):
        """Send, spin until done() and 500 more references came; the largest wall gap between
        consecutive references meanwhile (s)."""
        first = max(arrivals)
        send()
        assert loop.spin(done, 120), loop.logs()
        last = max(arrivals)
        assert loop.spin(lambda: max(arrivals) > last + 500), loop.logs()
        steps = sorted(k for k in arrivals if k >= first)
        assert steps == list(range(first, steps[-1] + 1))            # none missing
        return max(np.diff([arrivals[k] for k in steps]))

    accepted = serialize_message(JointTrajectory(joint_names=NAMES, points=long_points(0.5, 0.02)))
    gaps = {"topic, accepted": gap_around(lambda: pub.publish(accepted),
                                          lambda: "joint_trajectory accepted: 10000 points" in trajectory.log())}
    refused = serialize_message(JointTrajectory(joint_names=NAMES, points=long_points(0.5, 5.0)))   # beyond the limits
    gaps["topic, refused"] = gap_around(lambda: pub.publish(refused),
                                        lambda: "joint_trajectory rejected: beyond the joint limits" in trajectory.log())
    goal = make_goal(NAMES, [])
    goal.trajectory.points = long_points(0.5, 0.02)
    sent = {}
    gaps["goal, accepted"] = gap_around(lambda: sent.setdefault("future", loop.client.send_goal_async(goal)),
                                        lambda: "follow_joint_trajectory goal accepted: 10000 points" in trajectory.log())
    goal.trajectory.points = long_points(0.5, 5.0)
    after_goal = lambda: trajectory.log().split("goal accepted: 10000")[-1]                          # noqa: E731
    gaps["goal, refused"] = gap_around(lambda: sent.setdefault("refused", loop.client.send_goal_async(goal)),
                                       lambda: "beyond the joint limits" in after_goal())
    gaps["none (the loop alone)"] = gap_around(lambda: None, lambda: True)
    # each accepted one is followed from the step its log line names: through its points (q of point
    # i at that step + 500 + i: the points start 0.5 s in, 1 ms apart)
    starts = [int(re.search(what + r".*?from step (\d+)", trajectory.log()).group(1))
              for what in ("joint_trajectory accepted: 10000", "follow_joint_trajectory goal accepted: 10000")]
    for what, start, end in zip(("topic", "goal"), starts, starts[1:] + [max(positions) + 1]):
        through = [i for i in (0, 1, 100, 400, 2000) if start + 500 + i in positions and start + 500 + i < end]
        assert through, (what, start, end)
        for i in through:
            want = np.asarray(START) + np.array([1.0, 1.0, 1.0, 1.0, 0.0]) * 0.02 * np.sin(0.001 * i)
            assert np.allclose(positions[start + 500 + i], want, rtol=0, atol=1e-9), (what, i)
    assert "no command for step" not in plant.log(), plant.log()[-3000:]
    assert "Traceback" not in loop.logs()
    normal = np.median(np.diff(sorted(arrivals.values())))
    print("\nlargest reference gap (ms): " + ", ".join(f"{k} {1e3 * g:.1f}" for k, g in gaps.items())
          + f"; median {1e3 * normal:.2f} ms")
