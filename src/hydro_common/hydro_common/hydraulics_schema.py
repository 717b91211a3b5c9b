"""The schema of the ``hydraulics`` section of config/robots/*.yaml (no rclpy), which serial robots,
the parallel platform and the actuator bench share (hydro_common.descriptions): the fluid, the supply
(constant or pump), and per actuator a cylinder or motor with its valve, ports, leakage, friction
and end stops. Built into hydro_sim.hydraulics.HydraulicSystem; physics in hydro_sim.actuator.
docs/CONFIG.md lists every key (tools/gen_config_docs.py). Units SI; pressures Pa absolute unless
marked gauge.
"""
from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BeforeValidator, Discriminator, Field, Tag, model_validator

from .schema import Number, Schema, Vector, exclusive, field, given, invalid

Positive = Annotated[Number, Field(gt=0)]


def _per_edge(value):
    """One value for the four metering edges, or four (PA, AT, PB, BT)."""
    return value if isinstance(value, (list, tuple)) else [value] * 4


def PerEdge(**constraints):
    """Four values (edges PA, AT, PB, BT); one value stands for all four."""
    return Annotated[list[Annotated[Number, Field(**constraints)]], Field(min_length=4, max_length=4),
                     BeforeValidator(_per_edge)]


EDGE_TYPE = "number or [number × 4]"


# -- hydraulics ----------------------------------------------------------------------------------------
class Fluid(Schema):
    """The oil (hydro_sim.actuator.FluidParams)."""
    bulk_modulus: Number = field(1.5e9, gt=0, unit="Pa", desc="β₀, bulk modulus at atmospheric pressure")
    bulk_modulus_slope: Number = field(0.0, ge=0, unit="—", desc="β₁ = dβ/dp (0: constant bulk modulus)")
    atmospheric_pressure: Number = field(1.0e5, gt=0, unit="Pa abs", desc="atmosphere (the rod side of a cylinder, gauge zero)")
    vapour_pressure: Number = field(2.0e3, gt=0, unit="Pa abs",
                                    desc="cavitation: a chamber never falls below it (must be < atmospheric_pressure)")
    tank_pressure: Number = field(1.0e5, gt=0, unit="Pa abs", desc="return line")
    laminar_transition: Number = field(5.0e4, gt=0, unit="Pa", desc="p_tr of the orifice law Q = k·x·Δp/(Δp² + p_tr²)^¼")


class ConstantSupply(Schema):
    """An ideal constant-pressure source."""
    type: Literal["constant"] = field("constant", desc="the default")
    pressure: Number = field(gt=0, unit="Pa abs", desc="supply pressure")


class PumpSupply(Schema):
    """A power unit: fixed-displacement pump into a supply line with a pressure-relief valve."""
    type: Literal["pump"] = field(desc="a power unit")
    pressure: Number = field(None, gt=0, unit="Pa abs", default_doc="cracking_pressure",
                             desc="initial (nominal) line pressure; the relief valve sets the pressure in operation")
    pump_flow: Number = field(gt=0, unit="m³/s", desc="pump flow (displacement × speed)")
    leakage: Number = field(0.0, ge=0, unit="m³/(s·Pa)",
                            desc="pump leakage coefficient C_leak: Q_leak = C_leak·(p_s − p_tank) lost from the delivery")
    line_volume: Number = field(gt=0, unit="m³", desc="supply line volume (compliance with the fluid's bulk modulus)")
    cracking_pressure: Number = field(None, gt=0, unit="Pa abs", default_doc="pressure",
                                      desc="relief valve starts to open")
    full_open_pressure: Number = field(None, gt=0, unit="Pa abs", default_doc="1.1 × cracking_pressure",
                                       desc="relief valve fully open (must exceed cracking_pressure)")
    relief_flow_gain: Number = field(gt=0, unit="m³/(s·√Pa)", desc="relief valve flow gain at full opening")
    relief_time_constant: Number = field(0.005, gt=0, unit="s", desc="first-order lag of the relief valve's opening")

    @model_validator(mode="after")
    def _pressure(self):
        if not given(self, "pressure", "cracking_pressure"):
            raise invalid("give pressure or cracking_pressure (a pump's pressure comes from its relief valve)")
        return self


def _supply_type(value):
    return value.get("type", "constant") if isinstance(value, dict) else getattr(value, "type", None)


Supply = Annotated[Union[Annotated[ConstantSupply, Tag("constant")], Annotated[PumpSupply, Tag("pump")]],
                   Discriminator(_supply_type)]


class ValveDynamics(Schema):
    """Spool dynamics: first order (time_constant) or second order (omega_n, zeta)."""
    order: Literal[1, 2] = field(1, desc="1: first order, 2: second order")
    time_constant: Number = field(0.005, gt=0, unit="s", desc="order 1: spool time constant τ_v")
    omega_n: Number = field(None, gt=0, unit="rad/s", default_doc="required (order 2)", desc="order 2: natural frequency")
    zeta: Number = field(None, gt=0, unit="—", default_doc="required (order 2)", desc="order 2: damping ratio")

    @model_validator(mode="after")
    def _order(self):
        if self.order == 2:
            for key in ("omega_n", "zeta"):
                if getattr(self, key) is None:
                    raise invalid(f"missing key '{key}' (order 2)")
            if given(self, "time_constant"):
                raise invalid("is for order 1", "time_constant")
        elif given(self, "omega_n", "zeta"):
            raise invalid("is for order 2", given(self, "omega_n", "zeta")[0])
        return self


ORIFICE = ("discharge_coefficient", "density", "spool_diameter", "area_gradient_fraction", "max_opening")


class Valve(Schema):
    """The 4/3 servo valve: flow gain in one of three forms, laps, input range, spool dynamics."""
    k_q: PerEdge(gt=0) = field(None, unit="m³/(s·√Pa)", default_doc="—", type_doc=EDGE_TYPE,
                               desc="flow gain at full opening: one value or four (PA, AT, PB, BT)")
    rated_flow: Number = field(None, gt=0, unit="m³/s", default_doc="—", desc="rated flow per edge at rated_pressure_drop")
    rated_pressure_drop: Number = field(None, gt=0, unit="Pa", default_doc="required with rated_flow",
                                        desc="pressure drop per edge of the rated flow")
    discharge_coefficient: Number = field(None, gt=0, unit="—", default_doc="—",
                                          desc="orifice form: C_q; k = C_q·π·d·f·x_v,max·√(2/ρ)")
    density: Number = field(860.0, gt=0, unit="kg/m³", desc="orifice form: ρ")
    spool_diameter: Number = field(None, gt=0, unit="m", default_doc="required (orifice form)", desc="orifice form: d")
    area_gradient_fraction: PerEdge(gt=0) = field([1.0, 1.0, 1.0, 1.0], unit="—", type_doc=EDGE_TYPE,
                                                  desc="orifice form: f, fraction of the spool circumference opened, one or four")
    max_opening: Number = field(None, gt=0, unit="m", default_doc="required (orifice form)", desc="orifice form: x_v,max")
    laps: PerEdge(ge=-1, le=1) = field([0.0, 0.0, 0.0, 0.0], unit="—", type_doc=EDGE_TYPE,
                                       desc="normalised lap per edge (PA, AT, PB, BT): > 0 overlap, < 0 underlap")
    input_range: Number = field(10.0, gt=0, unit="V", desc="valve command at full opening (saturation)")
    dynamics: ValveDynamics = field(ValveDynamics(), desc="spool dynamics")
    driver_lag: Number = field(0.0, ge=0, unit="s", desc="first-order voltage → current driver lag (0: none)")

    @model_validator(mode="after")
    def _form(self):
        form = exclusive(self, {"k_q": ("k_q",), "rated_flow": ("rated_flow", "rated_pressure_drop"),
                                "orifice": ORIFICE})
        if form == "rated_flow" and self.rated_pressure_drop is None:
            raise invalid("missing key 'rated_pressure_drop'")
        if form == "rated_flow" and self.rated_flow is None:
            raise invalid("missing key 'rated_flow'")
        if form == "orifice":
            for key in ("discharge_coefficient", "spool_diameter", "max_opening"):
                if getattr(self, key) is None:
                    raise invalid(f"missing key '{key}' (orifice form)")
        return self


class Relief(Schema):
    """Port relief valves, each port to tank."""
    cracking_pressure: Number = field(gt=0, unit="Pa abs", desc="opening starts")
    pressure_rise: Number = field(None, gt=0, unit="Pa", default_doc="0.05 × cracking_pressure",
                                  desc="rise from cracking to full opening")
    rated_flow: Number = field(gt=0, unit="m³/s", desc="flow at full opening and cracking_pressure + pressure_rise")


class Port(Schema):
    """A port held at a pressure by an ideal source."""
    pressure: Number = field(gt=0, unit="Pa abs", desc="the source's pressure")


class Ports(Schema):
    """Ports held by ideal pressure sources (component tests): the chamber's flows go to the source."""
    a: Port = field(None, default_doc="—", desc="port A")
    b: Port = field(None, default_doc="—", desc="port B")


class Leakage(Schema):
    """Laminar leakage."""
    internal: Number = field(0.0, ge=0, unit="m³/(s·Pa)", desc="C_i, A → B: C_i·(p_A − p_B)")
    external: Number = field(0.0, ge=0, unit="m³/(s·Pa)", desc="C_e, each chamber → tank: C_e·(p − p_tank)")


class Friction(Schema):
    """Coulomb + Stribeck + viscous (tanh-regularised), or LuGre."""
    model: Literal["stribeck", "lugre"] = field("stribeck", desc="friction model")
    coulomb: Number = field(0.0, ge=0, unit="N or N·m", desc="Coulomb level F_c")
    static: Number = field(None, ge=0, unit="N or N·m", default_doc="coulomb", desc="Stribeck peak F_s")
    stribeck_velocity: Number = field(0.01, ge=0, unit="m/s or rad/s", desc="Stribeck velocity v_s (0: no Stribeck term)")
    viscous: Number = field(0.0, ge=0, unit="N·s/m or N·m·s/rad", desc="viscous coefficient")
    smoothing_velocity: Number = field(1e-3, gt=0, unit="m/s or rad/s", desc="tanh regularisation of the Coulomb term")
    sigma0: Number = field(None, gt=0, unit="N/m", default_doc="required (lugre)", desc="LuGre bristle stiffness")
    sigma1: Number = field(0.0, ge=0, unit="N·s/m", desc="LuGre bristle damping")
    sigma2: Number = field(None, ge=0, unit="N·s/m", default_doc="viscous", desc="LuGre viscous coefficient")

    @model_validator(mode="after")
    def _model(self):
        if self.model == "lugre" and self.sigma0 is None:
            raise invalid("missing key 'sigma0' (model: lugre)")
        if self.model == "stribeck" and given(self, "sigma0", "sigma1", "sigma2"):
            raise invalid("is for model: lugre", given(self, "sigma0", "sigma1", "sigma2")[0])
        return self


class EndStop(Schema):
    """Rigid end stops at x = 0 and x = stroke (unilateral constraints: no stiffness or damping)."""
    enabled: bool = field(True, desc="the stops are on")


class _Actuator(Schema):
    valve: Valve = field(desc="the servo valve")
    relief: Relief = field(None, default_doc="none", desc="port relief valves")
    ports: Ports = field(Ports(), desc="ports held at a pressure")
    leakage: Leakage = field(Leakage(), desc="leakage")
    friction: Friction = field(Friction(), desc="friction")
    position_at_zero: Number = field(0.0, unit="m or rad",
                                     desc="serial robots, direct or reducer transmission: x at joint position 0")
    initial_pressures: Vector(2, Positive) = field(None, unit="Pa abs", default_doc="holding the load",
                                                   desc="[p_A, p_B] at start (default: the chamber carrying the "
                                                        "load pressurised, the other at half supply)")


class Cylinder(_Actuator):
    """A differential cylinder: areas (area_a, area_b) or diameters (bore, rod)."""
    type: Literal["cylinder"] = field(desc="cylinder")
    area_a: Number = field(None, gt=0, unit="m²", default_doc="from bore", desc="piston area A_A")
    area_b: Number = field(None, gt=0, unit="m²", default_doc="from bore, rod", desc="annulus area A_B (≤ area_a)")
    bore: Number = field(None, gt=0, unit="m", default_doc="—", desc="piston diameter")
    rod: Number = field(None, ge=0, unit="m", default_doc="0 (with bore)", desc="rod diameter (< bore)")
    stroke: Number = field(gt=0, unit="m", desc="stroke")
    retracted_length: Number = field(0.0, ge=0, unit="m", desc="length pin to pin at x = 0")
    dead_volume_a: Number = field(None, gt=0, unit="m³", default_doc="0.05·A_A·stroke + 1e-6",
                                  desc="chamber A at x = 0 (with the hoses)")
    dead_volume_b: Number = field(None, gt=0, unit="m³", default_doc="0.05·A_B·stroke + 1e-6",
                                  desc="chamber B at x = stroke (with the hoses)")
    end_stop: EndStop = field(EndStop(), desc="rigid end stops")

    @model_validator(mode="after")
    def _areas(self):
        form = exclusive(self, {"areas": ("area_a", "area_b"), "diameters": ("bore", "rod")})
        if form == "areas":
            for key in ("area_a", "area_b"):
                if getattr(self, key) is None:
                    raise invalid(f"missing key '{key}'")
        elif self.bore is None:
            raise invalid("missing key 'bore'")
        return self


class Motor(_Actuator):
    """A hydraulic motor (rotary actuator) with fixed chamber volumes."""
    type: Literal["motor"] = field(desc="motor")
    displacement_cm3_rev: Number = field(None, gt=0, unit="cm³/rev", default_doc="—", desc="displacement per revolution")
    displacement: Number = field(None, gt=0, unit="m³/rad", default_doc="—", desc="displacement per radian")
    volume_a: Number = field(gt=0, unit="m³", desc="chamber A (with the hoses)")
    volume_b: Number = field(None, gt=0, unit="m³", default_doc="volume_a", desc="chamber B")

    @model_validator(mode="after")
    def _displacement(self):
        exclusive(self, {"displacement_cm3_rev": ("displacement_cm3_rev",), "displacement": ("displacement",)})
        return self


Actuator = Annotated[Union[Cylinder, Motor], Field(discriminator="type")]


class Hydraulics(Schema):
    """The hydraulics section (hydro_sim.hydraulics)."""
    fluid: Fluid = field(Fluid(), desc="the oil")
    supply: Supply = field(desc="the supply: type constant (default) or pump")
    actuators: dict[str, Actuator] = field(desc="one entry per actuator, by name")
