"""The feedforward node as a separate process over DDS (own ROS_DOMAIN_ID): results equal the
library's to 1e-12, malformed references are rejected with a logged reason and produce nothing."""

import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from hydro_dynamics import load_robot
from hydro_dynamics.feedforward import Feedforward
from hydro_common.layout import REFERENCE

from conftest import spin_until

pytestmark = [pytest.mark.dds, pytest.mark.timeout(120)]


def reference_msg(matrix, labels=REFERENCE.labels, step=0):
    """A stamped reference message built by hand (so a test can also get the labels wrong)."""
    msg = Float64MultiArray()
    rows, cols = matrix.shape
    msg.layout.dim = [MultiArrayDimension(label=labels[0], size=rows, stride=rows * cols),
                      MultiArrayDimension(label=labels[1], size=cols, stride=cols)]
    msg.layout.data_offset = 2
    msg.data = [float(step), 0.001 * step] + matrix.ravel().tolist()
    return msg




@pytest.mark.parametrize("robot_name", ["hdhsm7", "ur5"])
def test_feedforward_node_over_dds(launch, ros, robot_name):
    node, executor = ros
    proc = launch("hydro_control", "feedforward_node", "-p", f"robot:={robot_name}")
    received = []
    sub = node.create_subscription(Float64MultiArray, "feedforward", lambda m: received.append(m), 50)
    pub = node.create_publisher(Float64MultiArray, "reference", 50)
    # both directions matched (not only discovered), so nothing published is lost
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0
                      and sub.get_publisher_count() > 0, 30), proc.log()

    robot = load_robot(robot_name)
    library = Feedforward(robot)
    # DDS matching is per endpoint and not simultaneous: ping until the whole round trip works
    ping = reference_msg(np.zeros((3, robot.nq)))
    assert spin_until(executor, lambda: received or pub.publish(ping), 30), proc.log()
    # answers arrive in order (one reliable writer, one node): once a distinct marker's answer is
    # back, every late answer to a ping has arrived before it — drop them all
    marker_ref = np.vstack([np.zeros(robot.nq), np.zeros(robot.nq), np.full(robot.nq, 0.25)])
    marker = library.compute(marker_ref)
    is_marker = lambda m: np.allclose(np.asarray(m.data[2:]).reshape(marker.shape), marker, rtol=1e-12, atol=0)  # noqa: E731
    pub.publish(reference_msg(marker_ref))
    assert spin_until(executor, lambda: any(map(is_marker, received)), 20), (len(received), proc.log())
    received.clear()
    rng = np.random.default_rng(7)
    n = robot.nq
    valid, expected = [], []
    for k in range(20):
        q = rng.uniform(robot.model.lowerPositionLimit, robot.model.upperPositionLimit) * 0.5
        ref = np.vstack([q, rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)][: 3 + k % 2])
        valid.append(ref)
        expected.append(library.compute(ref))
    bad_nan = np.zeros((3, n))
    bad_nan[1, 0] = np.nan
    huge_rate, huge_acc = np.zeros((3, n)), np.zeros((3, n))
    huge_rate[1, :] = 1e200                  # finite input whose inverse dynamics overflow (issue 13.1)
    huge_acc[2, 0] = 1e308
    malformed = [reference_msg(np.zeros((3, n + 1))),                    # wrong joint count
                 reference_msg(np.zeros((3, n)), labels=("", "")),       # unlabelled
                 reference_msg(bad_nan),                                 # NaN
                 reference_msg(huge_rate), reference_msg(huge_acc)]      # → non-finite result
    for k, ref in enumerate(valid):
        pub.publish(reference_msg(ref, step=k + 1))
        if k < len(malformed):
            pub.publish(malformed[k])
        executor.spin_once(timeout_sec=0.01)
    # the marker again: any answer to a malformed reference would have arrived before its answer
    pub.publish(reference_msg(marker_ref))
    assert spin_until(executor, lambda: received and is_marker(received[-1]), 20), (len(received), proc.log())
    received.pop()
    assert len(received) == len(valid)
    for k, (msg, exp) in enumerate(zip(received, expected)):
        assert [d.label for d in msg.layout.dim] == ["effort", "joint"]
        assert [d.size for d in msg.layout.dim] == [2, n]
        assert msg.layout.data_offset == 2 and list(msg.data[:2]) == [k + 1.0, 0.001 * (k + 1)]  # the stamp
        got = np.asarray(msg.data[2:]).reshape(2, n)
        assert np.allclose(got, exp, rtol=1e-12, atol=0)
    assert proc.proc.poll() is None
    assert "reference rejected" in proc.log()
    assert "feedforward not published: non-finite output" in proc.log()
    # the counts on /diagnostics (1 Hz): 3 rejected inputs, 2 results not published
    from diagnostic_msgs.msg import DiagnosticArray
    diag = []
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diag.append(m), 10)
    assert spin_until(executor, lambda: any(s.name.endswith("feedforward") for m in diag for s in m.status), 60)   # hang guard
    values = {kv.key: kv.value for m in diag for s in m.status for kv in s.values}
    assert values.get("reference rejected") == "3" and values.get("feedforward not published") == "2", values


def test_feedforward_node_bad_robot_exits_nonzero_with_reason(launch):
    proc = launch("hydro_control", "feedforward_node", "-p", "robot:=no_such_robot")
    assert proc.proc.wait(30) == 2
    log = proc.log()
    assert "unknown robot 'no_such_robot'" in log and "Traceback" not in log
