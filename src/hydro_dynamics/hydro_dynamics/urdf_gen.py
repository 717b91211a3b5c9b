"""Generate a robot's URDF from the kinematic description in its YAML (no rclpy).

Two conventions (``kinematics.convention``):

* ``dh`` — standard Denavit–Hartenberg, ``T_i = Rz(dir_i q_i + off_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
  (seed 004 Table 1, seed 002 eq. 6–7, seed 003 eq. 1). URDF link i is D-H frame i-1 turned by the
  joint, so joint i+1's origin is the fixed part ``F_i = Rz(off_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
  and a massless ``ee`` link sits at exactly D-H frame n. Centres of mass and inertias are given in
  D-H frame i and mapped with ``F_i`` (URDF inertial origin = F_i, so the tensor stays as given).
* ``joints`` — explicit joint origins and axes, all frames parallel to the parent's at q = 0
  (seed 000, whose local frames all start parallel to the inertial frame).

Every inertia is checked (:func:`hydro_dynamics.inertia.check_inertia`) before anything is written.

Visual geometry (each ``<visual>`` has an equal ``<collision>``; ``<inertial>`` is untouched by it):

* a link with a ``cylinder`` or ``box`` primitive (its inertia form) is drawn as that primitive at its
  centre of mass, in the frame of its inertia (a cylinder turned from URDF's z onto its ``axis``);
* any other link (a tensor given as numbers) is its equivalent box: the solid box of the link's mass
  and inertia, at its centre of mass, along the tensor's principal axes, sides √(12·s/m) from the
  principal second moments s = ∫x²dm (hdhsm7.yaml quotes these boxes per link); its sizes and rpy
  are rounded to 1e-9 (m, rad) so that the text does not depend on LAPACK's last bits.

Materials: ``link`` (a YAML primitive), ``link_equivalent`` (the equivalent box), ``payload`` (a
fixed link with mass, also its equivalent box). The hydraulic cylinders are not URDF joints (linkages between pivot points,
``actuators[].transmission``): they are not links here — the web view computes them from the linkage.

:func:`urdf_differences` says how a URDF on disk differs from the text a YAML generates (the loader,
hydro_dynamics.robot.robot_urdf, refuses a URDF that disagrees with its YAML).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import yaml

from hydro_common.descriptions import SerialRobot
from hydro_common.errors import ModelError
from hydro_common.schema import validate

from .inertia import InertiaError, box_inertia, check_inertia, cylinder_inertia
from .spatial import rot_x, rot_z, rpy_matrix, rpy_of


def _num(value) -> str:
    """Shortest exact text of a float; round-off residue below 1e-15 printed as 0."""
    v = float(value)
    return repr(0.0 if abs(v) < 1e-15 else v)


def _fmt(values) -> str:
    return " ".join(_num(v) for v in values)


def link_inertia(link: dict, where: str) -> np.ndarray:
    """Inertia about the centroid in kg·m² from one of the accepted YAML forms (of a body the
    schema validated: hydro_common.descriptions, one form per body).

    ``inertia`` (kg·m²), ``inertia_kgmm2`` (kg·mm², seed 000 Table 5; ×1e-6), ``cylinder`` or
    ``box`` primitives, or ``inertia_source`` (a tensor given in another description's link frame:
    ``tensor`` [ixx, iyy, izz, ixy, ixz, iyz], ``rpy`` of that tensor's frame in that link frame,
    ``to_source`` the 3×3 map p_source = A·p_here, so I_here = Aᵀ·R·T·Rᵀ·A).
    """
    mass = float(link["mass"])
    if "inertia" in link:
        tensor = np.array(link["inertia"], dtype=float)
    elif "inertia_kgmm2" in link:
        tensor = np.array(link["inertia_kgmm2"], dtype=float) * 1e-6
    elif "cylinder" in link:
        c = link["cylinder"]
        tensor = cylinder_inertia(mass, float(c["radius"]), float(c["length"]), c.get("axis", "z"))
    elif "box" in link:
        tensor = box_inertia(mass, link["box"]["size"])
    elif "inertia_source" in link:
        src = link["inertia_source"]
        ixx, iyy, izz, ixy, ixz, iyz = src["tensor"]
        t = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
        rot = rpy_matrix(*src.get("rpy", [0.0, 0.0, 0.0]))
        a = np.array(src.get("to_source", np.eye(3)), dtype=float)
        tensor = a.T @ rot @ t @ rot.T @ a
    else:
        raise ModelError(f"{where}: needs one of inertia, inertia_kgmm2, cylinder, box, inertia_source")
    return check_inertia(tensor, where, mass)


MATERIALS = {"link": "0.95 0.6 0.1 1.0", "link_equivalent": "0.6 0.6 0.65 1.0", "payload": "0.2 0.4 0.8 1.0"}
_AXIS_RPY = {"x": (0.0, math.pi / 2, 0.0), "y": (-math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}


def _rpy(rot) -> tuple[float, float, float]:
    """URDF rpy of ``rot``, also at pitch = ±π/2 (yaw 0 there), where rpy_of's roll is round-off."""
    if abs(rot[2, 0]) < 1.0 - 1e-12:
        return rpy_of(rot)
    sign = -float(np.sign(rot[2, 0]))          # pitch = +π/2 when rot[2, 0] = −1
    return math.atan2(sign * rot[0, 1], rot[1, 1]), sign * math.pi / 2, 0.0


def _principal_axes(tensor) -> tuple[np.ndarray, np.ndarray]:
    """(principal moments, proper rotation whose columns are the principal axes) of an inertia; a
    diagonal tensor (to round-off) keeps its frame exactly, so equal moments never leave the axes to
    LAPACK; eigenvector signs fixed (largest component positive)."""
    off = tensor - np.diag(np.diag(tensor))
    if np.all(np.abs(off) <= 1e-12 * np.abs(np.diag(tensor)).max()):   # round-off of a frame change
        return np.diag(tensor).copy(), np.eye(3)
    moments, axes = np.linalg.eigh(tensor)
    for k in range(3):
        if axes[np.argmax(np.abs(axes[:, k])), k] < 0:
            axes[:, k] = -axes[:, k]
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return moments, axes


def link_visual(link: dict, com, rpy, tensor, payload: bool = False):
    """(material, xyz, rpy, shape, attributes) of a link's visual, in its URDF frame: ``com`` and
    ``rpy`` of its inertial origin, ``tensor`` its inertia about the centroid in that frame (module
    docstring)."""
    rot = rpy_matrix(*rpy)
    if "cylinder" in link:
        c = link["cylinder"]
        r_axis = rot @ rpy_matrix(*_AXIS_RPY[c.get("axis", "z")])
        return ("link", com, _rpy(r_axis), "cylinder",
                {"radius": float(c["radius"]), "length": float(c["length"])})
    if "box" in link:
        return "link", com, rpy, "box", {"size": [float(v) for v in link["box"]["size"]]}
    moments, axes = _principal_axes(np.asarray(tensor, float))
    second = (moments.sum() / 2.0 - moments) / float(link["mass"])   # ∫x²dm/m about each principal axis
    size = [round(math.sqrt(12.0 * max(v, 0.0)), 9) for v in second]
    return ("payload" if payload else "link_equivalent", com, [round(v, 9) for v in _rpy(rot @ axes)],
            "box", {"size": size})


def _add_visual(link_el, visual):
    material, xyz, rpy, shape, attrs = visual
    for tag in ("visual", "collision"):
        el = ET.SubElement(link_el, tag)
        ET.SubElement(el, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))
        geometry = ET.SubElement(el, "geometry")
        ET.SubElement(geometry, shape, {k: _fmt(v) if isinstance(v, list) else _num(v)
                                        for k, v in attrs.items()})
        if tag == "visual":
            ET.SubElement(el, "material", name=material)


def _add_inertial(link_el, mass, com, rpy, tensor):
    inertial = ET.SubElement(link_el, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(com), rpy=_fmt(rpy))
    ET.SubElement(inertial, "mass", value=_num(mass))
    ET.SubElement(inertial, "inertia", ixx=_num(tensor[0, 0]), ixy=_num(tensor[0, 1]),
                  ixz=_num(tensor[0, 2]), iyy=_num(tensor[1, 1]), iyz=_num(tensor[1, 2]),
                  izz=_num(tensor[2, 2]))


def _add_joint(root, name, jtype, parent, child, xyz, rpy, axis=None, limit=None):
    joint = ET.SubElement(root, "joint", name=name, type=jtype)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=_fmt(axis))
    if limit is not None:
        lo, hi, vel, eff = limit
        ET.SubElement(joint, "limit", lower=_num(lo), upper=_num(hi), velocity=_num(vel),
                      effort=_num(eff))


def _limits(kin, i, n, where):
    lim = kin.get("limits", {})
    pos = lim.get("position", [[-math.pi, math.pi]] * n)
    vel = lim.get("velocity", [10.0] * n)
    eff = lim.get("effort", [1e6] * n)
    if not (len(pos) == len(vel) == len(eff) == n):
        raise ModelError(f"{where}.limits: position, velocity and effort need {n} entries each")
    lo, hi = pos[i]
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ModelError(f"{where}.limits.position[{i}]: need finite lower < upper, got {pos[i]}")
    return lo, hi, vel[i], eff[i]


def generate_urdf(desc: dict) -> str:
    """URDF text for a robot description (the parsed YAML of ``config/robots/<name>.yaml``; validated
    against its schema, hydro_common.descriptions.SerialRobot)."""
    validate(SerialRobot, desc, str(desc.get("name", "robot")) if isinstance(desc, dict) else "robot")
    name = desc["name"]
    kin = desc["kinematics"]
    links = desc["links"]
    base = desc.get("base_link", "base_link")
    root = ET.Element("robot", name=name)
    root.append(ET.Comment(f" generated by tools/gen_urdf.py from {name}.yaml: do not edit by hand "))
    for material, rgba in MATERIALS.items():
        ET.SubElement(ET.SubElement(root, "material", name=material), "color", rgba=rgba)
    ET.SubElement(root, "link", name=base)
    parent = base
    if kin["convention"] == "dh":
        dh = kin["dh"]
        a, alpha, d = (np.asarray(dh[k], float) for k in ("a", "alpha", "d"))
        n = len(a)
        off = np.asarray(dh.get("theta_offset", [0.0] * n), float)
        direction = np.asarray(dh.get("direction", [1.0] * n), float)
        names = kin.get("joint_names", [f"joint{i + 1}" for i in range(n)])
        if not (len(alpha) == len(d) == len(off) == len(direction) == len(names) == len(links) == n):
            raise ModelError(f"{name}: dh a/alpha/d/theta_offset/direction, joint_names and links "
                             f"must all have {n} entries")
        fixed_prev = (np.zeros(3), np.zeros(3))   # F_{i-1} as (xyz, rpy); identity for joint 1
        for i in range(n):
            where = f"{name}.links[{i}]"
            link = links[i]
            lname = link["name"]
            _add_joint(root, names[i], "revolute", parent, lname, *fixed_prev,
                       axis=(0.0, 0.0, direction[i]), limit=_limits(kin, i, n, f"{name}.kinematics"))
            rot_f = rot_z(off[i]) @ rot_x(alpha[i])
            p_f = rot_z(off[i]) @ np.array([a[i], 0.0, d[i]])
            rpy_f = np.array(rpy_of(rot_f))
            link_el = ET.SubElement(root, "link", name=lname)
            com = np.asarray(link["com"], float)   # in D-H frame i
            com_u = rot_f @ com + p_f
            tensor = link_inertia(link, where)
            _add_inertial(link_el, link["mass"], com_u, rpy_f, tensor)
            _add_visual(link_el, link_visual(link, com_u, rpy_f, tensor))
            fixed_prev = (p_f, rpy_f)
            parent = lname
        ee = desc.get("ee_frame", "ee")
        ET.SubElement(root, "link", name=ee)
        _add_joint(root, f"{ee}_fixed", "fixed", parent, ee, *fixed_prev)
    else:                                          # convention: joints
        joints = kin["joints"]
        if len(joints) != len(links):
            raise ModelError(f"{name}: kinematics.joints and links must have the same length")
        n = len(joints)
        fixed_links = desc.get("fixed_links", [])
        for i, (joint, link) in enumerate(zip(joints, links)):
            lname = link["name"]
            _add_joint(root, joint["name"], joint["type"], parent, lname, joint["origin"], (0.0, 0.0, 0.0),
                       axis=joint["axis"], limit=_limits(kin, i, n, f"{name}.kinematics"))
            link_el = ET.SubElement(root, "link", name=lname)
            tensor = link_inertia(link, f"{name}.links[{i}]")
            _add_inertial(link_el, link["mass"], link["com"], (0.0, 0.0, 0.0), tensor)
            _add_visual(link_el, link_visual(link, link["com"], (0.0, 0.0, 0.0), tensor))
            parent = lname
        for j, fixed in enumerate(fixed_links):
            where = f"{name}.fixed_links[{j}]"
            lname = fixed["name"]
            link_el = ET.SubElement(root, "link", name=lname)
            if "mass" in fixed:
                tensor = link_inertia(fixed, where)
                com = fixed.get("com", [0.0, 0.0, 0.0])
                _add_inertial(link_el, fixed["mass"], com, (0.0, 0.0, 0.0), tensor)
                _add_visual(link_el, link_visual(fixed, com, (0.0, 0.0, 0.0), tensor, payload=True))
            _add_joint(root, f"{lname}_fixed", "fixed", fixed["parent"], lname, fixed["origin"], (0.0, 0.0, 0.0))
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


# -- comparing a URDF with the one its YAML generates --------------------------------------------------
_PHRASES = {"inertial/mass value": "mass", "inertial/origin xyz": "centre of mass (inertial origin xyz)",
            "inertial/origin rpy": "inertia frame (inertial origin rpy)", "origin xyz": "origin xyz",
            "origin rpy": "origin rpy", "axis xyz": "axis"}


def _numbers(text):
    try:
        return np.array([float(v) for v in text.split()])
    except (AttributeError, ValueError):
        return None


def _same(a, b) -> bool:
    x, y = _numbers(a), _numbers(b)
    if x is not None and y is not None and x.shape == y.shape and x.size:
        return bool(np.allclose(x, y, rtol=1e-9, atol=1e-12))
    return a == b


def _compare(x, y, where, path, out):
    for attr in dict.fromkeys([*x.attrib, *y.attrib]):
        if not path and attr == "name":
            continue
        a, b = x.get(attr), y.get(attr)
        if not _same(a, b):
            key = "/".join(path) + (" " if path else "") + attr
            inertia = path == ["inertial", "inertia"]
            out.append((f"{where} {'inertia ' + attr if inertia else _PHRASES.get(key, key)}",
                        "absent" if a is None else a, "absent" if b is None else b))
    for tag in dict.fromkeys([c.tag for c in x] + [c.tag for c in y]):
        xs, ys = x.findall(tag), y.findall(tag)
        if len(xs) != len(ys):
            out.append((f"{where} {'/'.join(path + [tag])} count", str(len(xs)), str(len(ys))))
            continue
        for cx, cy in zip(xs, ys):
            _compare(cx, cy, where, path + [tag], out)


def urdf_differences(expected: str, actual: str) -> list[tuple[str, str, str]]:
    """How URDF text ``actual`` differs from ``expected`` (the text a YAML generates): a list of
    (what, expected value, actual value), e.g. ("link 'L3' mass", "600.0", "500.0"), in the order
    of ``expected``. Links, joints and materials are matched by name, their children by tag (in
    order); numbers compare to a relative 1e-9 (another writer's formatting is no difference);
    comments and layout are ignored. Empty if both describe the same robot."""
    a, b = ET.fromstring(expected), ET.fromstring(actual)
    out = []
    for tag in ("link", "joint", "material"):
        xs = {e.get("name"): e for e in a.findall(tag)}
        ys = {e.get("name"): e for e in b.findall(tag)}
        for name, x in xs.items():
            if name in ys:
                _compare(x, ys[name], f"{tag} '{name}'", [], out)
            else:
                out.append((f"{tag} '{name}'", "present", "absent"))
        out.extend((f"{tag} '{name}'", "absent", "present") for name in ys if name not in xs)
    if a.get("name") != b.get("name"):
        out.append(("robot name", repr(a.get("name")), repr(b.get("name"))))
    return out


def _urdf_of(yaml_path: Path):
    """(resolved URDF path, generated text) of a serial robot YAML, or None if it is none."""
    try:
        desc = yaml.safe_load(yaml_path.read_text())
        if not (isinstance(desc, dict) and isinstance(desc.get("urdf"), str) and "kinematics" in desc):
            return None
        return (yaml_path.parent / desc["urdf"]).resolve(), generate_urdf(desc)
    except Exception:                  # noqa: BLE001 — any unreadable neighbour is simply not an owner
        return None


def urdf_owners(urdf: Path, text: str) -> list[Path]:
    """The YAMLs in ``urdf``'s folder whose ``urdf`` key names it and that generate exactly ``text``
    (whose URDF that file is: a copied YAML still naming the original's URDF must not claim it)."""
    urdf = Path(urdf).resolve()
    owners = []
    for candidate in sorted(urdf.parent.glob("*.y*ml")):
        found = _urdf_of(candidate)
        if found is not None and found[0] == urdf and found[1] == text:
            owners.append(candidate)
    return owners


__all__ = ["generate_urdf", "urdf_differences", "urdf_owners", "link_inertia", "link_visual", "ModelError", "InertiaError"]
