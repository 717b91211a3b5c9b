"""Hydraulic actuator descriptions: YAML → the parameter records of :mod:`hydro_sim.actuator` (no rclpy).

Units are SI inside (m, m², m³, Pa, N, N·m, s). Each robot YAML has a ``hydraulics`` section with
``fluid``, ``supply`` (constant, or a pump: :class:`Supply`) and ``actuators`` (cylinders and
motors by name, each with its valve and optional relief, leakage, friction, end stops, held ports
and initial chamber pressures). Its schema is :class:`hydro_common.descriptions.Hydraulics`, the
reference of every key, default, unit and range is docs/CONFIG.md (generated from it); the
schema rejects unknown keys (with the nearest valid name), wrong types and out-of-range values,
this module the relations between values (``area_b ≤ area_a``, ``rod < bore``, …).

Valve flow gains: ``k_q`` (m³/s/√Pa at full opening, per edge or one value for all), a rated flow
(``rated_flow`` at ``rated_pressure_drop`` per edge), or the orifice form of fluid-power simulators
(``discharge_coefficient`` C_q, ``density`` ρ, ``spool_diameter`` d, ``area_gradient_fraction`` f
per edge, ``max_opening`` x_v,max): k = C_q·π·d·f·x_v,max·√(2/ρ).
"""
from __future__ import annotations

import math

import numpy as np

from hydro_common.descriptions import ConstantSupply, Cylinder, Fluid, Hydraulics, Motor, PumpSupply, Valve
from hydro_common.errors import ModelError
from hydro_common.schema import validate

from . import kernels as K
from .actuator import (CYLINDER, MOTOR, ActuatorParams, FluidParams, chamber_volumes, content_for_pressure,
                       effective_areas, records)

EDGES = ("PA", "AT", "PB", "BT")
_ACTUATOR = Hydraulics.model_fields["actuators"].annotation.__args__[1]   # cylinder | motor, by type
_SUPPLY = Hydraulics.model_fields["supply"].annotation                      # constant | pump, by type


def fluid_params(spec: dict | Fluid | None, where="hydraulics.fluid"):
    """The :data:`~hydro_sim.actuator.FluidParams` record of a ``fluid`` section (defaults: mineral
    oil, β 1.5 GPa, 1 bar tank and atmosphere, 20 mbar vapour pressure, 0.5 bar laminar region)."""
    spec = validate(Fluid, spec or {}, where)
    f = records(FluidParams)[0]
    f.bulk_modulus = spec.bulk_modulus
    f.bulk_modulus_slope = spec.bulk_modulus_slope
    f.atmospheric_pressure = spec.atmospheric_pressure
    f.vapour_pressure = spec.vapour_pressure
    f.tank_pressure = spec.tank_pressure
    f.laminar_transition = spec.laminar_transition
    if not f.vapour_pressure < f.atmospheric_pressure <= f.tank_pressure * 10:
        raise ModelError(f"{where}: need vapour_pressure < atmospheric_pressure")
    return f


def flow_gains(spec: dict | Valve, where: str) -> np.ndarray:
    """Per-edge k (m³/s/√Pa at full opening) in the order PA, AT, PB, BT, from the valve's form:
    ``k_q``, ``rated_flow`` at ``rated_pressure_drop``, or the orifice form."""
    v = validate(Valve, spec, where)
    if v.k_q is not None:
        k = v.k_q
    elif v.rated_flow is not None:
        k = [v.rated_flow / math.sqrt(v.rated_pressure_drop)] * 4
    else:
        k = [v.discharge_coefficient * math.pi * v.spool_diameter * f * v.max_opening * math.sqrt(2.0 / v.density)
             for f in v.area_gradient_fraction]
    return np.array(k, dtype=float)


class ActuatorSpec:
    """One valve-controlled actuator from its YAML: ``params``, its
    :data:`~hydro_sim.actuator.ActuatorParams` record, plus its name, kind, ``initial_pressures``
    ([p_A, p_B] Pa abs, or None: holding the load) and ``position_at_zero`` (x at joint position 0
    of a direct or reducer transmission)."""

    def __init__(self, name: str, spec: dict | Cylinder | Motor, where: str):
        self.name = name
        spec = validate(_ACTUATOR, spec, where)
        p = self.params = records(ActuatorParams)[0]
        self.kind = spec.type
        self.initial_pressures = None if spec.initial_pressures is None else tuple(spec.initial_pressures)
        self.position_at_zero = spec.position_at_zero
        if spec.type == "cylinder":
            p.kind = CYLINDER
            if spec.area_a is not None:       # seed 002 gives areas
                p.area_a, p.area_b = spec.area_a, spec.area_b
                if p.area_b > p.area_a:
                    raise ModelError(f"{where}.area_b: must not exceed area_a")
            else:
                bore, rod = spec.bore, 0.0 if spec.rod is None else spec.rod
                if not rod < bore:
                    raise ModelError(f"{where}.rod: need 0 ≤ rod < bore")
                p.area_a = math.pi * bore**2 / 4
                p.area_b = p.area_a - math.pi * rod**2 / 4
            p.stroke = spec.stroke
            p.volume_a = 0.05 * p.area_a * p.stroke + 1e-6 if spec.dead_volume_a is None else spec.dead_volume_a
            p.volume_b = 0.05 * p.area_b * p.stroke + 1e-6 if spec.dead_volume_b is None else spec.dead_volume_b
            p.end_stops = 1.0 if spec.end_stop.enabled else 0.0
            p.retracted_length = spec.retracted_length
        else:
            p.kind = MOTOR
            if spec.displacement_cm3_rev is not None:
                p.displacement = spec.displacement_cm3_rev * 1e-6 / (2 * math.pi)
            else:
                p.displacement = spec.displacement
            p.volume_a = spec.volume_a
            p.volume_b = p.volume_a if spec.volume_b is None else spec.volume_b
        valve = spec.valve
        p.k_pa, p.k_at, p.k_pb, p.k_bt = flow_gains(valve, f"{where}.valve")
        p.lap_pa, p.lap_at, p.lap_pb, p.lap_bt = valve.laps
        p.input_range = valve.input_range
        dyn = valve.dynamics
        p.valve_order = dyn.order
        if dyn.order == 2:
            p.valve_omega, p.valve_zeta = dyn.omega_n, dyn.zeta
        else:
            p.valve_tau = dyn.time_constant
        p.driver_tau = valve.driver_lag
        relief = spec.relief
        if relief is not None:
            p.relief_pressure = relief.cracking_pressure
            p.relief_rise = 0.05 * p.relief_pressure if relief.pressure_rise is None else relief.pressure_rise
            p.relief_gain = relief.rated_flow / math.sqrt(p.relief_pressure + p.relief_rise)   # full open at p_c + Δp
        for port in ("a", "b"):
            held = getattr(spec.ports, port)
            if held is not None:
                setattr(p, f"source_{port}", held.pressure)
        p.leak_internal = spec.leakage.internal
        p.leak_external = spec.leakage.external
        fr = spec.friction
        p.coulomb = fr.coulomb
        p.static = p.coulomb if fr.static is None else fr.static
        p.stribeck_velocity = fr.stribeck_velocity
        p.viscous = fr.viscous
        p.smoothing_velocity = fr.smoothing_velocity
        if fr.model == "lugre":
            p.lugre = 1.0
            p.sigma0 = fr.sigma0
            p.sigma1 = fr.sigma1
            p.sigma2 = p.viscous if fr.sigma2 is None else fr.sigma2


class Supply:
    """Ideal constant-pressure source, or a hydraulic power unit shared by all actuators: fixed-
    displacement pump (flow ``pump_flow``) less its leakage, supply line of volume ``line_volume``
    with the fluid's bulk modulus, pressure-relief valve opening from ``cracking_pressure`` to fully
    open at ``full_open_pressure`` with first-order dynamics (``relief_time_constant``).

    Pump leakage (``leakage``, C_leak in m³/(s·Pa)) follows the linear (laminar) leakage law of
    pump models, Q_leak = C_leak·p with p the pressure across the pump, here p_s − p_tank
    (Merritt, *Hydraulic Control Systems*, 1967: a pump's internal and external leakage
    coefficients C_ip, C_ep): the line receives Q_pump − C_leak·(p_s − p_tank). A pump's
    ``pressure`` (the line's initial pressure) defaults to its cracking pressure and vice versa."""

    def __init__(self, spec: dict | ConstantSupply | PumpSupply, where="hydraulics.supply"):
        spec = validate(_SUPPLY, spec, where)
        self.kind = spec.type
        self.leakage = 0.0
        if self.kind == "constant":
            self.pressure = spec.pressure
            return
        self.pressure = spec.cracking_pressure if spec.pressure is None else spec.pressure
        self.pump_flow = spec.pump_flow
        self.leakage = spec.leakage
        self.line_volume = spec.line_volume
        self.cracking = self.pressure if spec.cracking_pressure is None else spec.cracking_pressure
        self.full_open = 1.1 * self.cracking if spec.full_open_pressure is None else spec.full_open_pressure
        if not self.full_open > self.cracking:
            raise ModelError(f"{where}: full_open_pressure must exceed cracking_pressure")
        self.relief_gain = spec.relief_flow_gain
        self.relief_tau = spec.relief_time_constant


class HydraulicSystem:
    """All actuators of one machine plus fluid and supply.

    ``params`` (record array, ``params[i].area_a``) and ``fluid`` (record) are what the plain
    functions of :mod:`hydro_sim.actuator` take; ``P`` and ``fluid_array`` are the same memory as
    plain structured arrays, what the compiled bank of :mod:`hydro_sim.kernels` takes.
    """

    def __init__(self, spec: dict | Hydraulics, names: list[str], where: str = "hydraulics"):
        if spec is None:
            raise ModelError(f"{where}: missing section")
        spec = validate(Hydraulics, spec, where)
        self.fluid_array = np.zeros(1, dtype=FluidParams)
        self.fluid_array[0] = fluid_params(spec.fluid, f"{where}.fluid")
        self.fluid = self.fluid_array.view(np.recarray)[0]
        self.supply = Supply(spec.supply, f"{where}.supply")
        acts = spec.actuators
        missing = [n for n in names if n not in acts]
        extra = [n for n in acts if n not in names]
        if missing or extra:
            raise ModelError(f"{where}.actuators: need exactly {names} (missing {missing}, unknown {extra})")
        self.specs = [ActuatorSpec(n, acts[n], f"{where}.actuators.{n}") for n in names]
        self.P = np.zeros(len(names), dtype=ActuatorParams)
        for i, s in enumerate(self.specs):
            self.P[i] = s.params
        self.params = self.P.view(np.recarray)
        for i, s in enumerate(self.specs):    # each spec's record is now a view of its row
            s.params = self.params[i]
        self.input_range = self.params.input_range.copy()
        self.names = names

    def initial_states(self, x, effort, p_supply):
        """Kernel state rows at rest: an actuator with ``initial_pressures`` [p_A, p_B] (its YAML
        key) starts at those pressures; the others hold their ``effort`` (actuator force/torque):
        the chamber that carries the load is pressurised, the other sits at half supply."""
        n = len(self.specs)
        S = np.zeros((n, K.N_STATES))
        f = self.fluid
        p_atm = f.atmospheric_pressure
        for i, a in enumerate(self.params):
            v_a, v_b = chamber_volumes(a, float(x[i]))
            a_a, a_b = effective_areas(a)
            g_mid = 0.5 * (p_supply - p_atm)
            g_b = g_mid
            g_a = (effort[i] + g_b * a_b) / a_a
            if g_a > p_supply - p_atm:
                g_a = p_supply - p_atm
                g_b = (g_a * a_a - effort[i]) / a_b
            elif g_a < 0:
                g_a = 0.0
                g_b = (g_a * a_a - effort[i]) / a_b
            if self.specs[i].initial_pressures is not None:
                p_a, p_b = self.specs[i].initial_pressures
            else:
                p_a, p_b = p_atm + g_a, p_atm + g_b
            S[i, K.MA] = content_for_pressure(p_a, v_a, f)
            S[i, K.MB] = content_for_pressure(p_b, v_b, f)
        return S
