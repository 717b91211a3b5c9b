"""The motion supervisor: a small law beside the active controller that stops the valves when the
loop is visibly not under control (no rclpy; docs/DESIGN.md "The motion supervisor").

It sees exactly what the controller sees — each control step's :class:`~hydro_control.base.Measurement`,
the reference rows and the law's own command — and never the plant's state. It checks, per
actuator (the controller's command interfaces are the valves, ``<actuator>/valve_command``, so its
"joints" are the actuators; on a serial arm actuator *i* drives joint *i*):

* **tracking error** |l_d − l| > ``tracking_error`` — the path tolerance of ros2_controllers'
  JointTrajectoryController, in actuator space (l_d = the model's ``actuator_lengths(q_d, q̇_d)``:
  m of cylinder length, rad of motor angle) — outside it and not shrinking (no new smallest error,
  by 1 % of the bound, for ``tracking_time``): a reference that jumps away from the machine (a
  set-point step) is outside the tolerance while the machine converges to it, which is no fault;
  a diverging or stalled actuator trips ``tracking_time`` after it left the tolerance;
* **valve saturation time**: |u| at the valve's input limit for longer than ``saturation_time``
  (dips off the limit shorter than ``saturation_gap`` — the zero crossings of a chattering valve —
  do not end the episode);
* **chamber pressure near the relief setting**: p_A or p_B ≥ ``pressure_limit`` for longer than
  ``pressure_time`` (skipped where pressures are not measured);
* **stop at speed**: within ``stop_margin`` of an end of travel (a cylinder's end stops, a motor's
  joint limits from the robot's URDF), moving towards it
  faster than ``stop_speed`` (the measured velocity row, else a filtered difference of lengths)
  and the law's command still driving it there (positive volts extend a cylinder, turn a motor
  positive) — an arm sagging into a stop on neutral valves is no controller's fault, and neutral
  valves are what a trip would give;
* **non-finite state**: ±inf anywhere, or NaN where the first sample had a number (NaN: not
  measured), in the measurement rows, the reference or the command.

On a trip it logs one line naming the rule, the actuator, the value and the bound, answers every
later step with neutral valves (the law is not called) and stays tripped until :meth:`reset`.
Neutral valves, not a controlled hold: a hold needs a law and valid measurements, and the trip says
the active law (its gains) or the measurement is what cannot be trusted; a critically lapped valve
at zero spool blocks both chambers, so the machine stands (creeping only by leakage, and against
an overrunning load by the chambers' compressibility) — what the plant's watchdog and a deactivated
controller already do.

Defaults are derived from the robot description (:func:`derived_config`); every key may be one
value or one per actuator. The controller node serves them as parameters ``supervisor.<key>``
(hydro_control.supervisor_services) and the in-process runner takes the same mapping
(``run_closed_loop(..., supervisor=…)``, ``RunSpec.supervisor``).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numba import njit

from hydro_sim.actuator import CYLINDER

from .base import Gain, check_gains

#: the keys of the configuration: (fallback default, lower, upper, unit, meaning); the defaults
#: per robot are :func:`derived_config`'s
TRACKING_FRACTION = 0.25         # of the actuator's travel
STOP_MARGIN_FRACTION = 0.02      # of the actuator's travel
STOP_SPEED_FRACTION = 0.5        # of the actuator's no-load speed at full opening
SATURATION_TRAVERSALS = 2.0      # saturation time: twice the time to run the whole travel at no-load speed …
SATURATION_FLOOR = 1.0           # s, … and at least this
PRESSURE_FRACTION = 0.98         # of the relief setting
FALLBACK_TRAVEL = 2 * np.pi      # rad: a motor without joint limits

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Trip:
    """Why the supervisor stopped the valves: the step and time, the rule, the actuator (None: not
    one actuator's), the value against its bound, and the one-line reason."""
    step: int | None
    t: float
    rule: str
    actuator: str | None
    value: float
    bound: float
    reason: str


class Supervisor:
    """The supervisor of one controller on ``model`` (the nominal model: its actuators, valve
    ranges, strokes, joint limits, relief settings, supply). ``config``: overrides of
    :func:`derived_config` (``enabled``: False — every command passes unchecked). ``log(text)``:
    where the trip's one line goes (default: this module's logging logger, ERROR; None: nowhere);
    ``on_trip(trip)``: called once per trip (the node: /diagnostics); ``restart()``: called before
    the law's first command after a reset that cleared a trip (the law did not run while tripped:
    it starts afresh — the controller manager's reset, the runner's controller.reset)."""

    GAINS = {
        "tracking_error": Gain(0.1, 0.0, 1e3, "m or rad",
                               "path tolerance per actuator (default "
                               f"{TRACKING_FRACTION:g} × its travel): |l_d − l| above it, not shrinking "
                               "for tracking_time, trips"),
        "tracking_time": Gain(0.2, 0.0, 10.0, "s", "outside tracking_error without getting closer for this "
                              "long trips"),
        "saturation_time": Gain(3.0, 0.0, 1e3, "s", "|u| at the valve's limit longer than this trips (default "
                                f"{SATURATION_TRAVERSALS:g} × its travel / its no-load speed, ≥ {SATURATION_FLOOR:g} s)"),
        "saturation_gap": Gain(0.005, 0.0, 10.0, "s", "time off the limit that does not end a saturation "
                               "(a chattering valve's zero crossings)"),
        "pressure_limit": Gain(0.0, 0.0, 1e10, "Pa abs",
                               f"a chamber at or above it (default {PRESSURE_FRACTION:g} × the relief "
                               "setting: port relief, else the supply's) for pressure_time trips"),
        "pressure_time": Gain(1.0, 0.0, 1e3, "s", "how long a chamber may stay at pressure_limit"),
        "stop_margin": Gain(0.0, 0.0, 1e3, "m or rad", "distance from an end of travel (default "
                            f"{STOP_MARGIN_FRACTION:g} × the travel) inside which stop_speed applies"),
        "stop_speed": Gain(0.0, 0.0, 1e3, "m/s or rad/s", "approaching an end of travel faster than this "
                           "inside stop_margin, the command driving towards it, trips (default "
                           f"{STOP_SPEED_FRACTION:g} × the no-load speed)"),
        "velocity_filter": Gain(0.01, 1e-4, 1.0, "s", "T_f of the length-difference velocity where the "
                                "machine measures no velocity"),
    }
    RULES = ("tracking", "saturation", "pressure", "stop", "non-finite")

    def __init__(self, model, config: dict | None = None, *, log=_log.error, on_trip=None, restart=None):
        self.model = model
        self.names = list(model.hyd.names)
        self.n = len(self.names)
        self.limit = np.asarray(model.hyd.input_range, dtype=float)
        joints = list(getattr(model, "joint_names", []))
        serial = getattr(model, "robot", None) is not None and len(joints) == self.n
        self.labels = [f"{a} (joint {j})" if serial and a != j else a for a, j in zip(self.names, joints or self.names)]
        self.low, self.high, self.travel, self.speed = travel(model)
        self.enabled = True
        self.config = {}
        self.configure(dict(derived_config(model, (self.low, self.high, self.travel, self.speed)), **(config or {})))
        self.log, self.on_trip, self.restart = log, on_trip, restart
        self._restart = False
        self.trips = 0
        self.peaks_array = np.zeros((4, self.n))          # rows: PEAKS
        self._no_ref = np.zeros(self.n)
        self.reset()

    # -- configuration ---------------------------------------------------------------------------
    def configure(self, changes: dict) -> None:
        """Apply ``changes`` (keys of :attr:`GAINS` and ``enabled``), each one value or one per
        actuator; a bad one raises ValueError naming ``supervisor.<key>`` and keeps the old values."""
        changes = dict(changes)
        enabled = changes.pop("enabled", self.enabled)
        if not isinstance(enabled, (bool, np.bool_)):
            raise ValueError(f"supervisor.enabled: expected true or false, got {enabled!r}")
        new = dict(self.config)
        for key, value in check_gains(type(self), changes, "supervisor").items():
            arr = np.asarray(value, dtype=float).reshape(-1)
            if arr.size not in (1, self.n):
                raise ValueError(f"supervisor.{key}: need one value or {self.n} (one per actuator: "
                                 f"{', '.join(self.names)}), got {arr.size}")
            new[key] = np.broadcast_to(arr, (self.n,)).copy()
        self.config, self.enabled = new, bool(enabled)
        self._cfg = np.ascontiguousarray(np.vstack([new[key] for key in CONFIG_ROWS] + [self.low, self.high, self.limit]))

    def settings(self) -> dict:
        """The configuration as plain values (lists per actuator): what the node declares."""
        return {key: [float(x) for x in value] for key, value in self.config.items()}

    # -- state -----------------------------------------------------------------------------------
    def reset(self) -> str:
        """Clear a trip and every timer (the owner resets its law: it did not run while tripped);
        → a one-line account."""
        was = getattr(self, "trip", None)
        self.trip: Trip | None = None
        self._restart = self._restart or was is not None
        # per actuator (_check_state/_check_command): the t a saturation episode began, the t of the
        # last saturated sample, the t a chamber reached pressure_limit, the velocity estimate, the
        # previous length
        # previous length, the smallest tracking error outside the tolerance and when it was seen,
        # the distance to the nearer end of travel, the speed towards it and its direction (±1)
        self._state = np.vstack([np.full(self.n, np.nan), np.full(self.n, -np.inf), np.full(self.n, np.nan),
                                 np.zeros(self.n), np.full(self.n, np.nan), np.full(self.n, np.inf),
                                 np.full(self.n, np.nan), np.full(self.n, np.inf), np.zeros(self.n),
                                 np.zeros(self.n)])
        self._t = None                                   # t of the previous sample
        self._measured = None                            # which values the first sample had (NaN: not measured)
        self.last_check = None                           # (t, tracking |e|) of the last sample
        return "supervisor reset" + (f" (it had tripped: {was.reason})" if was is not None else " (it had not tripped)")

    @property
    def tripped(self) -> bool:
        return self.trip is not None

    # -- the control step ------------------------------------------------------------------------
    def supervise(self, measurement, reference, compute, step=None, joints: bool = True) -> np.ndarray:
        """The command of this control step: ``compute()`` (the law's) if the loop is under
        control, neutral valves after a trip. ``joints``: the law reads joint_states (q, q̇ are
        checked for non-finite values only then: the controller node gives NaN to a law that
        does not)."""
        if not self.enabled:
            return compute()
        if self.trip is not None:
            return np.zeros(self.n)
        if self._restart:
            self._restart = False
            if self.restart is not None:
                self.restart()
        m = measurement
        t = float(m.t)
        found = self._check_state(t, m, reference, joints)
        volts = None
        if found is None:
            volts = np.asarray(compute(), dtype=float)
            found = self._check_command(t, volts)
        self._t = t
        if found is not None:
            self._trip(step, t, *found)
            return np.zeros(self.n)
        return volts

    def _check_state(self, t, m, reference, joints):
        rows = (("length", m.length), ("velocity", m.velocity), ("p_a", m.p_a), ("p_b", m.p_b), ("spool", m.spool))
        if joints:
            rows += (("q", m.q), ("qd", m.qd))
        arrays = [(key, np.asarray(v, dtype=float).reshape(-1)) for key, v in rows]
        if self._measured is None:
            self._measured = {key: ~np.isnan(v) for key, v in arrays}
        for key, values in arrays:
            measured = self._measured.get(key)
            i = _first_bad(values, measured if measured is not None and measured.shape == values.shape
                           else np.zeros(values.shape, np.bool_))
            if i >= 0:
                return self._non_finite(f"measured {key}", i, values[i], len(values) == self.n)
        has_ref = reference is not None
        l_d = self._no_ref
        if has_ref:
            ref = np.asarray(reference, dtype=float)
            if not np.all(np.isfinite(ref)):
                r, j = np.argwhere(~np.isfinite(ref))[0]
                return ("non-finite", None, float(ref[r, j]), np.nan,
                        f"reference row {r} joint {j} = {ref[r, j]} (not finite)")
            l_d = np.asarray(self.model.actuator_lengths(ref[0], ref[1])[0], dtype=float)
        rule, i, value, bound, extra = _check_state(t, np.nan if self._t is None else self._t, arrays[0][1],
                                                    arrays[1][1], arrays[2][1], arrays[3][1], l_d, has_ref,
                                                    self._cfg, self._state, self.peaks_array)
        if rule == TRACKING:
            return ("tracking", i, value, bound, f"tracking error of {self.labels[i]} {self._q(i, value)} > path "
                    f"tolerance {self._q(i, bound)}, not shrinking for {extra:.3g} s")
        if rule == PRESSURE:
            return ("pressure", i, value, bound, f"chamber pressure of {self.labels[i]} {value / 1e5:.4g} bar ≥ "
                    f"{bound / 1e5:.4g} bar (near its relief setting) for {extra:.3g} s ≥ "
                    f"{self.config['pressure_time'][i]:.3g} s")
        return None

    def _check_command(self, t, volts):
        if volts.shape != (self.n,) or not np.all(np.isfinite(volts)):
            bad = np.flatnonzero(~np.isfinite(volts.reshape(-1)))
            i = int(bad[0]) if bad.size else None
            return ("non-finite", i if volts.shape == (self.n,) else None, float(volts.reshape(-1)[i]) if i is not None
                    else np.nan, np.nan, f"the controller's command {volts.tolist()} is not {self.n} finite volts")
        rule, i, held, limit, extra = _check_command(t, np.nan if self._t is None else self._t, volts, self._cfg,
                                                     self._state, self.peaks_array)
        if rule == STOP:
            return ("stop", i, held, limit, f"{self.labels[i]} {self._q(i, max(extra, 0.0))} from its end of travel, "
                    f"approaching at {self._q(i, held)}/s > {self._q(i, limit)}/s and driven towards it "
                    f"({volts[i]:+.3g} V)")
        if rule == SATURATION:
            return ("saturation", i, held, limit, f"valve of {self.labels[i]} at its limit (±{self.limit[i]:g} V) for "
                    f"{held:.3g} s > saturation time {limit:.3g} s")
        return None

    def _non_finite(self, what, i, value, per_actuator):
        name = self.labels[i] if per_actuator else f"index {i}"
        return ("non-finite", i if per_actuator else None, float(value), np.nan, f"{what} of {name} = {value}")

    def _q(self, i, value) -> str:
        """A length (m) or an angle (rad) of actuator i as text."""
        unit = "m" if self.model.hyd.params.kind[i] == CYLINDER else "rad"
        return f"{value:.4g} {unit}"

    def _trip(self, step, t, rule, i, value, bound, text):
        where = f"step {step}, t = {t:.4f} s" if step is not None else f"t = {t:.4f} s"
        reason = f"supervisor trip ({where}): {text} — valves to neutral until reset"
        self.trip = Trip(step, t, rule, None if i is None else self.names[i], value, bound, reason)
        self.trips += 1
        if self.log is not None:
            self.log(reason)
        if self.on_trip is not None:
            self.on_trip(self.trip)

    def margins(self) -> dict:
        """Per rule, the largest value seen since construction as a fraction of its bound, per
        actuator (1 is the bound: a trip) — how far a run stayed from tripping."""
        return {rule: self.peaks_array[k].copy() for k, rule in enumerate(PEAKS)}


# -- the per-step checks, compiled (a few µs at every control step) ---------------------------------
CONFIG_ROWS = ("tracking_error", "tracking_time", "saturation_time", "saturation_gap", "pressure_limit", "pressure_time",
               "stop_margin", "stop_speed", "velocity_filter")
(C_TRACK, C_TRACK_TIME, C_SAT_TIME, C_SAT_GAP, C_P_LIMIT, C_P_TIME, C_MARGIN, C_SPEED, C_VFILTER, C_LOW,
 C_HIGH, C_VALVE) = range(12)
S_SAT_START, S_SAT_LAST, S_P_START, S_RATE, S_LENGTH, S_E_BEST, S_E_BEST_T, S_GAP, S_TOWARDS, S_DIR = range(10)
PEAKS = ("tracking", "saturation", "pressure", "stop")
NONE, TRACKING, PRESSURE, STOP, SATURATION = range(5)


@njit(cache=True)
def _first_bad(values, measured):
    """The first index holding ±inf, or NaN where ``measured``; -1 if none."""
    for i in range(values.shape[0]):
        v = values[i]
        if np.isinf(v) or (np.isnan(v) and measured[i]):
            return i
    return -1


@njit(cache=True)
def _check_state(t, t_prev, length, velocity, p_a, p_b, l_d, has_ref, C, S, P):
    """Tracking error, chamber pressure and end of travel of one sample (state S, peaks P updated)
    → (rule, actuator, value, bound, extra): the first rule that trips, NONE if none."""
    n = length.shape[0]
    dt = t - t_prev                                    # NaN at the first sample
    if has_ref:
        worst, k = 0.0, -1
        for i in range(n):
            e, bound = abs(l_d[i] - length[i]), C[C_TRACK, i]
            ratio = e / max(bound, 1e-300)
            P[0, i] = max(P[0, i], ratio)
            if e <= bound:
                S[S_E_BEST, i] = np.inf
                continue
            if e < S[S_E_BEST, i] - 0.01 * bound:           # getting closer: a new smallest error
                S[S_E_BEST, i], S[S_E_BEST_T, i] = e, t
            elif S[S_E_BEST, i] == np.inf:
                S[S_E_BEST, i], S[S_E_BEST_T, i] = e, t
            if t - S[S_E_BEST_T, i] >= C[C_TRACK_TIME, i] and ratio > worst:
                worst, k = ratio, i
        if k >= 0:
            return TRACKING, k, abs(l_d[k] - length[k]), C[C_TRACK, k], t - S[S_E_BEST_T, k]
    for i in range(n):
        pa, pb = p_a[i], p_b[i]                          # NaN: not measured
        p = pb if np.isnan(pa) else (pa if np.isnan(pb) else max(pa, pb))
        if p >= C[C_P_LIMIT, i]:
            if np.isnan(S[S_P_START, i]):
                S[S_P_START, i] = t
            held = t - S[S_P_START, i]
            P[2, i] = max(P[2, i], held / max(C[C_P_TIME, i], 1e-300))
            if held >= C[C_P_TIME, i]:
                return PRESSURE, i, p, C[C_P_LIMIT, i], held
        else:
            S[S_P_START, i] = np.nan
    for i in range(n):
        rate = velocity[i]
        if not np.isfinite(rate):                        # not measured: a filtered difference
            if np.isfinite(S[S_LENGTH, i]) and dt > 0.0:
                a = dt / (C[C_VFILTER, i] + dt)
                S[S_RATE, i] += a * ((length[i] - S[S_LENGTH, i]) / dt - S[S_RATE, i])
            rate = S[S_RATE, i]
        S[S_LENGTH, i] = length[i]
        below, above = length[i] - C[C_LOW, i], C[C_HIGH, i] - length[i]
        if below < above:                                 # towards the nearer end: + (checked with the command)
            S[S_GAP, i], S[S_TOWARDS, i], S[S_DIR, i] = below, -rate, -1.0
        else:
            S[S_GAP, i], S[S_TOWARDS, i], S[S_DIR, i] = above, rate, 1.0
    return NONE, -1, 0.0, 0.0, 0.0


@njit(cache=True)
def _check_command(t, t_prev, volts, C, S, P):
    """An end of travel approached at speed while the command still drives towards it, and the
    saturation time of each valve (state S, peaks P updated) → (rule, actuator, value, bound,
    extra): STOP (speed, stop_speed, distance), SATURATION (the longest time at the limit over
    saturation_time), else NONE."""
    for i in range(volts.shape[0]):
        gap = S[S_GAP, i]
        if np.isfinite(gap) and gap <= C[C_MARGIN, i] and volts[i] * S[S_DIR, i] > 0.0:
            towards = S[S_TOWARDS, i]
            P[3, i] = max(P[3, i], towards / max(C[C_SPEED, i], 1e-300))
            if towards > C[C_SPEED, i]:
                return STOP, i, towards, C[C_SPEED, i], gap
    k, worst = -1, 0.0
    for i in range(volts.shape[0]):
        sat = abs(volts[i]) >= C[C_VALVE, i] * (1.0 - 1e-9)
        # time off the limit before this sample (saturated now) or up to it (not saturated)
        off = ((t if np.isnan(t_prev) else t_prev) if sat else t) - S[S_SAT_LAST, i]
        ended = off > C[C_SAT_GAP, i] + 1e-12
        held = 0.0
        if sat:
            if np.isnan(S[S_SAT_START, i]) or ended:
                S[S_SAT_START, i] = t
            S[S_SAT_LAST, i] = t
            held = t - S[S_SAT_START, i]
        elif ended:
            S[S_SAT_START, i] = np.nan
        P[1, i] = max(P[1, i], held / max(C[C_SAT_TIME, i], 1e-300))
        if held > C[C_SAT_TIME, i] and held > worst:
            k, worst = i, held
    if k >= 0:
        return SATURATION, k, worst, C[C_SAT_TIME, k], 0.0
    return NONE, -1, 0.0, 0.0, 0.0


# -- the defaults of a robot ------------------------------------------------------------------------
def travel(model):
    """Per actuator (low, high, travel, no-load speed) in the ``length`` row's units: a cylinder's
    pin-to-pin lengths at its ends of stroke (its end stops: a URDF joint limit inside the stroke
    is the trajectory's bound, not a stop), a motor's angles at its joint's URDF limits (serial
    robots; ±inf without); its no-load speed at full opening with the whole supply drop on one
    metering edge (m/s, rad/s)."""
    p = model.hyd.params
    n = len(p)
    cyl = np.asarray(p.kind) == CYLINDER
    low = np.where(cyl, p.retracted_length, -np.inf).astype(float)
    high = np.where(cyl, p.retracted_length + p.stroke, np.inf).astype(float)
    robot = getattr(model, "robot", None)
    if robot is not None and len(model.joint_names) == n:
        lo, hi = np.asarray(robot.model.lowerPositionLimit, float), np.asarray(robot.model.upperPositionLimit, float)
        q0 = np.clip(np.zeros(n), lo, hi)
        for i in range(n):
            if cyl[i] or not (np.isfinite(lo[i]) and np.isfinite(hi[i]) and hi[i] > lo[i]):
                continue
            ends = []
            for value in (lo[i], hi[i]):
                q = q0.copy()
                q[i] = value
                ends.append(float(model.actuator_lengths(q, np.zeros(n))[0][i]))
            low[i], high[i] = min(ends), max(ends)
    span = high - low
    drop = max(model.supply_pressure() - float(model.hyd.fluid.tank_pressure), 0.0)
    size = np.where(cyl, p.area_a, p.displacement)
    speed = np.asarray(p.k_pa, float) * np.sqrt(drop) / np.where(size > 0, size, np.inf)
    return low, high, span, speed


def relief_setting(model) -> np.ndarray:
    """Per actuator the pressure its relief opens at (Pa abs): the port relief's cracking pressure,
    else the supply's (a pump's relief cracking pressure; an ideal constant supply's pressure)."""
    p = model.hyd.params
    supply = model.hyd.supply
    line = float(getattr(supply, "cracking", None) or supply.pressure)
    return np.where(np.asarray(p.relief_pressure) > 0, p.relief_pressure, line).astype(float)


def derived_config(model, extents=None) -> dict:
    """The default configuration of ``model`` (module docstring): tracking error and stop margin as
    fractions of each actuator's travel (a motor without joint limits: of 2π rad), the stop speed
    a fraction of its no-load speed, the saturation time twice the time to run the travel at that
    speed (at least 1 s), the pressure limit a fraction of its relief setting."""
    low, high, span, speed = extents or travel(model)
    span = np.where(np.isfinite(span) & (span > 0), span, FALLBACK_TRAVEL)
    defaults = {key: g.default for key, g in Supervisor.GAINS.items()}
    # a valve fully open for longer than its actuator needs to run the whole travel twice is not
    # moving it where it points: stalled, pushing, or chattering between the limits
    traverse = np.where(speed > 0, span / np.where(speed > 0, speed, 1.0), np.inf)
    defaults.update(tracking_error=TRACKING_FRACTION * span, stop_margin=STOP_MARGIN_FRACTION * span,
                    saturation_time=np.clip(SATURATION_TRAVERSALS * traverse, SATURATION_FLOOR, 1e3),
                    stop_speed=STOP_SPEED_FRACTION * speed, pressure_limit=PRESSURE_FRACTION * relief_setting(model))
    return {k: [float(x) for x in np.atleast_1d(v)] if np.ndim(v) else float(v) for k, v in defaults.items()}


__all__ = ["Supervisor", "Trip", "derived_config", "relief_setting", "travel"]
