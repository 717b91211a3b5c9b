"""hydro_dynamics.tf_tree (what robot_state_publisher computes, without ROS) against independent
references: the end-effector pose composed from the per-joint transforms equals the robot's own
forward kinematics (hydro_dynamics.robot.Robot.ee_pose) and the kinematics written straight from the
YAML (the D-H product, or the joint vectors and axes of the 'joints' convention) — not through any
URDF —; every per-joint transform equals yourdfpy's (another URDF parser and kinematics), on every
robot with a URDF and on a small URDF with what ours lack (a continuous joint, a mimic, an oblique
prismatic axis, a fixed joint inside the chain, a branch). A malformed joint_states is refused
with its reason."""
import io
import math

import numpy as np
import pytest
import yourdfpy

from hydro_common.paths import read_description
from hydro_dynamics.robot import load_robot
from hydro_dynamics.tf_tree import TfTree, compose

ROBOTS = ["hdhsm7", "pbvs_arm5", "hydroid_arm7", "ur5"]


def rot(axis, angle):
    """Rodrigues' formula, a 4×4 rotation about the unit ``axis``."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    return T


def trans(v):
    T = np.eye(4)
    T[:3, 3] = v
    return T


def yaml_fk(desc, q):
    """The end frame in the base frame from the YAML's kinematics alone."""
    kin, T = desc["kinematics"], np.eye(4)
    if kin["convention"] == "dh":
        dh = kin["dh"]
        n = len(dh["a"])
        offset, direction = dh.get("theta_offset", [0.0] * n), dh.get("direction", [1.0] * n)
        for i in range(n):
            T = (T @ rot([0, 0, 1], direction[i] * q[i] + offset[i]) @ trans([0, 0, dh["d"][i]])
                 @ trans([dh["a"][i], 0, 0]) @ rot([1, 0, 0], dh["alpha"][i]))
        return T
    frames = {desc["base_link"]: T}
    parent = desc["base_link"]
    for joint, link, qi in zip(kin["joints"], desc["links"], q):
        motion = rot(joint["axis"], qi) if joint["type"] == "revolute" else trans(np.asarray(joint["axis"], float) * qi)
        frames[link["name"]] = frames[parent] @ trans(joint["origin"]) @ motion
        parent = link["name"]
    for fixed in desc.get("fixed_links", []):
        frames[fixed["name"]] = frames[fixed["parent"]] @ trans(fixed["origin"])
    return frames[desc["ee_frame"]]


def random_q(robot, rng):
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return rng.uniform(lo, hi)


@pytest.mark.parametrize("name", ROBOTS)
def test_end_effector_from_the_transforms_is_the_robots_forward_kinematics(name):
    robot = load_robot(name)
    _, desc = read_description(name)
    tree = TfTree(robot.urdf_text)
    assert tree.inputs == robot.joint_names
    rng = np.random.default_rng(21)
    worst = 0.0
    for _ in range(200):
        q = random_q(robot, rng)
        pose = compose(tree.moving(q) + tree.fixed, desc["base_link"], desc["ee_frame"])
        worst = max(worst, np.abs(pose - robot.ee_pose(q)).max(), np.abs(pose - yaml_fk(desc, q)).max())
    assert worst <= 1e-9          # observed 5.3e-15 (hdhsm7, metres of reach), ≤ 2.2e-15 the others


@pytest.mark.parametrize("name", ROBOTS)
def test_every_joint_transform_is_yourdfpys(name):
    robot = load_robot(name)
    tree = TfTree(robot.urdf_text)
    ref = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False, build_collision_scene_graph=False)
    assert [t.child for t in tree.fixed] == [j.child for j in ref.joint_map.values() if j.type == "fixed"]
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = random_q(robot, rng)
        ref.update_cfg(dict(zip(robot.joint_names, q)))
        for t in tree.moving(q) + tree.fixed:
            np.testing.assert_allclose(t.matrix, ref.get_transform(t.child, t.parent), rtol=0, atol=1e-12)


SMALL = """<?xml version="1.0"?>
<robot name="small">
  <link name="base"/><link name="turret"/><link name="mount"/><link name="slide"/>
  <link name="finger_a"/><link name="finger_b"/><link name="camera"/>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="turret"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.2 1.1"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="mount_fixed" type="fixed">
    <parent link="turret"/><child link="mount"/><origin xyz="0 0 0.25" rpy="0 1.5707963267948966 0"/>
  </joint>
  <joint name="extend" type="prismatic">
    <parent link="mount"/><child link="slide"/>
    <origin xyz="0.05 0 0" rpy="0 0 0.4"/><axis xyz="1 2 2"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="grip" type="revolute">
    <parent link="slide"/><child link="finger_a"/>
    <origin xyz="0 0.02 0" rpy="0 0 0"/><axis xyz="0.3 -0.4 0.866"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="grip_mirror" type="revolute">
    <parent link="slide"/><child link="finger_b"/>
    <origin xyz="0 -0.02 0" rpy="3.141592653589793 0 0"/><axis xyz="0.3 -0.4 0.866"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="grip" multiplier="-0.5" offset="0.1"/>
  </joint>
  <joint name="camera_fixed" type="fixed">
    <parent link="turret"/><child link="camera"/><origin xyz="0.0 0.1 0.0" rpy="-1.2 0.1 0.3"/>
  </joint>
</robot>
"""


def test_continuous_mimic_oblique_prismatic_and_a_branch_as_yourdfpy():
    tree = TfTree(SMALL)
    assert tree.inputs == ["spin", "extend", "grip"]
    assert [(t.parent, t.child) for t in tree.fixed] == [("turret", "mount"), ("turret", "camera")]
    assert [(t.parent, t.child) for t in tree.moving([0, 0, 0])] == [
        ("base", "turret"), ("mount", "slide"), ("slide", "finger_a"), ("slide", "finger_b")]
    # yourdfpy moves a prismatic joint by q times the axis as written; KDL (robot_state_publisher)
    # and Pinocchio normalise it first, as the URDF spec means it: yourdfpy gets the unit axis
    unit = SMALL.replace('axis xyz="1 2 2"', f'axis xyz="{1 / 3!r} {2 / 3!r} {2 / 3!r}"')
    ref = yourdfpy.URDF.load(io.StringIO(unit), load_meshes=False, build_collision_scene_graph=False)
    assert list(ref.actuated_joint_names) == tree.inputs
    rng = np.random.default_rng(3)
    for q in [np.array([5.0, 0.7, -0.9])] + [rng.uniform(-1, 1, 3) * [7, 1, 1] for _ in range(20)]:
        ref.update_cfg(dict(zip(tree.inputs, q)))
        for t in tree.moving(q) + tree.fixed:
            np.testing.assert_allclose(t.matrix, ref.get_transform(t.child, t.parent), rtol=0, atol=1e-12)
            x, y, z, w = t.rotation                        # the quaternion is the matrix's rotation
            assert w >= 0 and abs(x * x + y * y + z * z + w * w - 1) < 1e-12
            R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                          [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                          [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
            np.testing.assert_allclose(R, t.matrix[:3, :3], atol=1e-12)
            np.testing.assert_allclose(t.translation, t.matrix[:3, 3], atol=0)
    # by hand: the mimic's angle, and the slide moving along its unit axis (1, 2, 2)/3 in its joint
    # frame (the origin: 0.05 along x, turned 0.4 rad about z)
    positions = tree.positions([0.0, 0.3, 0.8])
    assert positions["grip_mirror"] == pytest.approx(-0.5 * 0.8 + 0.1, abs=1e-15)
    slide = next(t for t in tree.moving([0.0, 0.3, 0.8]) if t.child == "slide")
    c, s = math.cos(0.4), math.sin(0.4)
    np.testing.assert_allclose(slide.translation, [0.05 + 0.1 * c - 0.2 * s, 0.1 * s + 0.2 * c, 0.2], atol=1e-15)


def test_joint_states_reader_refuses_malformed_messages():
    tree = TfTree(SMALL)
    np.testing.assert_array_equal(tree.read(["grip", "x", "spin", "extend"], [3.0, 9.0, 1.0, 2.0]), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(tree.read([], [1.0, 2.0, 3.0]), [1.0, 2.0, 3.0])
    for names, positions, reason in [
            (["spin", "extend"], [1.0, 2.0], r"missing \['grip'\]"),
            (["spin", "extend", "grip"], [1.0, 2.0], "one position each"),
            ([], [1.0, 2.0], "2 positions without names: need 3"),
            (["spin", "extend", "grip"], [1.0, float("nan"), 3.0], r"non-finite position nan \(extend\)"),
            ([], [1.0, 2.0, float("inf")], r"non-finite position inf \(grip\)")]:
        with pytest.raises(ValueError, match=reason):
            tree.read(names, positions)


@pytest.mark.parametrize("urdf, reason", [
    (SMALL.replace('type="continuous"', 'type="floating"'), "joint 'spin': type 'floating' not supported"),
    (SMALL.replace('<mimic joint="grip"', '<mimic joint="mount_fixed"'), "mimics 'mount_fixed'"),
    ("<robot", "not valid XML")])
def test_unsupported_urdfs_are_refused_naming_the_joint(urdf, reason):
    with pytest.raises(ValueError, match=reason):
        TfTree(urdf)
