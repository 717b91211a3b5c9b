"""The visual and collision geometry of the generated URDFs (issue 14): checked with an independent
URDF parser (yourdfpy) against Pinocchio's joint tree and kinematics, against the inertias the same
primitives give, and shown not to change the dynamics."""
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

ROOT = Path(__file__).resolve().parents[1]
URDFS = sorted((ROOT / "config" / "robots").glob("*.urdf"))
BEFORE_VISUALS = "b6ee0b6"        # the last commit whose URDFs had no <visual>/<collision>


def _strip(text: str) -> str:
    """The URDF without <visual>, <collision> and <material> elements (and layout whitespace)."""
    root = ET.fromstring(text)
    for parent in root.iter():
        for child in list(parent):
            if child.tag in ("visual", "collision", "material"):
                parent.remove(child)
    for el in root.iter():
        el.text = el.text.strip() if el.text else None
        el.tail = None
    return ET.tostring(root, encoding="unicode")


def _dynamics(text: str, q, v, a):
    model = pin.buildModelFromXML(text)
    data = model.createData()
    return pin.crba(model, data, q).copy(), pin.rnea(model, data, q, v, a).copy()


def _random_state(model, rng):
    q = pin.randomConfiguration(model, np.maximum(model.lowerPositionLimit, -3.0),
                                np.minimum(model.upperPositionLimit, 3.0))
    return q, rng.normal(size=model.nv), rng.normal(size=model.nv)


def test_every_robot_with_kinematics_has_a_urdf():
    assert {p.stem for p in URDFS} == {"hdhsm7", "hydroid_arm7", "pbvs_arm5", "ur5"}


@pytest.mark.parametrize("path", URDFS, ids=lambda p: p.stem)
def test_visuals_leave_dynamics_bit_identical(path):
    text = path.read_text()
    model = pin.buildModelFromXML(text)
    rng = np.random.default_rng(14)
    for _ in range(5):
        q, v, a = _random_state(model, rng)
        m_full, tau_full = _dynamics(text, q, v, a)
        m_bare, tau_bare = _dynamics(_strip(text), q, v, a)
        assert np.array_equal(m_full, m_bare) and np.array_equal(tau_full, tau_bare)


@pytest.mark.parametrize("path", URDFS, ids=lambda p: p.stem)
def test_inertials_unchanged_since_before_visuals(path):
    """Same <inertial>, <joint> and <link> elements as the URDF before visuals were generated."""
    old = subprocess.run(["git", "show", f"{BEFORE_VISUALS}:config/robots/{path.name}"], cwd=ROOT,
                         capture_output=True, text=True)
    if old.returncode != 0:
        pytest.skip(f"commit {BEFORE_VISUALS} not in this clone (shallow?): {old.stderr.strip()}")
    assert _strip(path.read_text()) == _strip(old.stdout)
    q, v, a = _random_state(pin.buildModelFromXML(old.stdout), np.random.default_rng(3))
    for new, before in zip(_dynamics(path.read_text(), q, v, a), _dynamics(old.stdout, q, v, a)):
        assert np.array_equal(new, before)


def _load(path):
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    assert urdf.validate(), urdf.errors
    return urdf


def _geometry(geometry):
    """(kind, volume, principal second moments ∫x², ∫y², ∫z² per unit mass) of a primitive."""
    if geometry.cylinder is not None:
        r, h = geometry.cylinder.radius, geometry.cylinder.length
        assert r > 0 and h > 0
        return "cylinder", np.pi * r * r * h, np.array([r * r / 4, r * r / 4, h * h / 12])
    if geometry.box is not None:
        size = np.asarray(geometry.box.size, float)
        assert (size > 0).all()
        return "box", size.prod(), size ** 2 / 12
    r = geometry.sphere.radius
    assert r > 0
    return "sphere", 4 / 3 * np.pi * r ** 3, np.full(3, r * r / 5)


@pytest.mark.parametrize("path", URDFS, ids=lambda p: p.stem)
def test_urdf_parses_with_yourdfpy_and_matches_pinocchio(path):
    urdf = _load(path)
    model = pin.buildModelFromXML(path.read_text())
    robot = urdf.robot
    joints = {j.name: j for j in robot.joints}
    parent_joint_of_link = {j.child: j.name for j in robot.joints}

    def movable_parent(link):                 # the nearest non-fixed joint above a link
        while link in parent_joint_of_link:
            joint = joints[parent_joint_of_link[link]]
            if joint.type != "fixed":
                return joint.name
            link = joint.parent
        return "universe"

    movable = [j for j in robot.joints if j.type != "fixed"]
    assert [j.name for j in movable] == list(model.names)[1:]
    for j in movable:
        assert model.names[model.parents[model.getJointId(j.name)]] == movable_parent(j.parent)

    # every link that a joint moves has a visual and an equal collision, with a declared material
    materials = {m.name for m in robot.materials}
    for link in robot.links:
        if link.inertial is None or link.inertial.mass == 0.0:
            assert not link.visuals
            continue
        assert len(link.visuals) == len(link.collisions) == 1, link.name
        visual, collision = link.visuals[0], link.collisions[0]
        assert np.allclose(visual.origin, collision.origin) and visual.geometry == collision.geometry
        assert visual.material.name in materials
        _geometry(visual.geometry)

    # forward kinematics of yourdfpy's scene graph equal Pinocchio's at random q
    data = model.createData()
    rng = np.random.default_rng(7)
    for _ in range(3):
        q, _, _ = _random_state(model, rng)
        urdf.update_cfg({name: q[model.joints[model.getJointId(name)].idx_q] for name in model.names[1:]})
        pin.framesForwardKinematics(model, data, q)
        for link in robot.links:
            expected = data.oMf[model.getFrameId(link.name)].homogeneous
            np.testing.assert_allclose(urdf.get_transform(link.name, urdf.base_link), expected, atol=1e-12)


@pytest.mark.parametrize("path", URDFS, ids=lambda p: p.stem)
def test_visual_shapes_are_the_links_solids(path):
    """Every visual, a YAML primitive or the equivalent box of a tensor given as numbers, is a solid of
    the link's mass with the link's inertia about the link's centre of mass (it is where the mass is)."""
    for link in _load(path).robot.links:
        if not link.visuals:
            continue
        visual, inertial = link.visuals[0], link.inertial
        assert visual.material.name in ("link", "link_equivalent", "payload")
        _, _, moments = _geometry(visual.geometry)
        np.testing.assert_allclose(visual.origin[:3, 3], inertial.origin[:3, 3], atol=1e-15)
        rot = visual.origin[:3, :3]
        inertia = inertial.mass * rot @ np.diag(moments.sum() - moments) @ rot.T   # I = tr(S)·1 − S
        in_link = inertial.origin[:3, :3] @ inertial.inertia @ inertial.origin[:3, :3].T
        np.testing.assert_allclose(inertia, in_link, rtol=0, atol=1e-7 * np.abs(in_link).max())
