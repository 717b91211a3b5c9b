"""Absolute-deadline scheduling of a realtime loop (the realtime plant node; no rclpy).

Step k is due at t₀ + k·T (never "T after the previous one", which accumulates every lateness). A
late step is taken at once and the ones behind it follow back to back until the loop is on time
again, at most ``max_catchup`` of them; a larger backlog (a stall of the machine) is dropped — the
steps are *skipped*, and the simulation time then lags the wall clock by them (the reported drift).
A step started more than one period after its deadline is an *overrun*.
"""
from __future__ import annotations


class DeadlineSchedule:
    def __init__(self, period: float, start: float, max_catchup: int = 50):
        """``start``: the wall time at which step 0 ended (step 1 is due at start + period)."""
        if not period > 0 or max_catchup < 1:
            raise ValueError("DeadlineSchedule needs period > 0 and max_catchup ≥ 1")
        self.period, self.max_catchup = float(period), int(max_catchup)
        self.t0 = float(start)           # re-anchored when a backlog is dropped
        self.k = 0                       # steps taken
        self.skipped = 0
        self.overruns = 0

    def restart(self, now: float) -> None:
        """Continue from ``now`` as if the last step had just ended (after a pause: the time paused
        is neither caught up, nor skipped, nor drift)."""
        self.t0 = float(now) - self.k * self.period

    def next_deadline(self) -> float:
        return self.t0 + (self.k + 1) * self.period

    def take(self, now: float) -> float | None:
        """None if no step is due at wall time ``now``; else account for the step taken now and return
        its deadline (its lateness is now − deadline)."""
        deadline = self.next_deadline()
        if now < deadline:
            return None
        due = int((now - self.t0) / self.period)          # steps that should have been taken by now
        if due - self.k > self.max_catchup:
            drop = due - self.k - self.max_catchup         # keep max_catchup steps of backlog
            self.skipped += drop
            self.t0 += drop * self.period                 # keep the phase, drop the backlog
            deadline = self.next_deadline()
        if now - deadline > self.period:
            self.overruns += 1
        self.k += 1
        return deadline

    def drift(self, now: float) -> float:
        """Wall time − simulation time elapsed since start (s), skipped steps included."""
        return (now - self.t0) + self.skipped * self.period - self.k * self.period
