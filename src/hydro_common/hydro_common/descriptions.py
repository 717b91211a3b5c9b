"""The schemas of config/robots/*.yaml (no rclpy): serial robots, the parallel platform, the actuator
bench, and the ``hydraulics`` section they share. :func:`validate_description` picks the schema by
the top-level ``type`` and is called by :func:`hydro_common.paths.read_description` (every file read)
and by the constructors that take a description (Robot, Platform3, ActuatorBench, HydraulicSystem).
The reference of every key is docs/CONFIG.md (tools/gen_config_docs.py). Units SI; pressures Pa
absolute unless marked gauge.
"""
from __future__ import annotations

import difflib
from typing import Annotated, Literal, Union

from pydantic import BeforeValidator, Discriminator, Field, Tag, model_validator

from .errors import ModelError
from .schema import Number, Schema, Vector, exclusive, field, given, invalid, validate

Positive = Annotated[Number, Field(gt=0)]
Matrix3 = Vector(3, Vector(3))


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



# -- sensors (hydro_sim.sensors) ------------------------------------------------------------------------
class PositionSensor(Schema):
    """A position transducer: offset, white Gaussian noise, then quantisation to its resolution."""
    resolution: Number = field(0.0, ge=0, unit="m or rad", desc="quantisation step, one count (0: none)")
    noise: Number = field(0.0, ge=0, unit="m or rad", desc="σ of white Gaussian noise per sample")
    offset: Number = field(0.0, unit="m or rad", desc="constant calibration offset added to the reading")


class VelocitySensor(Schema):
    """A velocity measurement, or none (the controller then estimates it: hydro_control.estimation)."""
    measured: bool = field(True, desc="false: no velocity sensor, the reading is NaN (joint_states: empty)")
    noise: Number = field(0.0, ge=0, unit="m/s or rad/s", desc="σ of white Gaussian noise per sample")


class PressureSensor(Schema):
    """A pressure transducer: first-order bandwidth, noise, quantisation, range (clipped)."""
    measured: bool = field(True, desc="false: no transducer, the reading is NaN")
    bandwidth: Number = field(0.0, ge=0, unit="Hz", desc="first-order −3 dB bandwidth (0: ideal)")
    noise: Number = field(0.0, ge=0, unit="Pa", desc="σ of white Gaussian noise per sample")
    resolution: Number = field(0.0, ge=0, unit="Pa", desc="quantisation step (0: none)")
    range: Vector(2) = field(None, unit="Pa abs", default_doc="unlimited", desc="[min, max] the reading is clipped to")


class ValveElectronics(Schema):
    """The command path to the valve: D/A resolution, electronic deadband, hysteresis (play)."""
    resolution: Number = field(0.0, ge=0, unit="V", desc="D/A quantisation step of the command (0: none)")
    deadband: Number = field(0.0, ge=0, unit="V", desc="|u| below it gives 0 V at the valve")
    hysteresis: Number = field(0.0, ge=0, unit="V", desc="width of the play (backlash) operator on the command")


class SensorSet(Schema):
    """One named set of a machine's sensors and delays (hydro_sim.sensors; ``ideal`` is built in)."""
    source: str = field(None, default_doc="—", desc="where the numbers come from")
    revolute: PositionSensor = field(PositionSensor(), desc="revolute joints' position sensors (rad)")
    prismatic: PositionSensor = field(PositionSensor(), desc="prismatic joints' position sensors (m)")
    cylinder: PositionSensor = field(PositionSensor(), desc="cylinders' position (length) sensors (m)")
    motor: PositionSensor = field(PositionSensor(), desc="motors' angle sensors (rad)")
    joint_velocity: VelocitySensor = field(VelocitySensor(), desc="joint velocities (joint_states)")
    actuator_velocity: VelocitySensor = field(VelocitySensor(), desc="actuator velocities (hydraulics/state)")
    pressure: PressureSensor = field(PressureSensor(), desc="chamber pressure transducers")
    spool: PositionSensor = field(PositionSensor(), desc="spool position (normalised −1 … 1)")
    spool_measured: bool = field(True, desc="false: no spool position feedback, the reading is NaN")
    valve: ValveElectronics = field(ValveElectronics(), desc="the command path to the valves")
    measurement_delay: int = field(0, ge=0, unit="plant steps", desc="a published state is this many steps old")
    actuation_delay: int = field(0, ge=0, unit="plant steps", desc="a command reaches the valve this many steps late")


# -- bodies ---------------------------------------------------------------------------------------------
class CylinderShape(Schema):
    """A solid cylinder's inertia."""
    radius: Number = field(gt=0, unit="m", desc="radius")
    length: Number = field(gt=0, unit="m", desc="length")
    axis: Literal["x", "y", "z"] = field("z", desc="its axis")


class BoxShape(Schema):
    """A solid box's inertia."""
    size: Vector(3, Positive) = field(unit="m", desc="edge lengths (x, y, z)")


class InertiaSource(Schema):
    """A tensor given in another description's link frame: I = Aᵀ·R·T·Rᵀ·A."""
    tensor: Vector(6) = field(unit="kg·m²", desc="[ixx, iyy, izz, ixy, ixz, iyz]")
    rpy: Vector(3) = field([0.0, 0.0, 0.0], unit="rad", desc="the tensor's frame in that link frame")
    to_source: Matrix3 = field([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], unit="—",
                               desc="A: p_source = A·p_here")


INERTIA_FORMS = ("inertia", "inertia_kgmm2", "cylinder", "box", "inertia_source")


class _Body(Schema):
    mass: Number = field(gt=0, unit="kg", desc="mass")
    inertia: Matrix3 = field(None, unit="kg·m²", default_doc="—", desc="inertia about the centre of mass")
    inertia_kgmm2: Matrix3 = field(None, unit="kg·mm²", default_doc="—", desc="the same in kg·mm² (× 1e-6)")
    cylinder: CylinderShape = field(None, default_doc="—", desc="solid cylinder")
    box: BoxShape = field(None, default_doc="—", desc="solid box")
    inertia_source: InertiaSource = field(None, default_doc="—", desc="a tensor in another frame")

    @model_validator(mode="after")
    def _inertia(self):
        exclusive(self, {k: (k,) for k in INERTIA_FORMS})
        return self


class Link(_Body):
    """A moving link (one per joint); give exactly one inertia form."""
    name: str = field(desc="URDF link name")
    com: Vector(3) = field(unit="m", desc="centre of mass (D-H frame i, or the joint frame)")


class FixedLink(_Body):
    """A link fixed to another (convention joints), e.g. a load."""
    name: str = field(desc="URDF link name")
    parent: str = field(desc="the link it is fixed to")
    origin: Vector(3) = field(unit="m", desc="its origin in the parent's frame")
    com: Vector(3) = field([0.0, 0.0, 0.0], unit="m", desc="centre of mass")
    mass: Number = field(None, gt=0, unit="kg", default_doc="massless", desc="mass (with one inertia form)")

    @model_validator(mode="after")
    def _inertia(self):
        if self.mass is not None:
            exclusive(self, {k: (k,) for k in INERTIA_FORMS})
        elif given(self, *INERTIA_FORMS):
            raise invalid("an inertia needs a mass", given(self, *INERTIA_FORMS)[0])
        return self


# -- serial robots ------------------------------------------------------------------------------------------
class DH(Schema):
    """Standard Denavit–Hartenberg parameters, one per joint."""
    a: list[Number] = field(unit="m", desc="a_i")
    alpha: list[Number] = field(unit="rad", desc="α_i")
    d: list[Number] = field(unit="m", desc="d_i")
    theta_offset: list[Number] = field(None, unit="rad", default_doc="zeros", desc="θ offset per joint")
    direction: list[Number] = field(None, unit="—", default_doc="ones", desc="joint direction (±1)")


class Limits(Schema):
    """Joint limits, one entry per joint (the plant's joint end stops are the position limits)."""
    position: list[Vector(2)] = field(None, unit="rad or m", default_doc="[−π, π] each",
                                      desc="[lower, upper] per joint")
    velocity: list[Positive] = field(None, unit="rad/s or m/s", default_doc="10 each", desc="per joint")
    effort: list[Positive] = field(None, unit="N·m or N", default_doc="1e6 each", desc="per joint")


class DHKinematics(Schema):
    """Kinematics by standard D-H parameters."""
    convention: Literal["dh"] = field(desc="D-H")
    joint_names: list[str] = field(None, default_doc="joint1 … jointn", desc="joint names")
    dh: DH = field(desc="the D-H table")
    limits: Limits = field(Limits(), desc="joint limits")


class Joint(Schema):
    """An explicit joint (frames parallel to the parent's at q = 0)."""
    name: str = field(desc="joint name")
    type: Literal["revolute", "prismatic"] = field(desc="joint type")
    axis: Vector(3) = field(unit="—", desc="axis in the parent frame")
    origin: Vector(3) = field(unit="m", desc="origin in the parent frame")


class JointKinematics(Schema):
    """Kinematics by explicit joint origins and axes."""
    convention: Literal["joints"] = field(desc="explicit joints")
    joints: list[Joint] = field(desc="one per moving link")
    limits: Limits = field(Limits(), desc="joint limits")


Kinematics = Annotated[Union[DHKinematics, JointKinematics], Field(discriminator="convention")]


class Direct(Schema):
    """Joint effort = actuator effort."""
    type: Literal["direct"] = field(desc="direct drive")


class Reducer(Schema):
    """A gear reducer: joint effort = ratio × actuator effort."""
    type: Literal["reducer"] = field(desc="reducer")
    ratio: Number = field(gt=0, unit="—", desc="gear ratio")


class LinkageTransmission(Schema):
    """A cylinder on a triangle linkage (seed 000 eq. 14–15)."""
    type: Literal["linkage"] = field(desc="triangle linkage")
    a: Number = field(gt=0, unit="m", desc="pivot distance a from the joint axis")
    b: Number = field(gt=0, unit="m", desc="pivot distance b from the joint axis")
    phi0: Number = field(unit="rad", desc="included angle at q = 0")


Transmission = Annotated[Union[Direct, Reducer, LinkageTransmission], Field(discriminator="type")]


class RobotActuator(Schema):
    """How a joint is driven."""
    joint: str = field(desc="the joint it drives")
    name: str = field(desc="actuator name (its key under hydraulics.actuators)")
    type: Literal["cylinder", "motor", "swing_motor", "cylinder_rotary"] = field(
        desc="actuator kind (motor and swing_motor need a hydraulic motor)")
    transmission: Transmission = field(desc="actuator → joint")


class Drive(Schema):
    """A set of STEP drives (ADAMS/RecurDyn STEP from 0 to h1 between t0 and t1)."""
    t0: Number = field(unit="s", desc="start of the steps")
    t1: Number = field(unit="s", desc="end of the steps (> t0)")
    duration: Number = field(gt=0, unit="s", desc="simulated time")
    h1: dict[str, Number] = field(unit="rad, m", desc="final value per joint, or per linkage actuator (length change)")


class SerialRobot(Schema):
    """A serial robot (config/robots/<name>.yaml with a URDF beside it)."""
    type: Literal["serial"] = field("serial", desc="the default")
    name: str = field(desc="robot name")
    source: str = field(None, default_doc="—", desc="where the numbers come from")
    urdf: str = field(desc="the URDF beside this file (generated by tools/gen_urdf.py)")
    base_link: str = field("base_link", desc="URDF root link")
    ee_frame: str = field("ee", desc="end frame")
    gravity: Vector(3) = field([0.0, 0.0, -9.81], unit="m/s²", desc="gravity in the base frame")
    kinematics: Kinematics = field(desc="dh or joints")
    links: list[Link] = field(desc="one per joint")
    fixed_links: list[FixedLink] = field([], desc="links fixed to others (convention joints)")
    actuators: list[RobotActuator] = field(desc="one per joint")
    drives: dict[str, Drive] = field({}, desc="named STEP drive sets (trajectories)")
    hydraulics: Hydraulics = field(None, default_doc="none (not a plant)", desc="the hydraulic actuators")
    sensors: dict[str, SensorSet] = field({}, desc="named sensor sets of the machine (hydro_sim.sensors; 'ideal' built in)")


# -- parallel platform --------------------------------------------------------------------------------------
class PlatformBody(_Body):
    """The moving platform."""
    com: Vector(3) = field([0.0, 0.0, 0.0], unit="m", desc="centre of mass in P")
    joint_radius: Positive = field(unit="m", desc="radius of the platform's joint circle")


class Payload(_Body):
    """A rigid payload on the platform."""
    com: Vector(3) = field([0.0, 0.0, 0.0], unit="m", desc="centre of mass in P")


class Base(Schema):
    """The base."""
    joint_radius: Positive = field(unit="m", desc="radius of the base's joint circle (z = 0)")


class LegCylinder(Schema):
    """A leg's lower part (slender: transverse inertia only)."""
    mass: Positive = field(unit="kg", desc="mass")
    com_from_base: Number = field(ge=0, unit="m", desc="centre of mass from the base joint")
    inertia_transverse: Number = field(ge=0, unit="kg·m²", desc="transverse inertia about the centre of mass")


class LegPiston(Schema):
    """A leg's upper part (slender: transverse inertia only)."""
    mass: Positive = field(unit="kg", desc="mass")
    com_from_platform: Number = field(ge=0, unit="m", desc="centre of mass from the platform joint")
    inertia_transverse: Number = field(ge=0, unit="kg·m²", desc="transverse inertia about the centre of mass")


class Legs(Schema):
    """The three legs."""
    min_length: Positive = field(unit="m", desc="shortest leg (retracted)")
    stroke: Positive = field(unit="m", desc="max length − min length")
    cylinder: LegCylinder = field(desc="lower part")
    piston: LegPiston = field(desc="upper part")


class Platform(Schema):
    """The 3-DOF parallel platform (hydro_dynamics.parallel)."""
    type: Literal["parallel_platform"] = field(desc="this family")
    name: str = field(None, default_doc="file name", desc="platform name")
    source: str = field(None, default_doc="—", desc="where the numbers come from")
    gravity: Vector(3) = field(unit="m/s²", desc="gravity in W")
    platform: PlatformBody = field(desc="the moving platform")
    base: Base = field(desc="the base")
    joint_angles_deg: Vector(3) = field(unit="deg", desc="angular positions of the three joint pairs")
    legs: Legs = field(desc="the legs")
    payload: Payload = field(None, default_doc="none", desc="default payload")
    hydraulics: Hydraulics = field(None, default_doc="none (not a plant)",
                                   desc="the leg cylinders, actuators leg1, leg2, leg3")
    sensors: dict[str, SensorSet] = field({}, desc="named sensor sets of the machine (hydro_sim.sensors; 'ideal' built in)")


# -- actuator bench -----------------------------------------------------------------------------------------
class Motion(Schema):
    """A velocity source driving the actuator."""
    velocity: list[Vector(2)] = field(min_length=1, unit="s, m/s",
                                      desc="[[t, v], …], t increasing; piecewise linear, held after the last")


class BenchMechanics(Schema):
    """The bench: moving mass, damper, load spring, constant load, initial state."""
    mass: Positive = field(unit="kg or kg·m²", desc="moving mass (a motor: inertia)")
    damping: Number = field(0.0, ge=0, unit="N·s/m", desc="load damper c")
    spring: Number = field(0.0, ge=0, unit="N/m", desc="load spring K (force sensor K·(x − spring_zero))")
    spring_zero: Number = field(0.0, unit="m", desc="x where the spring is relaxed")
    load_force: Number = field(0.0, unit="N", desc="constant load opposing extension")
    initial_position: Number = field(0.0, unit="m", desc="x at start")
    initial_velocity: Number = field(0.0, unit="m/s", desc="ẋ at start")
    initial_spool: Number = field(0.0, ge=-1, le=1, unit="—", desc="normalised spool position at start")
    initial_pressures: Vector(2, Positive) = field(None, unit="Pa abs", default_doc="holding the load",
                                                   desc="[p_A, p_B] at start (as the actuator's initial_pressures)")
    motion: Motion = field(None, default_doc="none", desc="velocity source instead of the mass's dynamics")


class Bench(Schema):
    """One actuator on a test bench (hydro_sim.plant.ActuatorBench); its actuator may have any name."""
    type: Literal["actuator_bench"] = field("actuator_bench", desc="this family (required in a file)")
    name: str = field("bench", desc="bench name")
    source: str = field(None, default_doc="—", desc="where the numbers come from")
    bench: BenchMechanics = field(desc="the mechanics")
    hydraulics: Hydraulics = field(desc="exactly one actuator")
    sensors: dict[str, SensorSet] = field({}, desc="named sensor sets of the machine (hydro_sim.sensors; 'ideal' built in)")


#: top-level ``type`` → schema
DESCRIPTIONS = {"serial": SerialRobot, "parallel_platform": Platform, "actuator_bench": Bench}


def description_schema(desc, where: str):
    """The schema of a description by its ``type`` (default serial)."""
    if not isinstance(desc, dict):
        raise ModelError(f"{where}: expected a mapping at the top level")
    kind = desc.get("type", "serial")
    if kind not in DESCRIPTIONS:
        close = difflib.get_close_matches(str(kind), list(DESCRIPTIONS), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        sep = ": " if where.endswith((".yaml", ".yml")) else "."
        raise ModelError(f"{where}{sep}type: must be one of {', '.join(map(repr, DESCRIPTIONS))}, got {kind!r}{hint}")
    return DESCRIPTIONS[kind]


def validate_description(desc, where: str):
    """The validated schema instance of a robot, platform or bench description (ModelError if bad)."""
    return validate(description_schema(desc, where), desc, where)
