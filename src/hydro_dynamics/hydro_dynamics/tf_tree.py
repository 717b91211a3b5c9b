"""The transforms robot_state_publisher publishes, without ROS: for a URDF and joint positions q, the
pose of every joint's child link in its parent link (parent_link → child_link), split as
robot_state_publisher splits them — the fixed joints once (``/tf_static``), the movable ones per
``joint_states`` (``/tf``). Mimic joints follow their joint (q = multiplier · q_joint + offset), as
robot_state_publisher computes them; continuous joints take an angle like revolute ones.

Pinocchio parses the URDF and computes the forward kinematics: it is the parser and the kinematics
the dynamics already use (:mod:`hydro_dynamics.robot`), so TF and the model read the same file the
same way (origins in rpy, axes of any direction, the joint types) — nothing of it is written again
here. Only the joint list (names, parent and child links, type, mimic) is read with ElementTree,
since a Pinocchio model folds fixed joints and keeps no mimic relation (built with ``mimic=False``:
a mimic joint is an ordinary joint whose position is filled in here).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

MOVABLE = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str                  # revolute | continuous | prismatic | fixed
    parent: str                # parent link
    child: str                 # child link
    mimic: tuple | None = None  # (joint, multiplier, offset)


@dataclass(frozen=True)
class Transform:
    """``child`` in ``parent``: translation (m) and rotation as a quaternion (x, y, z, w), as
    geometry_msgs/Transform holds it; ``matrix`` the same as a 4×4."""
    parent: str
    child: str
    translation: tuple
    rotation: tuple
    matrix: np.ndarray


def read_joints(urdf: str) -> list[UrdfJoint]:
    """The URDF's joints in file order. ValueError naming the joint for a type TF cannot give from
    one position (floating, planar) or a mimic of an unknown or non-movable joint."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ValueError(f"URDF: not valid XML ({exc})") from None
    joints = []
    for el in root.findall("joint"):
        name, kind = el.get("name"), el.get("type")
        parent, child = el.find("parent"), el.find("child")
        if parent is None or child is None:
            raise ValueError(f"URDF joint {name!r}: needs <parent link> and <child link>")
        if kind not in MOVABLE + ("fixed",):
            raise ValueError(f"URDF joint {name!r}: type {kind!r} not supported (revolute, continuous, "
                             f"prismatic, fixed)")
        mimic = el.find("mimic")
        if mimic is not None and kind != "fixed":
            mimic = (mimic.get("joint"), float(mimic.get("multiplier", 1.0)), float(mimic.get("offset", 0.0)))
        else:
            mimic = None
        joints.append(UrdfJoint(name, kind, parent.get("link"), child.get("link"), mimic))
    movable = {j.name for j in joints if j.type in MOVABLE}
    for j in joints:
        if j.mimic is not None and (j.mimic[0] not in movable or j.mimic[0] == j.name):
            raise ValueError(f"URDF joint {j.name!r}: mimics {j.mimic[0]!r}, not another movable joint")
    return joints


def _transform(parent: str, child: str, placement) -> Transform:
    quat = pin.Quaternion(placement.rotation)
    if quat.w < 0:                           # one of the two equal quaternions, w ≥ 0
        quat = pin.Quaternion(-quat.w, -quat.x, -quat.y, -quat.z)
    return Transform(parent, child, tuple(float(v) for v in placement.translation),
                     (float(quat.x), float(quat.y), float(quat.z), float(quat.w)), placement.homogeneous.copy())


class TfTree:
    """The kinematic tree of one URDF. ``inputs``: the joints whose positions :meth:`moving` needs
    (the movable joints that mimic none, in file order); ``movable``: every joint :meth:`moving`
    gives a transform of (mimic ones included); ``fixed``: the fixed joints' transforms."""

    def __init__(self, urdf: str):
        self.joints = read_joints(urdf)
        try:
            self.model = pin.buildModelFromXML(urdf, mimic=False)
        except (RuntimeError, ValueError) as exc:
            raise ValueError(f"URDF: {exc}") from None
        self.data = self.model.createData()
        self.movable = [j for j in self.joints if j.type in MOVABLE]
        self.inputs = [j.name for j in self.movable if j.mimic is None]
        self._frame = {}
        for j in self.joints:
            for link in (j.parent, j.child):
                if link not in self._frame:
                    if not self.model.existFrame(link, pin.BODY):
                        raise ValueError(f"URDF link {link!r}: not in the model Pinocchio built")
                    self._frame[link] = self.model.getFrameId(link, pin.BODY)
        # where each movable joint's position goes in Pinocchio's q (continuous: cos, sin)
        self._slot = {}
        for j in self.movable:
            jid = self.model.getJointId(j.name)
            joint = self.model.joints[jid]
            self._slot[j.name] = (joint.idx_q, joint.nq)
        index = {name: k for k, name in enumerate(self.inputs)}
        self._source = [(j.name, index[j.mimic[0] if j.mimic else j.name],
                         *(j.mimic[1:] if j.mimic else (1.0, 0.0))) for j in self.movable]
        self.fixed = self._relative([j for j in self.joints if j.type == "fixed"], pin.neutral(self.model))

    def positions(self, q) -> dict[str, float]:
        """Every movable joint's position for ``q`` (the :attr:`inputs` in their order; mimics computed)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (len(self.inputs),):
            raise ValueError(f"need {len(self.inputs)} positions ({', '.join(self.inputs)}), got shape {q.shape}")
        return {name: multiplier * q[k] + offset for name, k, multiplier, offset in self._source}

    def configuration(self, q) -> np.ndarray:
        """Pinocchio's configuration vector for ``q`` (see :meth:`positions`)."""
        config = pin.neutral(self.model)
        for name, value in self.positions(q).items():
            start, nq = self._slot[name]
            config[start:start + nq] = (math.cos(value), math.sin(value)) if nq == 2 else value
        return config

    def moving(self, q) -> list[Transform]:
        """parent_link → child_link of every movable joint at ``q`` (file order)."""
        return self._relative(self.movable, self.configuration(q))

    def _relative(self, joints, config) -> list[Transform]:
        pin.framesForwardKinematics(self.model, self.data, config)
        placements = self.data.oMf
        return [_transform(j.parent, j.child, placements[self._frame[j.parent]].actInv(placements[self._frame[j.child]]))
                for j in joints]

    def read(self, names, positions) -> np.ndarray:
        """The :attr:`inputs`' positions from a joint_states message's ``names`` and ``positions``
        (reordered by the names when it has them — it may name more joints —, else exactly the
        inputs in order), finite. ValueError with the reason otherwise (the reader convention of
        hydro_common.step_node.read_joints)."""
        q, n = np.asarray(positions, dtype=float), len(self.inputs)
        names = list(names)
        if names:
            index = {name: i for i, name in enumerate(names)}
            missing = [name for name in self.inputs if name not in index]
            if missing or len(names) != len(q):
                raise ValueError(f"joints {names} with {len(q)} positions: {self.inputs} needed, one position each"
                                 + (f" (missing {missing})" if missing else ""))
            q = q[[index[name] for name in self.inputs]]
        if q.shape != (n,):
            raise ValueError(f"{len(q)} positions without names: need {n} ({', '.join(self.inputs)})")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"non-finite position {q[~np.isfinite(q)][0]} "
                             f"({self.inputs[int(np.flatnonzero(~np.isfinite(q))[0])]})")
        return q


def compose(transforms, root: str, tip: str) -> np.ndarray:
    """The 4×4 pose of link ``tip`` in link ``root`` from per-joint transforms (a TF lookup)."""
    parent_of = {t.child: t for t in transforms}
    pose, link = np.eye(4), tip
    while link != root:
        if link not in parent_of:
            raise ValueError(f"no transform chain from {root!r} to {tip!r} (stops at {link!r})")
        pose = parent_of[link].matrix @ pose
        link = parent_of[link].parent
    return pose
