"""What ``hydro view`` draws: the machine as placed primitives for one state (no rclpy, no viser).

One model serves the view, the plant and the controllers: the scene is built from the read-only
model of ``hydro_sim.model.load_model`` — its robot (Pinocchio model and the URDF's ``<visual>``
shapes) or its parallel platform, and its hydraulic actuators (areas, stroke, retracted length).

The hydraulic actuators are not URDF links; the scene computes them from the linkage:

* a cylinder on a triangle linkage (seed 000 eq. 1, 14–15) spans its two pivots: the one on the
  child link at distance ``b`` from the joint axis, towards the next joint, and the one on the parent
  link at distance ``a``, turned by −φ0 about the axis, so their included angle is φ = q + φ0 and
  their distance is the linkage's l(q);
* a cylinder driving a prismatic joint (``direct``) lies along the joint axis, its rod eye at the
  child frame, its base eye a pin-to-pin length l = x + retracted length behind it (x = q +
  position_at_zero; a description without ``retracted_length`` is drawn as if it were the stroke),
  offset sideways beside the link so the link's box does not hide it;
* a leg of the parallel platform spans base joint ``b_i`` and platform joint ``a_i`` (thesis
  eq. 2.9–2.12);
* a rotary or swing motor is a drum on its joint axis.

A cylinder is drawn as nested cylinders: the barrel, split at the piston into chamber A (cap end)
and chamber B (rod end), each coloured by its pressure from tank (dark blue) to supply pressure (dark red; matplotlib's turbo map),
and the thinner steel rod from the piston to the rod eye. The piston sits where a rod of constant
length puts it (the barrel is as long as the retracted length). A motor's drum is two halves,
coloured by p_A and p_B.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from hydro_common.errors import ModelError
from hydro_common.paths import read_description, robots_directory
from hydro_dynamics.parallel import rotation
from hydro_sim.model import load_model

STEEL = (190, 190, 200)
BASE = (120, 120, 128)
PEDESTAL = (150, 150, 156)


@dataclass(frozen=True)
class Shape:
    """One primitive: ``kind`` box (``size`` = full extents), cylinder (``size`` = (radius, height);
    axis along its local z, centred) or sphere (``size`` = (radius,)). ``name`` is its scene path."""
    name: str
    kind: str
    size: tuple
    color: tuple
    role: str = "link"          # link, chamber_a, chamber_b, rod, motor_a, motor_b, base, platform


@dataclass
class Frame:
    """The scene at one state: per shape name its position, quaternion (w, x, y, z) and, for the
    actuator cylinders whose length changes, the height; the colour of every pressure-coloured
    shape; and each actuator's pin-to-pin length (m) as drawn (motors: nan)."""
    poses: dict = field(default_factory=dict)       # name -> (position (3,), wxyz (4,))
    heights: dict = field(default_factory=dict)     # name -> height (m)
    colors: dict = field(default_factory=dict)      # name -> (r, g, b)
    lengths: np.ndarray | None = None
    pivots: list = field(default_factory=list)      # per actuator: (base pivot, rod pivot) or None


def quaternion(rot: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix, w ≥ 0 (Pinocchio's Quaternion)."""
    x, y, z, w = pin.Quaternion(np.asarray(rot, dtype=float)).coeffs()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0.0 else -q


def axis_angle(axis, angle: float) -> np.ndarray:
    """Rotation matrix about a unit axis (Pinocchio's exp3 of axis·angle)."""
    return pin.exp3(np.asarray(axis, dtype=float) * float(angle))


def z_to(direction) -> np.ndarray:
    """(w, x, y, z) of the shortest rotation taking the z axis onto ``direction``."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    w = 1.0 + d[2]
    if w < 1e-12:                                   # z → −z: half turn about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    q = np.array([w, -d[1], d[0], 0.0])            # (1 + z·d, z × d)
    return q / np.linalg.norm(q)


def pressure_color(p, p_low: float, p_high: float) -> tuple:
    """RGB (0–255) of a pressure on matplotlib's ``turbo`` map: p_low (tank) dark blue → p_high (supply) dark red."""
    from matplotlib import colormaps        # deferred: matplotlib (heavy) only once a colour is asked for
    s = float(np.clip((p - p_low) / (p_high - p_low), 0.0, 1.0)) if np.isfinite(p) else 0.5
    r, g, b, _ = colormaps["turbo"](s)
    return (int(round(255 * r)), int(round(255 * g)), int(round(255 * b)))


def _segment(p0, p1):
    """Centre, quaternion and length of a cylinder from p0 to p1."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    d = p1 - p0
    n = float(np.linalg.norm(d))
    return 0.5 * (p0 + p1), (z_to(d) if n > 1e-12 else np.array([1.0, 0.0, 0.0, 0.0])), n


@dataclass(frozen=True)
class _Cylinder:
    """A hydraulic cylinder's drawing parameters."""
    name: str
    r_bore: float
    r_rod: float
    retracted: float         # pin-to-pin length fully retracted (m) as drawn; the barrel's length
    stroke: float


class MachineScene:
    """Shapes and per-state placements of one machine (serial robot or parallel platform).

    ``frame(q, p_a, p_b)`` places every shape for joint positions q and chamber pressures (Pa abs,
    actuator order); without pressures the chambers take the midpoint colour."""

    def retracted(self, i: int) -> float:
        """Actuator i's pin-to-pin length fully retracted, as drawn (m)."""
        return self._cyl[i].retracted

    def __init__(self, model):
        """``model``: a hydro_sim.model.Model (or a plant: the same attributes)."""
        if not (hasattr(model, "robot") or hasattr(model, "platform")):
            raise ModelError(f"{type(model).__name__}: the view draws a serial robot or the parallel "
                             "platform, not an actuator bench")
        self.model = model
        hyd = model.hyd
        self.actuator_names = list(hyd.names)
        self.joint_names = list(model.joint_names)
        self.p_low = float(hyd.fluid.tank_pressure)
        self.p_high = float(hyd.supply.pressure)
        self.shapes: list[Shape] = []
        self._cyl: dict[int, _Cylinder] = {}
        self._motor: dict[int, float] = {}
        par = hyd.params
        for i, spec in enumerate(hyd.specs):
            name = self.actuator_names[i]
            if spec.kind == "motor":
                disp = float(par.displacement[i]) * 2.0 * math.pi          # m³/rev
                self._motor[i] = float(np.clip(0.6 * disp ** (1.0 / 3.0), 0.04, 0.35))
                continue
            r_bore = math.sqrt(float(par.area_a[i]) / math.pi)
            r_rod = math.sqrt(max(float(par.area_a[i] - par.area_b[i]), 1e-12) / math.pi)
            retracted = float(par.retracted_length[i])    # 0 when the description gives none (a prismatic
            if retracted <= 0.0:                          # joint's cylinder): drawn as long as its stroke
                retracted = float(par.stroke[i])
            self._cyl[i] = _Cylinder(name, r_bore, r_rod, retracted, float(par.stroke[i]))
        self.kind = "platform" if hasattr(model, "platform") else "serial"
        if self.kind == "platform":
            self._init_platform(model.platform)
        else:
            self._init_serial(model.robot)
        for i, cyl in self._cyl.items():
            base = f"/actuators/{cyl.name}"
            wall = 1.25 * cyl.r_bore
            self.shapes += [Shape(f"{base}/chamber_a", "cylinder", (wall, 1.0), STEEL, "chamber_a"),
                            Shape(f"{base}/chamber_b", "cylinder", (wall, 1.0), STEEL, "chamber_b"),
                            Shape(f"{base}/rod", "cylinder", (cyl.r_rod, 1.0), STEEL, "rod")]
        for i, radius in self._motor.items():
            base = f"/actuators/{self.actuator_names[i]}"
            self.shapes += [Shape(f"{base}/motor_a", "cylinder", (radius, 0.5 * radius), STEEL, "motor_a"),
                            Shape(f"{base}/motor_b", "cylinder", (radius, 0.5 * radius), STEEL, "motor_b")]

    # -- construction -------------------------------------------------------------------------
    def _init_serial(self, robot):
        self.robot = robot
        self.up = _up(robot.gravity_vector)
        self.geom = pin.buildGeomFromUrdfString(robot.model, robot.urdf_path.read_text(), pin.GeometryType.VISUAL)
        self.gdata = self.geom.createData()
        self.data = robot.model.createData()
        for go in self.geom.geometryObjects:
            shape = go.geometry
            color = tuple(int(round(255 * c)) for c in go.meshColor[:3])
            name = f"/robot/{go.name}"
            if hasattr(shape, "halfSide"):
                self.shapes.append(Shape(name, "box", tuple(2.0 * np.asarray(shape.halfSide)), color))
            elif hasattr(shape, "halfLength"):
                self.shapes.append(Shape(name, "cylinder", (shape.radius, 2.0 * shape.halfLength), color))
            elif hasattr(shape, "radius"):
                self.shapes.append(Shape(name, "sphere", (shape.radius,), color))
            else:
                raise ModelError(f"{robot.name}: visual {go.name} is a {type(shape).__name__}; "
                                 "the view draws boxes, cylinders and spheres")
        model = robot.model
        q0 = np.zeros(robot.nq)
        pin.forwardKinematics(model, self.data, q0)
        first = self.data.oMi[1].translation.copy()       # the first joint does not move with q
        if np.linalg.norm(first) > 1e-6:                  # the pedestal up to it
            self.shapes.append(Shape("/robot/pedestal", "cylinder", (0.12, float(np.linalg.norm(first))),
                                     PEDESTAL, "base"))
            self._pedestal = _segment(np.zeros(3), first)
        else:
            self._pedestal = None
        self._joint_info = []
        half_sizes = self._link_half_sizes()
        middle = self._link_half_sizes(lambda size: sorted(size)[1])
        for i in self._motor:                         # a drum around the link, not hidden inside it
            jid = robot.joint_names.index(robot.actuators[i].joint) + 1
            self._motor[i] = max(self._motor[i], 1.2 * middle.get(jid, 0.0))
        for i, act in enumerate(robot.actuators):
            j = robot.joint_names.index(act.joint)
            jid = j + 1
            axis = np.asarray(robot.chain.joints[j].axis, dtype=float)
            info = {"jid": jid, "axis": axis}
            if act.transmission.linkage is not None:
                lk = act.transmission.linkage
                if jid + 1 < model.njoints and model.parents[jid + 1] == jid:
                    towards = np.asarray(model.jointPlacements[jid + 1].translation)
                else:
                    towards = np.asarray(model.inertias[jid].lever)
                u = towards - axis * float(axis @ towards)
                if np.linalg.norm(u) < 1e-9:
                    u = _perpendicular(axis)
                u = u / np.linalg.norm(u)
                info["child"] = lk.b * u                                  # in the moving joint frame
                info["parent"] = lk.a * (axis_angle(axis, -lk.phi0) @ u)  # in the joint frame at q = 0
            elif i in self._cyl:
                spec = self.model.hyd.specs[i]
                info["behind"] = float(spec.position_at_zero) + self._cyl[i].retracted   # l − q
                R0 = self.data.oMi[jid].rotation
                candidates = [e for e in np.eye(3) if abs(e @ axis) < 1e-9]
                side = min(candidates, key=lambda e: abs((R0 @ e) @ self.up_vector))
                parent_half = half_sizes.get(int(model.parents[jid]), 0.1)
                info["offset"] = side * (parent_half + 1.3 * self._cyl[i].r_bore)
            self._joint_info.append(info)

    def _link_half_sizes(self, which=min) -> dict:
        """Per joint id: half the smallest (``which``) extent of the visual boxes attached to it (m)."""
        out = {}
        for go, shape in zip(self.geom.geometryObjects, self.shapes):
            if shape.kind == "box":
                out[int(go.parentJoint)] = max(out.get(int(go.parentJoint), 0.0), 0.5 * which(shape.size))
        return out

    def _init_platform(self, platform):
        self.platform = platform
        self.up = _up(platform.gravity)
        rb = float(np.max(np.linalg.norm(platform.b, axis=1)))
        rp = float(np.max(np.linalg.norm(platform.p_a, axis=1)))
        self.shapes += [Shape("/platform/base", "cylinder", (1.15 * rb, 0.03), BASE, "base"),
                        Shape("/platform/top", "cylinder", (1.15 * rp, 0.025), (200, 160, 60), "platform")]
        for i in range(3):
            self.shapes.append(Shape(f"/platform/base_joint{i + 1}", "sphere", (0.035,), BASE, "base"))
            self.shapes.append(Shape(f"/platform/top_joint{i + 1}", "sphere", (0.03,), (200, 160, 60), "platform"))
        self._payload = None
        desc = platform.description.get("payload")
        if platform.default_payload is not None and isinstance(desc, dict) and "box" in desc:
            size = tuple(float(s) for s in desc["box"]["size"])
            self.shapes.append(Shape("/platform/payload", "box", size, (90, 110, 140), "platform"))
            self._payload = np.asarray(platform.default_payload[1], dtype=float)
        for i in range(3):
            if i not in self._cyl:
                raise ModelError(f"{platform.name}: leg {i + 1} must be a cylinder to be drawn")

    @property
    def up_vector(self) -> np.ndarray:
        return {"+x": np.eye(3)[0], "+y": np.eye(3)[1], "+z": np.eye(3)[2]}[self.up]

    # -- one state ----------------------------------------------------------------------------
    def frame(self, q, p_a=None, p_b=None) -> Frame:
        q = np.asarray(q, dtype=float)
        n = len(self.actuator_names)
        p_a = np.full(n, 0.5 * (self.p_low + self.p_high)) if p_a is None else np.asarray(p_a, dtype=float)
        p_b = np.full(n, 0.5 * (self.p_low + self.p_high)) if p_b is None else np.asarray(p_b, dtype=float)
        out = Frame(lengths=np.full(n, np.nan), pivots=[None] * n)
        if self.kind == "platform":
            self._platform_frame(q, out)
        else:
            self._serial_frame(q, out)
        for i, cyl in self._cyl.items():
            base, eye = out.pivots[i]
            self._place_cylinder(out, cyl, base, eye, p_a[i], p_b[i])
        for i in self._motor:
            name = f"/actuators/{self.actuator_names[i]}"
            out.colors[f"{name}/motor_a"] = pressure_color(p_a[i], self.p_low, self.p_high)
            out.colors[f"{name}/motor_b"] = pressure_color(p_b[i], self.p_low, self.p_high)
        return out

    def _place_cylinder(self, out: Frame, cyl: _Cylinder, base, eye, p_a, p_b):
        base, eye = np.asarray(base), np.asarray(eye)
        length = float(np.linalg.norm(eye - base))
        d = (eye - base) / max(length, 1e-12)
        rod = cyl.stroke + 0.1 * cyl.retracted                 # pin to piston, constant
        barrel = min(cyl.retracted, length)
        piston = float(np.clip(length - rod, 0.02 * barrel, 0.98 * barrel))
        name = f"/actuators/{cyl.name}"
        for part, (s0, s1) in (("chamber_a", (0.0, piston)), ("chamber_b", (piston, barrel)),
                               ("rod", (piston, length))):
            centre, wxyz, h = _segment(base + s0 * d, base + s1 * d)
            if h < 1e-12:
                wxyz = z_to(d)
            out.poses[f"{name}/{part}"] = (centre, wxyz)
            out.heights[f"{name}/{part}"] = max(h, 1e-6)
        out.colors[f"{name}/chamber_a"] = pressure_color(p_a, self.p_low, self.p_high)
        out.colors[f"{name}/chamber_b"] = pressure_color(p_b, self.p_low, self.p_high)
        out.lengths[self.actuator_names.index(cyl.name)] = length

    def _serial_frame(self, q, out: Frame):
        model, data = self.robot.model, self.data
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, self.geom, self.gdata)
        for go, M in zip(self.geom.geometryObjects, self.gdata.oMg):
            out.poses[f"/robot/{go.name}"] = (M.translation.copy(), quaternion(M.rotation))
        if self._pedestal is not None:
            out.poses["/robot/pedestal"] = (self._pedestal[0], self._pedestal[1])
        for i, info in enumerate(self._joint_info):
            M = data.oMi[info["jid"]]
            R, o = M.rotation, M.translation
            qj = float(q[info["jid"] - 1])
            if "child" in info:                                    # triangle linkage
                R0 = R @ axis_angle(info["axis"], -qj)             # the joint frame at q_j = 0
                out.pivots[i] = (o + R0 @ info["parent"], o + R @ info["child"])
            elif "behind" in info:                                 # along a prismatic joint
                axis_w = R @ info["axis"]
                off = R @ info["offset"]
                length = qj + info["behind"]
                out.pivots[i] = (o + off - length * axis_w, o + off)
            elif i in self._motor:
                radius = self._motor[i]
                axis_w = R @ info["axis"]
                wxyz = z_to(axis_w)
                name = f"/actuators/{self.actuator_names[i]}"
                out.poses[f"{name}/motor_a"] = (o - 0.25 * radius * axis_w, wxyz)
                out.poses[f"{name}/motor_b"] = (o + 0.25 * radius * axis_w, wxyz)

    def _platform_frame(self, q, out: Frame):
        pf = self.platform
        rot = rotation(q[1], q[2])
        centre = np.array([0.0, 0.0, q[0]])
        top = centre + pf.p_a @ rot.T                 # a_i (eq. 2.9)
        out.poses["/platform/base"] = (np.array([0.0, 0.0, -0.015]), np.array([1.0, 0.0, 0.0, 0.0]))
        out.poses["/platform/top"] = (centre, quaternion(rot))
        for i in range(3):
            out.poses[f"/platform/base_joint{i + 1}"] = (pf.b[i].copy(), np.array([1.0, 0.0, 0.0, 0.0]))
            out.poses[f"/platform/top_joint{i + 1}"] = (top[i].copy(), np.array([1.0, 0.0, 0.0, 0.0]))
            out.pivots[i] = (pf.b[i].copy(), top[i].copy())
        if self._payload is not None:
            out.poses["/platform/payload"] = (centre + rot @ self._payload, quaternion(rot))


def _up(gravity) -> str:
    g = -np.asarray(gravity, dtype=float)
    k = int(np.argmax(np.abs(g)))
    if g[k] <= 0.0:
        raise ModelError(f"the view needs gravity along −x, −y or −z, got {list(gravity)}")
    return "+" + "xyz"[k]


def _perpendicular(axis) -> np.ndarray:
    e = np.eye(3)[int(np.argmin(np.abs(axis)))]
    v = e - axis * float(axis @ e)
    return v / np.linalg.norm(v)


def scene_for(robot: str) -> MachineScene:
    """The scene of a config/robots name or path (its model, hydro_sim.model.load_model)."""
    return MachineScene(load_model(robot))


def robot_for_joints(names) -> str:
    """The config/robots machine whose model has exactly these joint names (for a bag or a live run
    that does not say which robot it is); ModelError if none or several do."""
    names = list(names)
    found = []
    for path in sorted(robots_directory().glob("*.yaml")):
        try:
            _, desc = read_description(path.stem)
            if "hydraulics" not in desc or desc.get("type") == "actuator_bench":
                continue
            if load_model(path.stem).joint_names == names:
                found.append(path.stem)
        except (ModelError, OSError):
            continue
    if len(found) != 1:
        which = "no robot" if not found else f"several robots ({', '.join(found)})"
        raise ModelError(f"joint names {names}: {which} in config/robots has them; say which with --robot")
    return found[0]
