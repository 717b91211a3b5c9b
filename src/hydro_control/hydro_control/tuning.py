"""PID tuning by relay feedback (Åström & Hägglund 1984), run in-process on the plant (no rclpy).

The relay experiment replaces the controller by u = u₀ + d·sign(e) (e = setpoint − measurement, in the
PID's gain units: mm or N, see :mod:`hydro_control.pid`); the loop settles into a limit cycle whose
period is close to the ultimate period P_u (the phase crossover, arg G(jω) = −180°), and the
describing function of the relay gives the ultimate gain K_u = 4d/(π·a), a the amplitude of the
measured oscillation (half its peak-to-peak). The relay needs no model and keeps the oscillation
bounded by d — safer on a real bench than the Ziegler–Nichols ultimate-gain experiment (raising a P
gain to the stability limit), which :func:`sustained_oscillation` runs for the check.

Tuning rules from (K_u, P_u), K_i = K_p/T_i, K_d = K_p·T_d (:func:`pid_from_ultimate`):

* ``"zn"`` — Ziegler–Nichols: PID K_p = 0.6 K_u, T_i = P_u/2, T_d = P_u/8; PI K_p = 0.45 K_u,
  T_i = P_u/1.2;
* ``"tyreus-luyben"`` — Tyreus–Luyben (1992): PID K_p = K_u/2.2, T_i = 2.2 P_u, T_d = P_u/6.3;
  PI K_p = K_u/3.2, T_i = 2.2 P_u. ZN's quarter-decay aim overshoots heavily on the bench, whose valve →
  position path is an integrator (a PI on an integrator overshoots by construction); Tyreus–Luyben
  is the rule the hydroid-pid experiment uses for its tuned gains.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal

from .base import Measurement
from .pid import PIDController


@dataclass
class RelayResult:
    ultimate_gain: float      # K_u, V per gain unit (V/mm or V/N)
    ultimate_period: float    # P_u, s
    amplitude: float          # a, half peak-to-peak of the measurement in the last periods
    relay: float              # d, V
    periods: int              # full periods averaged
    t: np.ndarray
    y: np.ndarray
    u: np.ndarray

    @property
    def ultimate_frequency(self) -> float:
        return 2 * np.pi / self.ultimate_period


def relay_experiment(plant, mode: str = "position", relay: float = 3.0, setpoint: float | None = None,
                     duration: float = 6.0, settle: float = 2.0, bias: float = 0.0,
                     hysteresis: float = 0.0) -> RelayResult:
    """Relay feedback on the first actuator of ``plant`` (the bench) from its current state.
    ``setpoint`` in gain units (mm of cylinder length, N); default: the current measurement.
    The first ``settle`` s are discarded; P_u is the mean spacing of the upward zero crossings of e
    after that, a the mean half peak-to-peak per period."""
    pid = PIDController(plant, dt=plant.dt, mode=mode, target=0.0)       # only its measurement path
    measure = pid.measured_position if mode == "position" else pid.measured_force
    n = len(plant.hyd.specs)
    y0 = float(measure(Measurement.from_plant(plant))[0])
    r = y0 if setpoint is None else float(setpoint)
    steps = int(round(duration / plant.dt))
    t, y, u = np.empty(steps), np.empty(steps), np.empty(steps)
    state = 1.0
    for k in range(steps):
        m = Measurement.from_plant(plant)
        yk = float(measure(m)[0])
        e = r - yk
        if e > hysteresis:
            state = 1.0
        elif e < -hysteresis:
            state = -1.0
        volts = np.zeros(n)
        volts[0] = bias + relay * state
        t[k], y[k], u[k] = m.t, yk, volts[0]
        plant.step(volts)
    keep = t >= t[0] + settle
    tk, ek = t[keep], r - y[keep]
    up = np.flatnonzero((ek[:-1] < 0) & (ek[1:] >= 0))
    if len(up) < 3:
        raise RuntimeError(f"relay experiment: no sustained oscillation in {duration} s "
                           f"({len(up)} upward crossings after {settle} s)")
    # crossing times interpolated between the samples
    tc = tk[up] + (tk[up + 1] - tk[up]) * (-ek[up]) / (ek[up + 1] - ek[up])
    period = float(np.mean(np.diff(tc)))
    amps = [0.5 * (y[keep][a:b].max() - y[keep][a:b].min()) for a, b in zip(up[:-1], up[1:])]
    amp = float(np.mean(amps))
    ku = 4.0 * relay / (np.pi * np.sqrt(max(amp ** 2 - hysteresis ** 2, 1e-300)))
    return RelayResult(ku, period, amp, relay, len(up) - 1, t, y, u)


RULES = {
    # rule: {kind: (K_p / K_u, T_i / P_u, T_d / P_u)}
    "zn": {"pid": (0.6, 0.5, 0.125), "pi": (0.45, 1 / 1.2, 0.0), "p": (0.5, np.inf, 0.0)},
    "tyreus-luyben": {"pid": (1 / 2.2, 2.2, 1 / 6.3), "pi": (1 / 3.2, 2.2, 0.0)},
}


def pid_from_ultimate(ku: float, pu: float, rule: str = "tyreus-luyben", kind: str = "pi",
                      mode: str = "position") -> dict:
    """Gains for :class:`hydro_control.pid.PIDController` (``<mode>_kp``, ``_ki``, ``_kd``) from the
    ultimate gain and period by ``rule`` ('zn', 'tyreus-luyben') and ``kind`` ('pid', 'pi', 'p')."""
    if rule not in RULES or kind not in RULES[rule]:
        raise ValueError(f"unknown tuning rule {rule!r}/{kind!r} (known: "
                         f"{ {r: sorted(k) for r, k in RULES.items()} })")
    a, ti, td = RULES[rule][kind]
    kp = a * ku
    return {f"{mode}_kp": kp, f"{mode}_ki": 0.0 if not np.isfinite(ti) else kp / (ti * pu),
            f"{mode}_kd": kp * td * pu}


def sustained_oscillation(plant, gain: float, mode: str = "position", kick: float = 0.2,
                          duration: float = 3.0):
    """The Ziegler–Nichols check: a P controller of gain ``gain`` (V per gain unit) holding the
    current measurement after a ``kick`` (gain units) of the setpoint. Returns (period, growth): the
    mean spacing of the upward zero crossings of e and the amplitude ratio per period (geometric
    mean over the periods before the valve first saturates and while the amplitude is above 10⁻⁶ of
    the kick): < 1 below the ultimate gain, > 1 above it."""
    pid = PIDController(plant, dt=plant.dt, mode=mode, target=0.0)
    measure = pid.measured_position if mode == "position" else pid.measured_force
    n = len(plant.hyd.specs)
    r = float(measure(Measurement.from_plant(plant))[0]) + kick
    steps = int(round(duration / plant.dt))
    t, e, sat = np.empty(steps), np.empty(steps), np.zeros(steps, bool)
    limit = float(np.asarray(plant.hyd.input_range).reshape(-1)[0])
    for k in range(steps):
        m = Measurement.from_plant(plant)
        e[k] = r - float(measure(m)[0])
        t[k] = m.t
        volts = np.zeros(n)
        volts[0] = np.clip(gain * e[k], -limit, limit)
        sat[k] = abs(gain * e[k]) >= limit
        plant.step(volts)
    up = np.flatnonzero((e[:-1] < 0) & (e[1:] >= 0))
    tc = t[up] + (t[up + 1] - t[up]) * (-e[up]) / (e[up + 1] - e[up])
    amps = []
    for a, b in zip(up[:-1], up[1:]):
        if sat[a:b].any():
            break
        amp = 0.5 * (e[a:b].max() - e[a:b].min())
        if amp < 1e-6 * abs(kick):
            break
        amps.append(amp)
    if len(amps) < 2:
        return float("nan"), float("nan")
    period = float(np.mean(np.diff(tc[:len(amps) + 1])))
    return period, float((amps[-1] / amps[0]) ** (1.0 / (len(amps) - 1)))


def small_signal_model(plant, velocity_gain: float):
    """The bench's linear small-signal model from valve volts to actuator position (gain units per V)
    as a scipy.signal.lti: G(s) = K_v/s · 1/(τ_d s + 1) · ω_n²/(s² + 2ζω_n s + ω_n²) — the driver lag
    and spool dynamics of the plant's own valve record, the load flow as a pure integrator (the oil
    column, ω_h ≈ 3.6·10³ rad/s on hydroid_bench, and the load's c/m are far above the loop's
    bandwidth). ``velocity_gain``: K_v in gain units per s per V."""
    a = plant.hyd.params[0]
    num = [velocity_gain * a.valve_omega ** 2]
    den = np.polymul([1.0, 0.0], np.polymul([a.driver_tau, 1.0] if a.driver_tau > 0 else [1.0],
                                             [1.0, 2 * a.valve_zeta * a.valve_omega, a.valve_omega ** 2]))
    return signal.lti(num, den)


def phase_crossover(system, delay: float = 0.0):
    """(ω_180, |G(jω_180)|) of an lti with an extra pure delay (the sample-and-hold's dt/2): the
    frequency where the phase first reaches −180°, found on a fine grid and refined by bisection."""

    grid = np.logspace(-1, 4, 2000)
    _, h = system.freqresp(grid)
    ph = np.unwrap(np.angle(h)) - grid * delay
    idx = np.flatnonzero(ph <= -np.pi)
    if idx.size == 0:
        raise ValueError("no phase crossover below 1e4 rad/s")
    lo, hi = grid[max(idx[0] - 1, 0)], grid[idx[0]]
    w = optimize.brentq(lambda w: _phase_exact(system, w, delay) + np.pi, lo, hi, xtol=1e-10)
    _, hw = system.freqresp([w])
    return float(w), float(abs(hw[0]))


def _phase_exact(system, w, delay):
    _, h = system.freqresp([w])
    # the model's phase is continuous from −90° (integrator) downwards; angle() wraps at −180°
    ph = np.angle(h[0])
    if ph > 0:
        ph -= 2 * np.pi
    return ph - w * delay
