"""The target motions of seed 003's simulations (§5.3, eq. 49–50) and a static target (no rclpy).

``make_target(config.target)`` returns a :class:`TargetMotion`: ``position(t)`` (m, base frame) at
simulation time t (s). The circle, with the config's defaults (the seed's numbers):

    c(t) = circle_centre + r·[cos(ωt), sin(ωt), 0],  c = [0.10, 0.65, −0.70] m, r = 0.05 m, ω = 0.2π rad/s

* ``wc1`` — eq. 49 as printed: c(t) for t ≤ hold_time (10 s: one turn), then ``static_position``
  [0.10, 0.70, −0.70] m. The printed rest point is not where the circle ends: c(10 s) =
  [0.15, 0.65, −0.70] m (cos 2π = 1, sin 2π = 0), so the target **jumps by 70.7 mm at t = 10 s**,
  although the seed's discussion of its Fig. 16 explains the baseline's jerk there by the change of
  velocity "even when target position stays continuous". Kept as written: a jump is what tests a
  planner hardest (the velocity-limited interpolation absorbs it; the baseline does not).
* ``wc1_continuous`` — the reading under which the text holds: the circle with sine and cosine
  exchanged, c(t) = centre + r·[sin(ωt), cos(ωt), 0], which passes through [0.10, 0.70] at t = 0
  and ends there at t = 10 s, then rests: continuous position, a velocity step at 10 s.
* ``wc2`` — eq. 50: the circle for all t (two turns in 20 s) plus the positioning noise n(t) on x
  and y, |n| ≤ ``noise`` (1 mm). The seed gives only the bound; here n is uniform in
  [−noise, noise], independent in x and y (the seed writes one symbol n(t) in both rows; a trembling
  target moves in both directions independently), a new sample every ``noise_period`` (one camera
  frame), deterministic from (``seed``, sample index): the same t always gives the same position.
* ``static`` — ``static_position``.
"""
from __future__ import annotations

import numpy as np

from hydro_common.schema import validate

from .eye_in_hand import Target

MOTIONS = ("wc1", "wc1_continuous", "wc2", "static")


class TargetMotion:
    """position(t) of one of :data:`MOTIONS` (parameters: a ``Target`` config section)."""

    def __init__(self, target):
        self.spec = validate(Target, target, "target")
        self.motion = self.spec.motion
        self.centre = np.asarray(self.spec.circle_centre, dtype=float)
        self.radius = float(self.spec.circle_radius)
        self.omega = float(self.spec.angular_rate)
        self.rest = np.asarray(self.spec.static_position, dtype=float)
        self._noise_index, self._noise_value = None, np.zeros(3)

    def circle(self, t: float, swapped: bool = False) -> np.ndarray:
        c, s = np.cos(self.omega * t), np.sin(self.omega * t)
        if swapped:
            c, s = s, c
        return self.centre + self.radius * np.array([c, s, 0.0])

    def noise(self, t: float) -> np.ndarray:
        """wc2's n(t): (n_x, n_y, 0), uniform in ±noise, one sample per noise_period."""
        if self.spec.noise == 0.0:
            return np.zeros(3)
        k = int(np.floor(t / self.spec.noise_period + 1e-9))
        if k != self._noise_index:
            rng = np.random.default_rng([int(self.spec.seed) & 0xFFFFFFFF, k & 0xFFFFFFFFFFFF])
            self._noise_index = k
            self._noise_value = np.r_[rng.uniform(-self.spec.noise, self.spec.noise, 2), 0.0]
        return self._noise_value.copy()

    def position(self, t: float) -> np.ndarray:
        """The target position (m, base frame) at time t (s)."""
        t = float(t)
        if self.motion == "static":
            return self.rest.copy()
        if self.motion == "wc1":
            return self.circle(t) if t <= self.spec.hold_time else self.rest.copy()
        if self.motion == "wc1_continuous":
            return self.circle(t, swapped=True) if t <= self.spec.hold_time else self.circle(self.spec.hold_time, True)
        return self.circle(t) + self.noise(t)                  # wc2

    __call__ = position


def make_target(target, motion: str | None = None) -> TargetMotion:
    """The motion of a ``target`` config section (a mapping or the validated section); ``motion``
    overrides ``target.motion``."""
    if motion:
        data = target.model_dump() if hasattr(target, "model_dump") else dict(target)
        data["motion"] = motion
        target = data
    return TargetMotion(target)
