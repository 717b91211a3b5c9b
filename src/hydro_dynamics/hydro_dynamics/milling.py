"""End-milling cutting force of seed 001 ch. 6 (eq. 6.5–6.9, after Li et al. [2] and Tlusty [34])
as a load disturbance for the platform (no rclpy). The thesis proposes it and never implements or
parameterises it; every number below is ASSUMED and says so.

The model (thesis eq. 6.5–6.9), the cutter split into axial elements of height dz over the axial
depth of cut a, for tooth p (of N) and element k at height z_k:

* eq. 6.6  φ_pk(t) = ω·t + θ_c·z_k + 2π·p/N   (ω spindle rate, θ_c = tan(helix)/R the helix lag
  per unit height; the thesis writes φ = ωt + θ_c z for one tooth, the 2πp/N spacing is implied);
* eq. 6.5  f̃_t = K_t·t_c·dz = K_t·c·sin φ·dz   (t_c = c·sin φ the chip thickness, c the feed per
  tooth = feed speed / (N·n)), only while the tooth is in the cut, φ mod 2π ∈ [φ_entry, φ_exit]
  (the radial immersion; a slot is [0, π]);
* eq. 6.7  f̃_r = K_r·f̃_t, f̃_a = K_a·f̃_t   (the thesis prints f̃_a = K_a·f̃, read as f̃_t);
* eq. 6.8  f̃_x = cos φ·f̃_t + sin φ·f̃_r, f̃_y = sin φ·f̃_t − cos φ·f̃_r, f̃_z = f̃_a   (as printed;
  Fig. 6.2, which fixes the axes, did not survive: x is taken along the feed, z along the cutter
  axis, φ from the axis the thesis measures it from);
* eq. 6.9  F_c = Σ over teeth and elements.

Units: SI — forces N, K_t in N/m² (specific cutting pressure), K_r, K_a dimensionless, lengths m,
feed speed m/s, spindle speed rev/min (converted to rad/s inside), angles rad (helix in degrees).
ASSUMED defaults (typical of aluminium with a Ø10 mm two-flute carbide end mill, not from the
thesis): K_t = 8.0e8 N/m² (800 N/mm²), K_r = 0.3, K_a = 0.1, N = 2, R = 5 mm, helix 30°, slotting.

How it enters the plant: :class:`MillingLoad` along the ``surface`` machining path — the force F_c
acts on the cutter, expressed in the world through the cutting frame (x̂ along the feed, the path's
tangent projected normal to the tool axis; ẑ the tool axis, the platform's z axis R·e_z; ŷ = ẑ × x̂)
at the tool tip x_p + R·ᴾp_tip. :func:`platform_load` turns it into the generalised force on
(z, α, β) by virtual work and into the equivalent axial leg forces Jᵀ·Q (the same J⁻ᵀ map
inverse_dynamics uses); the plant adds them to the actuator forces (``PlatformPlant
.external_leg_force``, held over each plant step), so q̈ = M⁻¹(F_act + Jᵀ·Q_ext − F'(q, q̇)); its x, y
components and the moment about z are taken by the passive support. The surface path puts the
tool tip at the platform origin (tool_length 0), so the cutting force has no moment about the
platform's joints there and loads z through its world-z component; a tool offset ``tool_point``
adds the tilt moments. No controller here knows the load (it is a disturbance).
"""
from __future__ import annotations

import math

import numpy as np

from .parallel import Platform3, rotation
from .surface_path import default_path, feed_law

E_Z = np.array([0.0, 0.0, 1.0])
E_Y = np.array([0.0, 1.0, 0.0])

ASSUMED = {"K_t": 8.0e8, "K_r": 0.3, "K_a": 0.1, "teeth": 2, "radius": 0.005, "helix_deg": 30.0,
           "entry": 0.0, "exit": math.pi}


def milling_force(t, feed_speed: float, axial_depth: float, spindle_rpm: float, *,
              teeth: int = ASSUMED["teeth"], radius: float = ASSUMED["radius"],
              helix_deg: float = ASSUMED["helix_deg"], entry: float = ASSUMED["entry"],
              exit: float = ASSUMED["exit"], K_t: float = ASSUMED["K_t"], K_r: float = ASSUMED["K_r"],
              K_a: float = ASSUMED["K_a"], elements: int = 40, phase: float = 0.0) -> np.ndarray:
    """Cutting force (F_x, F_y, F_z) in N on the cutter at times t (s) — eq. 6.5–6.9; (len(t), 3).

    feed_speed m/s, axial_depth m, spindle_rpm rev/min; ``phase`` is φ of tooth 0 at the
    bottom of the cutter at t = 0."""
    if teeth < 1 or elements < 1 or radius <= 0 or spindle_rpm <= 0:
        raise ValueError("milling_force needs teeth ≥ 1, elements ≥ 1, radius > 0, spindle_rpm > 0")
    if axial_depth < 0 or feed_speed < 0:
        raise ValueError("milling_force needs axial_depth ≥ 0 and feed_speed ≥ 0")
    t = np.atleast_1d(np.asarray(t, dtype=float))
    omega = 2.0 * math.pi * spindle_rpm / 60.0                     # rad/s
    chip = feed_speed / (teeth * spindle_rpm / 60.0)               # c, m per tooth
    dz = axial_depth / elements
    z = (np.arange(elements) + 0.5) * dz                           # element mid-heights
    theta_c = math.tan(math.radians(helix_deg)) / radius           # rad/m
    phi = (omega * t[:, None, None] + theta_c * z[None, None, :]
           + 2.0 * math.pi * np.arange(teeth)[None, :, None] / teeth + phase)       # eq. 6.6
    wrapped = np.mod(phi, 2.0 * math.pi)
    cutting = (wrapped >= entry) & (wrapped <= exit)
    f_t = np.where(cutting, K_t * chip * np.sin(phi) * dz, 0.0)                  # eq. 6.5
    f_r, f_a = K_r * f_t, K_a * f_t                                              # eq. 6.7
    c, s = np.cos(phi), np.sin(phi)
    fx, fy = c * f_t + s * f_r, s * f_t - c * f_r                                  # eq. 6.8
    return np.stack([fx.sum((1, 2)), fy.sum((1, 2)), f_a.sum((1, 2))], axis=-1)   # eq. 6.9


def mean_slot_force(feed_speed: float, axial_depth: float, spindle_rpm: float, *,
                    teeth: int = ASSUMED["teeth"], K_t: float = ASSUMED["K_t"], K_r: float = ASSUMED["K_r"],
                    K_a: float = ASSUMED["K_a"]) -> np.ndarray:
    """Closed-form mean of :func:`milling_force` over a revolution for a slot (entry 0, exit π):
    N·K_t·c·a·(K_r/4, 1/4, K_a/π) (from ⟨sin φ cos φ⟩ = 0, ⟨sin²φ⟩ = 1/4, ⟨sin φ⟩ = 1/π over 2π
    with the tooth cutting half the turn); independent of the helix."""
    chip = feed_speed / (teeth * spindle_rpm / 60.0)
    scale = teeth * K_t * chip * axial_depth
    return scale * np.array([K_r / 4.0, 0.25, K_a / math.pi])


def platform_load(platform: Platform3, q, force_world, point_p=(0.0, 0.0, 0.0)):
    """An external force F (world frame, N) on the platform at ᴾpoint (the tool tip, in P) →
    (Q, f): the generalised force Q on (z, α, β) by virtual work, Q = [F·ẑ, F·(e_α × ρ), F·(e_β × ρ)]
    with ρ = R·ᴾpoint, and the equivalent axial leg forces f = Jᵀ·Q (f·l̇ = Q·q̇ = F·v_point), the
    term the forward dynamics would add to the actuator forces (module docstring)."""
    q = np.asarray(q, dtype=float)
    force = np.asarray(force_world, dtype=float)
    rho = rotation(q[1], q[2]) @ np.asarray(point_p, dtype=float)
    e_alpha = np.array([math.cos(q[2]), 0.0, -math.sin(q[2])])
    gen = np.array([force @ E_Z, force @ np.cross(e_alpha, rho), force @ np.cross(E_Y, rho)])
    return gen, platform.jacobian(q).T @ gen


class MillingLoad:
    """The cutting force of eq. 6.5–6.9 along the ``surface`` machining path as a load disturbance
    on the platform plant (module docstring): ``load(plant)`` sets ``plant.external_leg_force``
    for the step starting at ``plant.t`` from the plant's pose. The feed speed is the path's feed law
    ṡ(t) (ramps included; no cut while ṡ = 0). ASSUMED cutting data (not in the thesis): a 1 mm
    axial depth slot at 6000 rev/min with the :data:`ASSUMED` aluminium / Ø10 mm cutter — a mean
    slot force of ≈ 100 N normal to the feed at the path's 50 mm/s."""

    def __init__(self, platform: Platform3, path=None, axial_depth: float = 1.0e-3, spindle_rpm: float = 6000.0,
                 tool_point=(0.0, 0.0, 0.0), **cutting):
        self.platform = platform
        self.path = default_path() if path is None else path
        self.axial_depth, self.spindle_rpm = float(axial_depth), float(spindle_rpm)
        self.tool_point = np.asarray(tool_point, dtype=float)
        self.cutting = cutting

    CHUNK = 1000                   # steps of the time-only part computed at once

    def _time_part(self, t: float):
        """(F_c in the cutting frame, feed tangent in the world) at t — the part that depends on time
        only, evaluated vectorised on the grid t_k = k·dt in chunks when ``dt`` is set (the plant
        call), else directly."""
        path = self.path
        dt = getattr(self, "dt", None)
        if dt is None:
            times, index = np.array([t]), 0
        else:
            k = int(round(t / dt))
            key = k // self.CHUNK
            if getattr(self, "_chunk", None) is not None and self._chunk[0] == key:
                return self._chunk[1][k - key * self.CHUNK], self._chunk[2][k - key * self.CHUNK]
            times, index = (key * self.CHUNK + np.arange(self.CHUNK)) * dt, k - key * self.CHUNK
        s_jet, _ = feed_law(times - path.start_time, path.length, path.feed, path.ramp)
        feed = s_jet[1]
        # the force is linear in the chip thickness c = feed/(N·n) (eq. 6.5), and so in the feed,
        # which varies along the ramps: F(t; ṡ) = ṡ·F(t; 1 m/s)
        unit = milling_force(times, 1.0, self.axial_depth, self.spindle_rpm, **self.cutting)
        local = np.where(feed[:, None] > 0.0, feed[:, None] * unit, 0.0)
        tangent = path.line(path.parameter(s_jet[0]), 1)
        if dt is not None:
            self._chunk = (key, local, tangent)
        return local[index], tangent[index]

    def world_force(self, t: float, q) -> np.ndarray:
        """F_c (N) in the world frame at time t and platform pose q."""
        f_local, tangent = self._time_part(t)
        if not np.any(f_local):
            return np.zeros(3)
        z_axis = rotation(q[1], q[2]) @ E_Z
        x_axis = tangent - (tangent @ z_axis) * z_axis
        x_axis = x_axis / np.linalg.norm(x_axis)
        y_axis = np.cross(z_axis, x_axis)
        return f_local[0] * x_axis + f_local[1] * y_axis + f_local[2] * z_axis

    def leg_forces(self, t: float, q) -> np.ndarray:
        """The equivalent axial leg forces (N) of the cutting force at (t, q)."""
        return platform_load(self.platform, q, self.world_force(t, q), self.tool_point)[1]

    def __call__(self, plant) -> None:
        self.dt = plant.dt
        k = int(round(plant.t / plant.dt))
        plant.external_leg_force[:] = self.leg_forces(k * plant.dt, plant.y[:3])
