"""Trajectory checks beside the loop (issue 22.4): hydro_control.trajectory_worker (Lead, Worker,
no_gc), ReferenceSource.prepare/commit, and the trajectory node's server using them in process —
a joint_trajectory (raw CDR bytes, as the subscription gets them) or a goal checked on the worker's
thread for a step ahead takes effect at that step with exactly the reference a check on the node's
thread at that step gives; if the loop passed that step meanwhile, the check is prepared again
further ahead; a refused one is counted with its reason and changes nothing."""
import gc
import math
import threading
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hydro_common.layout import REFERENCE
from hydro_common.steps import Emit
from hydro_control.joint_trajectory import TrajectoryError, from_message
from hydro_control.reference_source import ReferenceSource
from hydro_control.trajectory_worker import Lead, Worker, no_gc
from hydro_sim.limits import box_limits


# -- Lead --------------------------------------------------------------------------------------------
def test_the_lead_grows_with_the_loops_rate_and_the_points_and_learns_the_cost():
    lead = Lead(dt=1e-3, per_point=5e-6, fixed=0.004)
    assert lead.steps(0) == 2 + math.ceil(2 * 1000 * 0.004)
    assert lead.steps(10_000) == 2 + math.ceil(2 * 1000 * (0.004 + 0.05))
    for k in range(0, 1001, 10):                      # the loop runs at 500 steps per wall second
        lead.tick(k, now=k / 500.0)
    assert lead.rate == pytest.approx(500.0, rel=0.01)
    lead.observe(10_000, 0.004 + 0.2)                 # the check took 20 µs per point
    assert lead.per_point == pytest.approx(0.5 * 5e-6 + 0.5 * 20e-6)
    lead.tick(0, now=100.0)                           # a new run: the rate is measured afresh
    lead.tick(50, now=100.5)
    assert lead.rate == pytest.approx(0.5 * 500.0 + 0.5 * 100.0, rel=0.01)


# -- Worker ------------------------------------------------------------------------------------------
class Job:
    def __init__(self, name, log, refuse=0):
        self.name, self.log, self.refuse = name, log, refuse
        self.event, self.verdict = threading.Event(), None

    def prepare(self, attempt):
        self.log.append(("prepare", self.name, attempt, threading.current_thread().name))

    def commit(self):
        self.log.append(("commit", self.name, threading.current_thread().name))
        self.refuse -= 1
        return self.refuse < 0


def wait_for(predicate, timeout=10.0):
    end = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.001)


def test_the_worker_prepares_on_its_thread_commits_on_the_callers_in_order_and_retries():
    log, wakes = [], []
    worker = Worker(lambda: wakes.append(1), name="checks")
    try:
        worker.submit(Job("a", log, refuse=2))         # its step passes twice: prepared three times
        worker.submit(Job("b", log))
        while sum(1 for e in log if e[0] == "commit") < 4:
            wait_for(lambda: worker._ready)
            worker.drain()
        me = threading.current_thread().name
        assert log == [("prepare", "a", 0, "checks"), ("commit", "a", me),
                       ("prepare", "a", 1, "checks"), ("commit", "a", me),
                       ("prepare", "a", 2, "checks"), ("commit", "a", me),
                       ("prepare", "b", 0, "checks"), ("commit", "b", me)]
        assert len(wakes) == 4                          # one wake per prepared job
    finally:
        worker.close()
    assert not worker._thread.is_alive()


def test_no_gc_holds_while_any_thread_is_inside():
    assert gc.isenabled()
    inside, leave = threading.Event(), threading.Event()

    def other():
        with no_gc():
            inside.set()
            leave.wait(5)
    thread = threading.Thread(target=other)
    with no_gc():
        thread.start()
        inside.wait(5)
        assert not gc.isenabled()
    assert not gc.isenabled()                           # the other thread is still inside
    leave.set()
    thread.join(5)
    assert gc.isenabled()


# -- ReferenceSource.prepare / commit ----------------------------------------------------------------
NAMES = ["a", "b"]
DT = 1e-3


def moving(t):
    """A built-in-like source: joint a ramps at 0.01 per s from 0.5, with a bump to 1.1 at t = 5 s
    (beyond [-1, 1] for 5 ms), back by 5.05 s."""
    rows = np.zeros((4, 2))
    bump = 0.6 * math.exp(-((t - 5.0) / 0.01) ** 2)
    rows[0] = [0.5 + 0.01 * t + bump, -0.2]
    rows[1, 0] = 0.01 - 2.0 * (t - 5.0) / 0.01 ** 2 * bump
    return rows


def trajectory(stamp=0.0):
    msg = JointTrajectory(joint_names=["b", "a"])
    for t, q in ((0.2, [0.1, 0.6]), (0.5, [0.3, 0.4])):
        msg.points.append(JointTrajectoryPoint(positions=q, velocities=[0.0, 0.0],
                                               time_from_start=Duration(sec=0, nanosec=int(t * 1e9))))
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int(round((stamp % 1) * 1e9))
    return msg


def source():
    return ReferenceSource(moving, NAMES, box_limits(NAMES, [-1, -1], [1, 1]), DT)


def test_a_commit_ahead_gives_what_an_accept_at_that_step_gives():
    early, late = source(), source()
    spline, current = early.prepare(trajectory(), 140)
    assert early.reference is moving                    # prepared, nothing switched yet
    assert early.commit(spline, 140, current, first=101)
    late.accept(trajectory(), 140)                      # the same trajectory, accepted at step 140
    for k in range(101, 900):
        assert np.array_equal(early.rows(k), late.rows(k) if k >= 140 else moving(k * DT)), k
    assert np.array_equal(early.rows(140), from_message(trajectory(), NAMES, 0.14, moving(0.14))(0.14))


def test_a_commit_is_refused_when_the_reference_changed_or_would_leave_the_limits_first():
    src = source()
    spline, current = src.prepare(trajectory(), 200)
    src.accept(trajectory(stamp=0.05), 150)             # another one came first
    assert not src.commit(spline, 200, current, first=150)
    assert src.rows(200)[0][0] != spline(0.2)[0][0] or src.reference is not spline
    # the source leaves the limits at t = 5 s: a trajectory prepared for step 5100 when step 4990
    # is next would begin after the hold the loop starts at step 4996 or so (not foreseen): refused
    src = source()
    spline, current = src.prepare(trajectory(), 5100)
    assert not src.commit(spline, 5100, current, first=4990)
    assert src.reference is moving and src.held is None
    with pytest.raises(TrajectoryError):               # and one refused in prepare changes nothing
        src.prepare(JointTrajectory(joint_names=["a"]), 10)


# -- the server, in process ----------------------------------------------------------------------------
class Probe:
    def __init__(self):
        self.sent = {}

    def publish(self, msg):
        (step, _), rows = REFERENCE.read(msg)
        self.sent[step] = rows


@pytest.fixture
def node(ros):
    from hydro_control.trajectory_node import TrajectoryNode
    test_node, _ = ros
    traj = TrajectoryNode(context=test_node.context, parameter_overrides=[
        Parameter("robot", value="pbvs_arm5"), Parameter("trajectory", value="sine"),
        Parameter("amplitude", value=[0.02]), Parameter("frequency", value=[0.5])])
    assert traj.start()
    traj.out.pub = Probe()
    yield traj
    traj.action.close()
    traj.destroy_node()


def publish(traj, k):
    traj.out.publish(Emit(k, k * traj.dt, traj.rows(k)))


def long_message(names, q0, n, amplitude):
    msg = JointTrajectory(joint_names=names)
    for i in range(n):
        t = 0.05 + 0.001 * i
        q = (np.asarray(q0) + amplitude * np.sin(t)).tolist()
        msg.points.append(JointTrajectoryPoint(positions=q, velocities=[0.0] * len(q) if i == n - 1 else [],
                                               time_from_start=Duration(sec=0, nanosec=int(round(t * 1e9)))))
    return msg


@pytest.mark.dds
def test_a_raw_joint_trajectory_checked_beside_the_loop_takes_effect_at_its_step(node):
    traj, server = node, node.action
    names = list(traj.source.names)
    for k in range(50):
        publish(traj, k)
    q0 = traj.source.rows(50)[0]
    msg = long_message(names, q0, 2000, 0.01)
    reference_before = traj.source.reference
    server._on_raw_trajectory(serialize_message(msg))
    wait_for(lambda: server.worker._ready)
    [job] = list(server.worker._ready)
    first_aim = job.step
    assert first_aim > 49
    for k in range(50, first_aim + 3):                  # the loop passes the step it aimed at
        publish(traj, k)
    server._drain()                                     # too late: prepared again, further ahead
    wait_for(lambda: server.worker._ready)
    [job] = list(server.worker._ready)
    assert job.step > first_aim + 2
    step = job.step
    server._drain()
    assert traj.source.reference is not reference_before
    for k in range(first_aim + 3, step + 300):
        publish(traj, k)
    sent = traj.out.pub.sent
    expected = from_message(msg, names, step * traj.dt, reference_before(step * traj.dt), traj.source.limits)
    for k in range(step, step + 300):
        assert np.array_equal(sent[k], expected(k * traj.dt)), k
    for k in range(50, step):
        assert np.array_equal(sent[k], reference_before(k * traj.dt)), k     # the sine until then
    # refused (beyond the limits): counted with the reason, the reference unchanged
    followed = traj.source.reference
    server._on_raw_trajectory(serialize_message(long_message(names, q0, 2000, 5.0)))
    wait_for(lambda: server.worker._ready)
    server._drain()
    assert traj.source.reference is followed
    assert traj.health.totals.get("joint_trajectory rejected") == 1
    # bytes that are no JointTrajectory: refused with the reason
    server._on_raw_trajectory(b"\x00\x01\x00\x00\x05")
    wait_for(lambda: server.worker._ready)
    server._drain()
    assert traj.health.totals.get("joint_trajectory rejected") == 2 and traj.source.reference is followed


@pytest.mark.dds
def test_a_goal_checked_beside_the_loop_runs_from_its_step_and_a_cancel_follows_it(node):
    from test_follow_joint_trajectory import Handle, make_goal
    traj, server = node, node.action
    names = list(traj.source.names)
    for k in range(20):
        publish(traj, k)
    target = list(np.add(traj.source.rows(20)[0], [0.05, 0.0, 0.0, 0.0, 0.0]))
    handle = Handle(make_goal(names, [(1.0, target)]), 7)
    server._on_accepted(handle)
    wait_for(lambda: server.worker._ready)
    step = server.worker._ready[0].step
    server._drain()
    assert server.goal.handle is handle and server.goal.tracker.start == pytest.approx(step * traj.dt)
    assert len(handle.request.trajectory.points) == 1   # read into arrays: the point objects let go
    handle.is_cancel_requested = True
    assert server._on_cancel(handle).name == "ACCEPT"
    wait_for(lambda: server.worker._ready)
    server._drain()
    assert server.goal is None and handle.calls == ["execute"]
    result = server._finish(handle)
    assert handle.calls == ["execute", "canceled"] and result.error_string.startswith("Goal canceled: holding")
