"""What the plant node tells ``/diagnostics`` and its log about whether the machine is controlled
(no rclpy: it drives a :class:`hydro_common.health.Health`) — issue 22.6:

* every step the **realtime watchdog** puts or keeps the valves at neutral (no command yet, or the
  newest older than ``watchdog``) is counted (``steps with neutral valves (watchdog)``), so the level
  is WARN while it goes on and the total says for how many steps; the line is logged when it begins
  (throttled to one a second, with the count, if it flaps);
* every step the **lockstep** plant takes with neutral valves after ``lockstep_timeout`` is counted
  (``steps with neutral valves (lockstep_timeout)``, its line as before);
* a lockstep plant **waiting** for the command of its step longer than ``WAIT`` s (the first command
  ever: it waits for it indefinitely) says so once, and when it comes;
* **overruns** (steps started more than a period late) and skipped steps above ``OVERRUN_LIMIT`` of
  the steps of the last ``WINDOW`` s: a WARN condition with the fraction, cleared when it falls back;
* :func:`rate_line` — the rate line a ``max_steps`` run logs.
"""
from __future__ import annotations

from collections import deque

import numpy as np

WAIT = 2.0              # s a lockstep plant waits for a command before it says so
OVERRUN_LIMIT = 0.01    # overruns + skipped steps over the window's steps: WARN above it
WINDOW = 5              # s (samples at 1 Hz)
WATCHDOG = "steps with neutral valves (watchdog)"
TIMEOUT = "steps with neutral valves (lockstep_timeout)"


class PlantWatch:
    def __init__(self, health):
        self.health = health
        self._samples: deque = deque(maxlen=WINDOW + 1)
        self._told = False

    def stale(self, machine, age: float | None, watchdog: float) -> None:
        """A realtime step without a fresh command: valves to neutral, counted; logged when it begins."""
        begins = machine.commanded or not self._told
        if machine.commanded:
            machine.neutral()
        self._told = True
        reason = ("no valve command yet" if age is None
                  else f"the newest valve command is {1e3 * age:.0f} ms old (watchdog {1e3 * watchdog:g} ms)")
        self.health.count(WATCHDOG, f"{reason}: valves to neutral", log=begins)

    def timed_out(self, step: int, timeout: float) -> None:
        """A lockstep step taken with neutral valves after ``lockstep_timeout``."""
        self.health.count(TIMEOUT, f"no command for step {step} within {timeout:g} s: stepping with neutral valves")

    def waiting(self, step: int, seconds: float | None) -> None:
        """Lockstep: the plant has waited ``seconds`` for the command of ``step`` (None: it came)."""
        kind = "waiting for valve_command"
        if seconds is None:
            if kind in self.health.conditions:
                self.health.condition(kind, None, cleared=f"valve_command of step {step} came")
        elif seconds >= WAIT:
            self.health.condition(kind, f"waiting for valve_command of step {step}: none for {seconds:.0f} s "
                                  "(is the controller running?)")

    def sample(self, steps: int, overruns: int, skipped: int) -> None:
        """Once a second (realtime): the overrun fraction over the last WINDOW s."""
        self._samples.append((steps, overruns + skipped, skipped))
        if len(self._samples) < 2:
            return
        (s0, bad0, skip0), (s1, bad1, skip1) = self._samples[0], self._samples[-1]
        due = (s1 - s0) + (skip1 - skip0)
        fraction = (bad1 - bad0) / due if due > 0 else 0.0
        if fraction > OVERRUN_LIMIT:
            self.health.condition("overruns", f"overruns: {100 * fraction:.1f} % of the steps of the last "
                                  f"{len(self._samples) - 1} s started more than a period late or were skipped "
                                  f"(limit {100 * OVERRUN_LIMIT:g} %)")
        else:
            self.health.condition("overruns", None, cleared=f"overruns back under {100 * OVERRUN_LIMIT:g} %")


def rate_line(mode, walls, max_steps, drift, overruns, skipped, lateness=None) -> str | None:
    """The loop's achieved rate over the last 90 % of a ``max_steps`` run (the first 10 %: discovery,
    start-up, the nodes' first-call compilation); CLOCK_MONOTONIC times, comparable across processes
    (bench/bench_closed_loop_dds.py reads this line). None if too short."""
    first = max(1, max_steps // 10)
    w = walls[first:]
    period = np.diff(w)
    if len(period) < 2:
        return None
    return (f"{mode} rate: {len(period)} steps in {w[-1] - w[0]:.3f} s wall = {len(period) / (w[-1] - w[0]):.1f} "
            f"steps/s (steps {first}–{max_steps}, monotonic {w[0]:.6f} … {w[-1]:.6f}); step period median "
            f"{1e6 * np.median(period):.0f} µs, p99 {1e6 * np.percentile(period, 99):.0f} µs, max "
            f"{1e3 * period.max():.1f} ms"
            + (f"; start after the deadline median {1e6 * np.nanmedian(lateness[first:]):.0f} µs, p99 "
               f"{1e6 * np.nanpercentile(lateness[first:], 99):.0f} µs, sim-vs-wall drift {1e3 * drift:.3f} ms, "
               f"{overruns} overruns, {skipped} skipped" if lateness is not None else ""))
