"""Robot models: URDF (Pinocchio) plus the YAML facts URDF cannot hold (no rclpy).

``load_robot("hdhsm7")`` reads ``config/robots/hdhsm7.yaml`` (or any YAML by path), validates every
inertia, builds the ``pinocchio.Model`` with the YAML's gravity, the independent Euler–Lagrange
formulation and the actuators/transmissions.

One source of truth: a serial robot's YAML holds its whole rigid-body description (``kinematics``,
``links``, ``fixed_links``), so the model is built from the URDF **generated from the YAML at load**
(:func:`robot_urdf`). The file the YAML's ``urdf`` key names (relative to the YAML's folder) is that
generated text kept on disk for the tools that read a file (``robot_description``, rviz2, the web
view): written there when missing, and **refused** when it exists and disagrees — one line naming
the robot, the first differing link or joint, both values and how to regenerate it.
"""
from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

import numpy as np
import pinocchio as pin
from hydro_common.descriptions import SerialRobot
from hydro_common.errors import ModelError
from hydro_common.paths import read_description, robots_directory
from hydro_common.schema import validate

from .actuation import Actuator, parse_actuator
from .lagrange import LagrangeDynamics
from .inertia import check_inertia
from .urdf_chain import Body, parse_urdf
from .urdf_gen import generate_urdf, urdf_differences, urdf_owners


def available_robots() -> list[str]:
    """The serial robots of config/robots (their URDF is generated from the YAML if missing)."""
    names = []
    for path in sorted(robots_directory().glob("*.yaml")):
        try:
            desc = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError):
            continue
        if isinstance(desc, dict) and desc.get("type", "serial") == "serial" and "kinematics" in desc:
            names.append(path.stem)
    return names


def _write_atomically(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` (all at once: processes loading the robot together see a whole
    file); into a private folder if ``path``'s is not writable. Returns where it was written."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
        return path
    except OSError:
        private = Path(tempfile.mkdtemp(prefix="hydro-urdf-")) / path.name
        private.write_text(text)
        return private


def robot_urdf(description: dict, directory, source=None) -> tuple[Path, str]:
    """(path, text) of a serial robot's URDF: ``text`` generated from ``description`` (the YAML,
    the one source of truth), ``path`` the file its ``urdf`` key names relative to ``directory`` (the
    YAML's folder; absolute paths as they are) — written there if missing. An existing file that
    describes another robot (a link's mass, inertia or centre of mass, a joint, a visual, the name)
    is refused with one line naming the robot, the first difference with both values and the
    remedy; its impossible inertias are refused by :func:`parse_urdf` with their reason first."""
    name = description["name"]
    text = generate_urdf(description)
    path = Path(directory) / description["urdf"]
    if not path.is_file():
        return _write_atomically(path, text), text
    on_disk = path.read_text()
    if on_disk == text:
        return path, text
    try:
        parse_urdf(on_disk, source=str(path))          # an impossible tensor: its own reason (InertiaError)
        differences = urdf_differences(text, on_disk)
    except ET.ParseError as exc:
        differences = [("URDF", "generated", f"not valid XML ({exc})")]
    if not differences:
        return path, text                              # the same robot in other formatting
    what, ours, theirs = differences[0]
    more = f" (and {len(differences) - 1} more differences)" if len(differences) > 1 else ""
    owners = urdf_owners(path, on_disk)
    yaml_path = Path(source) if source is not None else next(iter(urdf_owners(path, text)), None)
    here = yaml_path.name if yaml_path is not None else f"{name}'s YAML"
    if owners:
        remedy = (f"{path.name} is {owners[0].name}'s URDF: give this robot its own file (its YAML's "
                  f"'urdf' key)")
    else:
        command = f"python tools/gen_urdf.py {yaml_path}" if yaml_path is not None else "python tools/gen_urdf.py"
        remedy = (f"the URDF is generated from the YAML: regenerate it ({command}) or delete it "
                  f"(a missing URDF is generated at load)")
    raise ModelError(f"{name}: {what} is {ours} in {here} but {theirs} in {path}{more}; {remedy}")


class Robot:
    """One robot: kinematics, rigid-body dynamics (NERM and Lagrange) and actuation."""

    def __init__(self, description: dict, directory: Path, source=None):
        """``description`` a parsed serial-robot YAML, ``directory`` its folder (where relative paths
        are resolved), ``source`` the YAML's path if known (named in errors)."""
        self.description = description
        name = description.get("name") if isinstance(description, dict) else None
        spec = validate(SerialRobot, description, str(name or directory))
        self.name = spec.name
        self.urdf_path, urdf_text = robot_urdf(description, directory, source)
        self.urdf_text = urdf_text         # the model's URDF (= the file at urdf_path)
        self.chain = parse_urdf(urdf_text, source=str(self.urdf_path))  # validates inertias
        gravity = np.asarray(spec.gravity, dtype=float)
        self.model = pin.buildModelFromXML(urdf_text)
        self.model.gravity.linear = gravity
        self.data = self.model.createData()
        self.nq = self.model.nq
        self.joint_names = list(self.model.names)[1:]
        if self.nq != len(self.joint_names) or self.nq != len(self.chain.joints):
            raise ModelError(f"{self.name}: only 1-DOF revolute/prismatic joints are supported")
        self.gravity_vector = gravity
        ee = spec.ee_frame
        if not self.model.existFrame(ee):
            raise ModelError(f"{self.name}.ee_frame: no frame '{ee}' in {self.urdf_path.name}")
        self.ee_frame = ee
        self._ee_id = self.model.getFrameId(ee)
        self.lagrange = LagrangeDynamics(self.chain, gravity)
        self.actuators: list[Actuator] = []
        for k, entry in enumerate(spec.actuators):
            act = parse_actuator(entry, f"{self.name}.actuators[{k}]")
            if act.joint not in self.joint_names:
                raise ModelError(f"{self.name}.actuators[{k}].joint: unknown joint '{act.joint}'")
            self.actuators.append(act)
        if sorted(a.joint for a in self.actuators) != sorted(self.joint_names):
            raise ModelError(f"{self.name}.actuators: need exactly one actuator per joint "
                             f"{self.joint_names}")
        order = {a.joint: a for a in self.actuators}
        self.actuators = [order[j] for j in self.joint_names]   # joint order
        self._rnea = pin.rnea
        self._pool = None

    # -- kinematics ---------------------------------------------------------------------------
    def ee_pose(self, q) -> np.ndarray:
        """4×4 pose of the end frame (``ee_frame``) in the base frame."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self._ee_id].homogeneous.copy()

    # -- dynamics -----------------------------------------------------------------------------
    def inverse_dynamics(self, q, qd, qdd, method: str = "nerm") -> np.ndarray:
        """Joint forces/torques (N, N·m): ``nerm`` = Newton–Euler (Pinocchio RNEA, seed 000 §4),
        ``lagrange`` = energy formulation (seed 000 §5, :mod:`hydro_dynamics.lagrange`)."""
        if method == "nerm":
            return self._rnea(self.model, self.data, q, qd, qdd).copy()
        if method == "lagrange":
            return self.lagrange.inverse_dynamics(q, qd, qdd)
        raise ValueError(f"method must be 'nerm' or 'lagrange', got {method!r}")

    def inverse_dynamics_batch(self, q, qd, qdd, threads: int | None = None) -> np.ndarray:
        """NERM over the rows of (N, nq) arrays in C++ threads (pinocchio.rneaInParallel); (N, nq)."""
        if self._pool is None:
            self._threads = max(1, os.cpu_count() or 1)
            self._pool = pin.ModelPool(self.model, self._threads)
        cols = [np.asarray(x, dtype=float).T for x in (q, qd, qdd)]   # (nq, N) column per sample
        return pin.rneaInParallel(threads or self._threads, self._pool, *cols).T

    def mass_matrix(self, q) -> np.ndarray:
        m = pin.crba(self.model, self.data, np.asarray(q, dtype=float)).copy()
        return self._symmetric(m)

    def _symmetric(self, m):
        """The upper triangle (what CRBA and computeMinverse fill) mirrored into the lower one."""
        lower = self._lower_mask
        if lower is None or lower.shape != m.shape:
            lower = self._lower_mask = np.tri(m.shape[0], k=-1, dtype=bool)
        m[lower] = m.T[lower]
        return m

    def inverse_mass_matrix(self, q) -> np.ndarray:
        """M(q)⁻¹ directly (pinocchio.computeMinverse, an ABA-like O(n²) pass: no M, no inversion)."""
        return self._symmetric(pin.computeMinverse(self.model, self.data, np.asarray(q, dtype=float)).copy())

    _lower_mask = None

    def gravity(self, q) -> np.ndarray:
        """Generalised gravity g(q) (the torques that hold the robot still)."""
        return pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, dtype=float)).copy()

    def add_payload(self, mass: float, com=(0.0, 0.0, 0.0), inertia=None) -> "Robot":
        """Attach a rigid payload to the end frame (centre of mass and inertia about it in that
        frame; a point mass if inertia is None), in both the Pinocchio model and the Lagrange chain."""
        if not (np.isfinite(mass) and mass > 0):
            raise ValueError(f"payload mass must be positive, got {mass}")
        com = np.asarray(com, dtype=float)
        tensor = np.zeros((3, 3)) if inertia is None else check_inertia(inertia, "payload", mass)
        frame = self.model.frames[self._ee_id]
        joint = frame.parentJoint
        self.model.inertias[joint] = (self.model.inertias[joint]
                                      + frame.placement.act(pin.Inertia(mass, com, tensor)))
        self.data = self.model.createData()
        self._pool = None
        index, offset = self.chain.frames[self.ee_frame]
        rot = offset[:3, :3]
        self.chain.joints[index].bodies.append(
            Body("payload", float(mass), rot @ com + offset[:3, 3], rot @ tensor @ rot.T))
        return self

    # -- actuation ----------------------------------------------------------------------------
    def actuator(self, name: str) -> Actuator:
        for act in self.actuators:
            if act.name == name:
                return act
        raise KeyError(f"robot {self.name} has no actuator {name!r}")

    def actuator_efforts(self, q, tau) -> np.ndarray:
        """Actuator thrust (N) or torque (N·m) per joint for joint efforts tau at q."""
        return np.array([a.transmission.actuator_effort(q[i], tau[i])
                         for i, a in enumerate(self.actuators)], dtype=float)


def load_robot(name: str) -> Robot:
    """Load ``config/robots/<name>.yaml`` (or a path to such a YAML anywhere) and its URDF
    (generated from it: :func:`robot_urdf`)."""
    path, description = read_description(name)
    return Robot(description, path.parent, source=path)
