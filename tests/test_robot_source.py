"""One source of truth per robot (issue 20): a serial robot's YAML is its description and its URDF is
generated from it at load (hydro_dynamics.robot.robot_urdf). A copied YAML with a changed link mass,
run by path, gets that mass (the torques change by the closed form −Δm·J_cᵀ·g, computed here from
the YAML's joint table without Pinocchio or a URDF); a URDF on disk that disagrees with its YAML is
refused with one line naming the link and both values; a robot outside config/ works by path
(its URDF written beside it, relative paths against the YAML's folder) — also in the plant node."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from std_msgs.msg import String
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from conftest import node_executable, spin_until
from hydro_common.errors import ModelError
from hydro_dynamics.robot import load_robot
from hydro_dynamics.urdf_gen import generate_urdf
from hydro_sim.plant import load_plant

REPO = Path(__file__).resolve().parents[1]
HDHSM7 = REPO / "config" / "robots" / "hdhsm7.yaml"
OLD_L3, NEW_L3 = "{name: L3, mass: 500.0,", "{name: L3, mass: 650.0,"


def _copy(folder: Path, name="my.yaml", text=None, **replace) -> Path:
    """hdhsm7.yaml copied as a user would (its text, comments kept), L3's mass 500 → 650 kg."""
    folder.mkdir(parents=True, exist_ok=True)
    text = (text or HDHSM7.read_text()).replace(OLD_L3, NEW_L3)
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    (folder / name).write_text(text)
    return folder / name


def _rot(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def _centre_of_mass(desc, link, q):
    """World position of link ``link``'s centre of mass from the YAML's ``joints`` table (frames
    parallel to the parent's at q = 0): p = Σ R_0…R_{i-1}·origin_i (+ q_i·axis_i if prismatic)."""
    rot, pos = np.eye(3), np.zeros(3)
    for joint, qi in zip(desc["kinematics"]["joints"][:link + 1], q):
        pos = pos + rot @ np.asarray(joint["origin"], float)
        if joint["type"] == "revolute":
            rot = rot @ _rot(joint["axis"], qi)
        else:
            pos = pos + rot @ (qi * np.asarray(joint["axis"], float) / np.linalg.norm(joint["axis"]))
    return pos + rot @ np.asarray(desc["links"][link]["com"], float)


def test_a_copy_with_a_changed_link_mass_has_the_changed_torques(tmp_path):
    """The issue's new user: hdhsm7.yaml copied (no URDF copied) with L3 500 → 650 kg, run by path.
    Static torques change by −Δm·J_c(q)ᵀ·g (J_c by central differences of L3's centre of mass from
    the YAML's joint table); moving torques are not the original's; NERM = Lagrange on the copy."""
    path = _copy(tmp_path)
    desc = yaml.safe_load(path.read_text())
    original, copy = load_robot("hdhsm7"), load_plant(str(path)).robot
    assert copy.model.inertias[3].mass == 650.0 and original.model.inertias[3].mass == 500.0
    g = np.asarray(desc["gravity"], float)
    rng = np.random.default_rng(20)
    lo, hi = copy.model.lowerPositionLimit, copy.model.upperPositionLimit
    zero = np.zeros(copy.nq)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        jac = np.empty((3, copy.nq))
        for j in range(copy.nq):
            dq = np.zeros(copy.nq)
            dq[j] = 1e-6
            jac[:, j] = (_centre_of_mass(desc, 2, q + dq) - _centre_of_mass(desc, 2, q - dq)) / 2e-6
        expected = -150.0 * jac.T @ g
        change = copy.inverse_dynamics(q, zero, zero) - original.inverse_dynamics(q, zero, zero)
        assert np.abs(expected).max() > 100.0                      # L3's weight acts on H2 and H3
        assert np.allclose(change, expected, rtol=0, atol=1e-6 * np.abs(expected).max())  # seen ≤ 1.3e-10
        qd, qdd = rng.normal(size=copy.nq), rng.normal(size=copy.nq)
        moving = copy.inverse_dynamics(q, qd, qdd)
        assert not np.allclose(moving, original.inverse_dynamics(q, qd, qdd))
        assert np.allclose(copy.inverse_dynamics(q, qd, qdd, "lagrange"), moving,
                           rtol=1e-9, atol=1e-9 * np.abs(moving).max())


def test_a_robot_outside_config_loads_by_path_with_its_urdf_beside_its_yaml(tmp_path, monkeypatch):
    """A YAML in a tmp folder naming ``urdf: models/my_crane.urdf``, loaded from another working
    directory: the URDF is generated at tmp/robots/models/ (relative to the YAML, not the cwd) with
    the YAML's mass, and a second load reads it back without complaint."""
    path = _copy(tmp_path / "robots", **{"name: hdhsm7\n": "name: my_crane\n",
                                          "urdf: hdhsm7.urdf": "urdf: models/my_crane.urdf"})
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    plant = load_plant(str(path))
    urdf = tmp_path / "robots" / "models" / "my_crane.urdf"
    assert plant.robot.urdf_path == urdf and plant.robot.name == "my_crane"
    assert urdf.read_text() == generate_urdf(yaml.safe_load(path.read_text())) == plant.robot.urdf_text
    assert '<mass value="650.0" />' in urdf.read_text()
    assert list(elsewhere.iterdir()) == []
    again = load_robot(str(path))
    assert again.model.inertias[3].mass == 650.0


@pytest.mark.parametrize("edit, named", [
    (lambda t: t.replace('<mass value="650.0" />', '<mass value="500.0" />'),
     r"my_crane: link 'L3' mass is 650\.0 in my\.yaml but 500\.0 in .*my_crane\.urdf"),
    (lambda t: t.replace('<origin xyz="0.0 0.7 0.3" rpy="0.0 0.0 0.0" />',
                         '<origin xyz="0.0 0.75 0.3" rpy="0.0 0.0 0.0" />'),
     r"my_crane: joint 'H2' origin xyz is 0\.0 0\.7 0\.3 in my\.yaml but 0\.0 0\.75 0\.3 in .*my_crane\.urdf"),
    (lambda t: t.replace('ixx="554.494053"', 'ixx="560.0"'),
     r"my_crane: link 'L3' inertia ixx is 554\.494053 in my\.yaml but 560\.0 in .*my_crane\.urdf"),
])
def test_a_urdf_that_disagrees_with_its_yaml_is_refused_naming_the_link(tmp_path, edit, named):
    """The URDF beside the YAML edited by hand (or left stale): one line naming the robot, the link
    or joint, both values and the remedy; `tools/gen_urdf.py PATH` regenerates it and the robot loads."""
    path = _copy(tmp_path, **{"name: hdhsm7\n": "name: my_crane\n", "urdf: hdhsm7.urdf": "urdf: my_crane.urdf"})
    load_robot(str(path))                                       # writes my_crane.urdf
    urdf = tmp_path / "my_crane.urdf"
    stale = edit(urdf.read_text())
    assert stale != urdf.read_text()
    urdf.write_text(stale)
    with pytest.raises(ModelError, match=named) as error:
        load_robot(str(path))
    message = str(error.value)
    assert "\n" not in message and f"python tools/gen_urdf.py {path}" in message
    result = subprocess.run([sys.executable, str(REPO / "tools/gen_urdf.py"), str(path)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert load_robot(str(path)).model.inertias[3].mass == 650.0


def test_the_reported_case_a_copy_with_the_original_urdf_is_refused(tmp_path):
    """Both files copied into one folder and the copy's mass changed (what kept the old mass before):
    refused, and since hdhsm7.urdf is the unchanged hdhsm7.yaml's, the remedy is a URDF of its own —
    gen_urdf.py refuses to overwrite the original's URDF."""
    for name in ("hdhsm7.yaml", "hdhsm7.urdf"):
        (tmp_path / name).write_text((HDHSM7.parent / name).read_text())
    path = _copy(tmp_path)
    with pytest.raises(ModelError, match=r"hdhsm7: link 'L3' mass is 650\.0 in my\.yaml but 500\.0 in "
                                         r".*hdhsm7\.urdf.*hdhsm7\.urdf is hdhsm7\.yaml's URDF"):
        load_robot(str(path))
    before = (tmp_path / "hdhsm7.urdf").read_text()
    result = subprocess.run([sys.executable, str(REPO / "tools/gen_urdf.py"), str(path)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "hdhsm7.urdf is hdhsm7.yaml's URDF" in result.stderr
    assert (tmp_path / "hdhsm7.urdf").read_text() == before
    assert load_robot(str(tmp_path / "hdhsm7.yaml")).model.inertias[3].mass == 500.0


@pytest.mark.dds
def test_the_plant_node_refuses_a_disagreeing_urdf_in_one_line(tmp_path):
    path = _copy(tmp_path, **{"urdf: hdhsm7.urdf": "urdf: my.urdf"})
    (tmp_path / "my.urdf").write_text((HDHSM7.parent / "hdhsm7.urdf").read_text())
    result = subprocess.run([str(node_executable("hydro_sim", "plant_node")), "--ros-args", "-p", f"robot:={path}"],
                            capture_output=True, text=True, timeout=120)        # hang guard only
    assert result.returncode == 2, result.stdout + result.stderr
    lines = [line for line in (result.stdout + result.stderr).splitlines() if "link 'L3'" in line]
    assert len(lines) == 1 and "mass is 650.0 in my.yaml but 500.0 in" in lines[0], result.stderr
    assert "Traceback" not in result.stderr


LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.mark.dds
def test_the_plant_node_runs_a_robot_by_path(launch, ros, tmp_path):
    """`plant_node --ros-args -p robot:=/tmp/…/my.yaml` with no URDF there: it starts and publishes,
    on robot_description, the URDF generated from that YAML (L3 at 650 kg), written beside it."""
    node, executor = ros
    path = _copy(tmp_path / "robots", **{"urdf: hdhsm7.urdf": "urdf: my.urdf"})
    received = []
    node.create_subscription(String, "robot_description", lambda msg: received.append(msg.data), LATCHED)
    plant = launch("hydro_sim", "plant_node", "-p", f"robot:={path}")
    assert spin_until(executor, lambda: received, 60), plant.log()       # 60 s: a hang guard
    assert received[0] == generate_urdf(yaml.safe_load(path.read_text())) == (path.parent / "my.urdf").read_text()
    assert '<mass value="650.0" />' in received[0]
    plant.stop()
