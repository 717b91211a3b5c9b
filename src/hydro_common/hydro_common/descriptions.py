"""The schemas of config/robots/*.yaml (no rclpy): serial robots, the parallel platform, the actuator
bench, their sensor sets, and the ``hydraulics`` section they share (its schemas are in
:mod:`hydro_common.hydraulics_schema`, importable from here too). :func:`validate_description`
picks the schema by the top-level ``type`` and is called by :func:`hydro_common.paths.read_description` (every file read)
and by the constructors that take a description (Robot, Platform3, ActuatorBench, HydraulicSystem).
The reference of every key is docs/CONFIG.md (tools/gen_config_docs.py). Units SI; pressures Pa
absolute unless marked gauge.
"""
from __future__ import annotations

import difflib
from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from .errors import ModelError
# the hydraulics section's schemas, importable from here as well (hydro_sim.hydraulics, docs/CONFIG.md)
from .hydraulics_schema import (ConstantSupply, Cylinder, Fluid, Hydraulics, Motor, Positive,  # noqa: F401
                                PumpSupply, Valve)
from .schema import Number, Schema, Vector, exclusive, field, given, invalid, validate

Matrix3 = Vector(3, Vector(3))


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
    urdf: str = field(desc="file of the URDF generated from this YAML, relative to its folder (the model is "
                           "built from the generated text at load; written there if missing, refused if it disagrees)")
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
