"""No callback stalls the loop (issue 22.4), over DDS: the lockstep loop of test_follow_joint_trajectory
(plant, controller, trajectory as processes; pbvs_arm5) receives 10 000-point trajectories while it
runs — on the joint_trajectory topic one accepted and one refused (beyond the limits: the whole
check runs), and one as a FollowJointTrajectory goal. Asserted, the protocol: the plant never steps
without a command (no 'no command for step' warning, at its default lockstep_timeout of 1 s, where the
per-point checks stalled the loop 14–20 s), each trajectory is accepted or refused with its reason,
and the references go on. Measured and printed, not asserted (no timed assertions; this machine is
shared): the largest gap between consecutive references received here, in wall time, around each."""
import time

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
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
    arrivals = {}
    loop.node.create_subscription(Float64MultiArray, "reference",
                                  lambda m: arrivals.setdefault(REFERENCE.read(m).stamp[0], time.monotonic()), QOS)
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

    accepted = JointTrajectory(joint_names=NAMES, points=long_points(0.5, 0.02))
    gaps = {"topic, accepted": gap_around(lambda: pub.publish(accepted),
                                          lambda: "joint_trajectory accepted: 10000 points" in trajectory.log())}
    refused = JointTrajectory(joint_names=NAMES, points=long_points(0.5, 5.0))       # leaves the joint limits
    gaps["topic, refused"] = gap_around(lambda: pub.publish(refused),
                                        lambda: "joint_trajectory rejected: beyond the joint limits" in trajectory.log())
    goal = make_goal(NAMES, [])
    goal.trajectory.points = long_points(0.5, 0.02)
    sent = {}
    gaps["goal, accepted"] = gap_around(lambda: sent.setdefault("future", loop.client.send_goal_async(goal)),
                                        lambda: "follow_joint_trajectory goal accepted: 10000 points" in trajectory.log())
    assert "no command for step" not in plant.log(), plant.log()[-3000:]
    assert "Traceback" not in loop.logs()
    normal = np.median(np.diff(sorted(arrivals.values())))
    print("\nlargest reference gap (ms): " + ", ".join(f"{k} {1e3 * g:.1f}" for k, g in gaps.items())
          + f"; median {1e3 * normal:.2f} ms")
