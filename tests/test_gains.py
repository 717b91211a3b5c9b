"""Gains (issue 20): one controller factory, one gain loader, one range check — the schema generated
from a controller's GAINS table. A bad gain in a gains file, in a mapping and in a run-time
``set_gains`` (the ``ros2 param set`` path) is refused with the same message, and that message
follows the table."""
import ast
from pathlib import Path

import numpy as np
import pytest
import yaml

from hydro_control import registry
from hydro_control.base import Controller, Gain, GainError
from hydro_control.calibration import calibrate
from hydro_sim.model import load_model

SRC = Path(__file__).resolve().parents[1] / "src"


class Toy(Controller):
    """A controller the registry does not ship: its table alone declares its gains."""
    GAINS = {"kp": Gain(1.0, 0.0, 2.0, "V/m", "proportional"), "k1": Gain(5.0, 1.0, 9.0, "V/(m/s)", "", True)}

    def update(self, measurement, reference=None, feedforward=None):
        return self.saturate(np.zeros(self.n))


@pytest.fixture(scope="module")
def bench():
    return load_model("hydroid_bench")


def refused(call) -> str:
    with pytest.raises(GainError) as err:
        call()
    return str(err.value)


@pytest.mark.parametrize("name, key, value, message", [
    ("pid_position", "position_kp", -3.0, "must be within [0, 1000], got -3.0"),
    ("pid_position", "derivative_filter", 5.0, "must be within [0.0001, 1], got 5.0"),
    ("pid_position", "force_ki", [0.1, float("nan")], "must be within [0, 10000], got nan"),
    ("pid_position", "position_kd", "abc", "expected a number or a list of numbers (one per actuator), got 'abc'"),
    ("pid_position", "position_kd", True, "expected a number or a list of numbers (one per actuator), got True"),
    ("pid_position", "positon_ki", 0.1, "unknown key (did you mean 'position_ki'?)"),
])
def test_a_bad_gain_gets_the_schemas_message_from_a_file_a_mapping_and_set_gains(tmp_path, bench, name, key,
                                                                                   value, message):
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump({"gains": {key: value}}))
    expected = f"gains.{key}: {message}"
    assert refused(lambda: registry.load_gains(name, path)) == f"{path}: {expected}"
    assert refused(lambda: registry.make_controller(name, bench, str(path))) == f"{path}: {expected}"
    assert refused(lambda: registry.load_gains(name, {key: value})) == expected
    assert refused(lambda: registry.make_controller(name, bench, {key: value})) == expected
    ctrl = registry.make_controller(name, bench)
    before = dict(ctrl.gains)
    assert refused(lambda: ctrl.set_gains({key: value})) == expected
    assert ctrl.gains == before                                     # the old values kept


def test_the_check_is_the_gains_table_for_a_controller_of_ones_own(tmp_path, bench, monkeypatch):
    """A controller outside hydro_control, put into the registry's table: its GAINS table is the
    whole check — file, mapping and set_gains refuse kp = 2.5 against [0, 2] and take 1.5."""
    monkeypatch.setitem(registry.CONTROLLERS, "toy", Toy)
    path = tmp_path / "toy.yaml"
    path.write_text(yaml.safe_dump({"gains": {"kp": 2.5}}))
    expected = "gains.kp: must be within [0, 2], got 2.5"
    assert refused(lambda: registry.make_controller("toy", bench, str(path))) == f"{path}: {expected}"
    assert refused(lambda: registry.make_controller("toy", bench, {"kp": 2.5})) == expected
    ctrl = registry.make_controller("toy", bench, {"kp": 1.5})
    assert isinstance(ctrl, Toy) and ctrl.gains == {"kp": 1.5, "k1": 5.0}
    assert refused(lambda: ctrl.set_gains({"kp": 2.5})) == expected
    ctrl.set_gains({"kp": 0.5})
    assert ctrl.gains["kp"] == 0.5
    # 'calibrate' is for a gain the table marks so, resolved at load; set_gains wants a number
    assert refused(lambda: registry.load_gains("toy", {"kp": "calibrate"})).startswith(
        "gains.kp: expected a number or a list of numbers (one per actuator), got 'calibrate'")
    assert registry.load_gains("toy", {"k1": "calibrate"}) == {"k1": "calibrate"}
    assert refused(lambda: ctrl.set_gains({"k1": "calibrate"})).startswith("gains.k1: 'calibrate' is identified")


def test_calibrate_is_identified_on_the_model_the_controller_gets_and_robots_override(bench):
    """velocity.yaml says k1: calibrate; make_controller identifies it on the model it is given
    (two models whose valves differ get different k1), and pid_position.yaml's robots.hdhsm7
    section overrides its gains for a model named hdhsm7 only."""
    ctrl = registry.make_controller("velocity", load_model("platform3"))
    np.testing.assert_array_equal(ctrl.gains["k1"], calibrate(load_model("platform3"))["k1"])
    arm = load_model("hdhsm7")
    pid = registry.make_controller("pid_position", arm)
    section = yaml.safe_load((registry.gains_path("pid_position")).read_text())["robots"]["hdhsm7"]
    np.testing.assert_array_equal(pid.gains["position_kp"], section["position_kp"])
    assert registry.make_controller("pid_position", bench).gains["position_kp"] == 0.4     # the shared gains
    # backstepping's k1, k2 are not the valve constants: 'calibrate' is refused there
    assert refused(lambda: registry.load_gains("backstepping", {"k1": "calibrate"})) == (
        "gains.k1: expected a number or a list of numbers (one per actuator), got 'calibrate'")


def test_one_factory_and_one_loader():
    """make_controller and the gains readers are defined in hydro_control.registry only, and no
    controller module selects a class by an importlib string (the experiments' discovery of their
    own modules aside)."""
    for path in sorted((SRC / "hydro_control" / "hydro_control").rglob("*.py")):
        if "experiments" in path.parts:
            continue
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = {a.name for a in node.names} | {getattr(node, "module", None) or ""}
                assert "importlib" not in names, f"{path.name}:{node.lineno} imports importlib"
            if isinstance(node, ast.FunctionDef) and path.name != "registry.py":
                assert node.name not in ("make_controller", "load_gains", "read_gains", "read_gains_file",
                                         "resolve_gains"), f"{path.name}:{node.lineno} defines {node.name}"
