"""Trajectory checks beside the reference loop (no rclpy; issue 22.4: no callback can stall the loop).

A JointTrajectory of 10 000 points costs 20–60 ms to check (and, as a FollowJointTrajectory goal,
rclpy's decoding before that): on the trajectory node's thread, every reference waits that long. So
a check runs on a :class:`Worker` thread of its own, for a step a little ahead of the loop
(:class:`Lead`: how many steps pass while a check of that size runs and is committed), and is
committed on the node's thread — woken by ``wake`` — only if that step is still to come and the
reference it was prepared from is still the one in force at it; otherwise it is prepared again,
further ahead. The result is the one a check run on the node's thread at that step gives: only the
step it takes effect moves, by the few steps the check took.

A job has ``prepare(attempt)`` (the worker's thread; attempt 0, 1, …), ``commit() -> bool`` (the
node's thread: True when done, False to prepare it again), ``event`` (a threading.Event) and
``verdict``. Jobs run one at a time, in the order submitted.
"""
from __future__ import annotations

import collections
import contextlib
import gc
import math
import queue
import threading
import time

from .joint_trajectory import TrajectoryError
from .trajectory_cdr import CdrError
from .trajectory_goal import SUCCESSFUL, GoalError, Outcome, check_goal, goal_tolerances


_no_gc = [0, threading.Lock()]


@contextlib.contextmanager
def no_gc():
    """No automatic garbage collection while any thread is inside (it nests across threads).
    Building or reading the objects of a 10 000-point message (rclpy makes 50 000) sets off full
    collections that scan every object of the process with the GIL held: 25–70 ms during which no
    thread runs. These objects hold no cycles: reference counting frees them."""
    with _no_gc[1]:
        _no_gc[0] += 1
        gc.disable()
    try:
        yield
    finally:
        with _no_gc[1]:
            _no_gc[0] -= 1
            if not _no_gc[0]:
                gc.enable()


class Lead:
    """Steps ahead of the newest published one a check of n points aims at: 2 + 2·rate·(fixed +
    per_point·n) — ``rate`` the loop's steps per wall second (measured by :meth:`tick`), ``fixed``
    and ``per_point`` the time from aiming to the commit (learnt by :meth:`observe`)."""

    def __init__(self, dt: float, per_point: float = 5e-6, fixed: float = 0.004):
        self.rate, self.per_point, self.fixed = 1.0 / dt, per_point, fixed
        self._mark = None

    def tick(self, step: int, now: float | None = None) -> None:
        """The loop reached ``step`` (the node's thread, every step)."""
        now = time.monotonic() if now is None else now
        if self._mark is None or step < self._mark[1]:
            self._mark = (now, step)
            return
        t0, s0 = self._mark
        if step - s0 >= 100 or now - t0 >= 0.5:
            self.rate = 0.5 * self.rate + 0.5 * (step - s0) / max(now - t0, 1e-6)
            self._mark = (now, step)

    def steps(self, points: int) -> int:
        return 2 + math.ceil(2.0 * self.rate * (self.fixed + self.per_point * points))

    def observe(self, points: int, seconds: float) -> None:
        """A check of ``points`` points took ``seconds`` from aiming to its commit."""
        if points:
            self.per_point = 0.5 * self.per_point + 0.5 * max(seconds - self.fixed, 0.0) / points


class Worker:
    """One thread running jobs' ``prepare``; :meth:`drain` (the node's thread, when woken) commits them."""

    def __init__(self, wake, name: str = "trajectory checks"):
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._ready: collections.deque = collections.deque()
        self._wake, self._closed = wake, threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, job) -> None:
        """Any thread."""
        self._jobs.put(job)

    def _run(self) -> None:
        while not self._closed.is_set():
            job = self._jobs.get()
            attempt = 0
            while job is not None and not self._closed.is_set():
                job.prepare(attempt)
                job.verdict = None
                job.event.clear()
                self._ready.append(job)
                try:
                    self._wake()
                except Exception:           # the node is gone (destroyed)
                    return
                while not job.event.wait(0.1):
                    if self._closed.is_set():
                        return
                if job.verdict:
                    break
                attempt += 1

    def drain(self) -> None:
        """Commit the prepared jobs (the node's thread)."""
        while self._ready:
            job = self._ready.popleft()
            try:
                job.verdict = job.commit()
            except BaseException:
                job.verdict = True          # not again: the exception is the node's to report
                raise
            finally:
                job.event.set()

    def close(self) -> None:
        self._closed.set()
        self._jobs.put(None)
        if self._thread is not threading.current_thread():
            self._thread.join(1.0)


class Check:
    """One trajectory — a ``joint_trajectory`` message (``read`` → its arrays) or a goal (``handle``)
    — checked for a step: :meth:`prepare` (any thread: read it, check it, build its spline for a
    step ahead of the loop; attempt None: the next step, at once), :meth:`commit` (the node's thread:
    switch to it, or refuse it with the reason; False: the step has passed or the reference changed,
    prepare again). ``server``: the FollowJointTrajectoryServer (its source, out, lead, names,
    defaults, dt; topic_outcome / goal_outcome say the result). A :class:`Worker` job."""

    def __init__(self, server, read, handle=None):
        self.server, self.read, self.handle = server, read, handle
        self.arrays = self.spline = self.current = self.error = self.tolerances = None
        self.step, self.aimed = -1, 0.0
        self.event, self.verdict = threading.Event(), None

    def prepare(self, attempt: int | None = None) -> None:
        s = self.server
        self.aimed, self.error = time.monotonic(), None
        try:
            if self.arrays is None:
                with no_gc():
                    self.arrays = self.read()
                    if self.handle is not None:
                        drop_points(self.handle.request.trajectory)
            last = s.out.last_step
            ahead = 1 if attempt is None else s.lead.steps(len(self.arrays)) << min(attempt, 10)
            self._check(last + ahead)
            if ahead > 1 and attempt == 0 and s.out.last_step == last:
                self._check(last + 1)       # no step while it was checked: the loop waits, or is slower
        except (GoalError, TrajectoryError) as exc:
            self.error = exc
        except CdrError as exc:
            self.error = TrajectoryError(f"not a trajectory_msgs/JointTrajectory: {exc}")
        except Exception as exc:            # a defect: refused (and said) rather than lost on a thread
            self.error = TrajectoryError(f"cannot be checked: {type(exc).__name__}: {exc}")

    def _check(self, step: int) -> None:
        s, self.step = self.server, step
        if self.handle is not None:
            check_goal(self.handle.request.trajectory, s.names, step * s.dt)
            self.tolerances = goal_tolerances(s.defaults, s.names, self.handle.request)
        self.spline, self.current = s.source.prepare(self.arrays, step)

    def commit(self) -> bool:
        s = self.server
        if self.error is None and not getattr(s.node, "active", True):
            self.error = TrajectoryError("the node is not active")
        canceled = self.handle is not None and self.handle.is_cancel_requested
        if self.error is None and not canceled:
            first = s.out.last_step + 1
            if self.step < first or not s.source.commit(self.spline, self.step, self.current, first):
                return False
            s.lead.observe(len(self.arrays), time.monotonic() - self.aimed)
        if self.handle is None:
            s.topic_outcome(self)
        else:
            s.goal_outcome(self, canceled)
        return True


def drop_points(trajectory) -> None:
    """Keep a goal's last point only (the arrays hold them all now): 50 000 objects kept while the
    goal runs would slow every full garbage collection; freed 500 points at a time, so that no
    single step of it holds the GIL for long."""
    points = trajectory.points
    trajectory.points = points[-1:]
    while points:
        del points[-500:]


class Cancel:
    """A cancel request, as a Worker job: it reaches the node's thread after the goal's check."""

    def __init__(self, server, handle):
        self.server, self.handle = server, handle
        self.event, self.verdict = threading.Event(), None

    def prepare(self, attempt=None) -> None:
        pass

    def commit(self) -> bool:
        s = self.server
        if s.goal is not None and s.goal.handle is self.handle:
            q = s._hold()
            s._end(self.handle, Outcome("canceled", SUCCESSFUL, f"Goal canceled: holding position {q}"))
        return True
