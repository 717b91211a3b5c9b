"""What the trajectory node publishes, as a function of the step (no rclpy): a built-in source
(:mod:`hydro_control.trajectories`), replaced from a step on by an accepted joint_trajectory
(:mod:`hydro_control.joint_trajectory`), and held at its last reachable pose, at rest, once it
leaves the robot's limits (a built-in trajectory runs for ever: T2 leaves platform3's workspace at
about 25 s) — so the node never publishes a reference the feedforward and the plant would refuse."""
from __future__ import annotations

import numpy as np

from .joint_trajectory import from_message


class ReferenceSource:
    """``rows(step)`` → the (4, nq) reference of that step (t = step·dt); ``accept(msg, step)`` switches
    to a JointTrajectory from ``step`` on (TrajectoryError with the reason if refused; the previous
    reference continues); ``shift(t0)`` makes the source's time 0 the plant's time t0 (realtime: a
    source started while the plant runs starts then). ``held`` is the reason of the hold in force,
    or None; :meth:`new_hold` returns it once, when it began."""

    def __init__(self, reference, names, limits, dt: float):
        self.reference, self.names, self.limits, self.dt = reference, list(names), limits, float(dt)
        self._source = reference                # the built-in source, unshifted (restart)
        self._previous, self._switch = None, 0.0
        self.held: str | None = None
        self.held_at: float | None = None
        self._news = None

    def check_start(self, robot: str, name: str) -> None:
        reason = self.limits(self.reference(0.0)[0]) if self.limits else None
        if reason:
            raise ValueError(f"trajectory {name} starts outside {robot}'s limits: {reason}")

    def shift(self, t0: float) -> None:
        source = self.reference
        self.reference = lambda t: source(t - t0)

    def restart(self) -> None:
        """Back to the built-in source, unshifted, no trajectory accepted, no hold: as a source made
        now (a new plant run, an activation — the node then answers as one started then would)."""
        self.reference, self._previous, self._switch = self._source, None, 0.0
        self.held = self.held_at = self._news = None

    def _at(self, t: float) -> np.ndarray:
        """The reference at t: the source's, or the one before the last switch for an earlier t (each
        attribute read once: the checks' thread reads it while the node's thread may switch)."""
        previous, switch, reference = self._previous, self._switch, self.reference
        return previous(t) if previous is not None and t < switch else reference(t)

    def _snapshot(self):
        previous, switch, reference = self._previous, self._switch, self.reference
        return lambda t: previous(t) if previous is not None and t < switch else reference(t)

    def rows(self, step: int) -> np.ndarray:
        t = step * self.dt
        rows = self._at(t)
        if self.limits is not None and self.held_at is None and (reason := self.limits(rows[0])):
            last = self._at(max(0.0, t - self.dt))
            held = np.zeros_like(last)
            held[0] = last[0]
            self._previous, self._switch = self._snapshot(), t
            self.reference = lambda _t: held
            self.held_at = t
            self.held = (f"the reference leaves the limits at t = {t:.6g} s ({reason}): holding the last "
                         f"reachable pose {np.round(held[0], 6).tolist()} until a new joint_trajectory")
            self._news = self.held
            return held
        return rows

    def new_hold(self) -> str | None:
        news, self._news = self._news, None
        return news

    def accept(self, msg, step: int):
        """Switch to the JointTrajectory ``msg`` from ``step`` on (the next step to compute); return the spline."""
        spline, current = self.prepare(msg, step)
        self.commit(spline, step, current, step)
        return spline

    def prepare(self, msg, step: int):
        """(spline, the reference it starts from) of ``msg`` accepted from ``step`` on, without
        switching (TrajectoryError if refused). Reads the source only: a thread beside the loop may
        call it, for a step ahead; :meth:`commit` then finds out whether it still holds."""
        now = step * self.dt
        current = self._at(now)
        return from_message(msg, self.names, now, current, self.limits), current

    def commit(self, spline, step: int, current, first: int) -> bool:
        """Switch to a prepared spline from ``step`` on, ``first`` being the next step to compute
        (≤ step). False, and nothing changes, if the reference at ``step`` is no longer ``current``
        or the steps before it would leave the limits (a hold would begin there)."""
        now = step * self.dt
        if not np.array_equal(self._at(now), current):
            return False
        if self.limits is not None and self.held_at is None and step > first:
            if self.limits(np.array([self._at(k * self.dt)[0] for k in range(first, step)])):
                return False
        self._previous, self._switch, self.reference = self._snapshot(), now, spline
        self.held_at = self.held = None
        return True
