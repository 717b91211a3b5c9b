"""Issue 13.9: every YAML the project reads has a declared schema. Shipped files validate; a typo,
a wrong type or an out-of-range value is one error naming the file, the full key path and (for a
typo) the nearest valid key; docs/CONFIG.md is what the schemas generate. The four items of the
issue: a pump's pressure from its relief, any bench actuator name, initial chamber pressures
(checked against Newton and the first published state) and pump leakage (against the steady
pressure Q_pump/C_leak of the linear leakage law)."""
import copy
import math
import subprocess
import sys

import numpy as np
import pytest
import yaml
from rclpy.qos import QoSProfile, ReliabilityPolicy
from scipy.optimize import brentq
from std_msgs.msg import Float64MultiArray

from hydro_bringup.launcher import ScenarioError, load_scenario
from hydro_common.errors import ModelError
from hydro_common.layout import HYDRAULICS
from hydro_common.paths import read_description, robots_directory
from hydro_control.base import GainError
from hydro_control.registry import GAINS_FILES, read_gains_file
from hydro_dynamics.eye_in_hand import load_vision_config
from hydro_sim.hydraulics import HydraulicSystem
from hydro_sim.mismatch import parse as mismatch_parse, read_named as mismatch_read
from hydro_sim.plant import ActuatorBench, load_plant

from conftest import REPO, spin_until

CONFIG = REPO / "config"


def raw(path):
    return yaml.safe_load(path.read_text())


def write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def robot_yaml(tmp_path, name, change):
    """A copy of config/robots/<name>.yaml changed by change(desc), its URDF found by absolute path."""
    desc = copy.deepcopy(raw(robots_directory() / f"{name}.yaml"))
    if "urdf" in desc:
        desc["urdf"] = str(robots_directory() / desc["urdf"])
    change(desc)
    return write(tmp_path, f"{name}.yaml", desc)


# -- every shipped file ---------------------------------------------------------------------------------
READERS = {"robots": lambda p: read_description(str(p)), "scenarios": load_scenario,
           "controllers": read_gains_file, "vision": load_vision_config,
           "mismatch": lambda p: mismatch_parse(mismatch_read(p.stem))}


def test_every_config_family_has_a_reader_that_validates():
    """A new folder of YAMLs under config/ must come with its schema (and a reader here)."""
    families = {p.parent.name for p in CONFIG.rglob("*.yaml")}
    assert families == set(READERS), families


@pytest.mark.parametrize("path", sorted(p for p in CONFIG.rglob("*.yaml") if p.parent.name in READERS),
                         ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_shipped_yaml_validates(path):
    READERS[path.parent.name](path)


def test_every_shipped_gains_file_has_its_family():
    assert {p.stem for p in (CONFIG / "controllers").glob("*.yaml")} == set(GAINS_FILES)


# -- typos: the nearest valid key, the full path, the file -------------------------------------------
def test_hydraulics_typo_in_a_robot_names_file_path_and_nearest_key(tmp_path):
    path = robot_yaml(tmp_path, "pbvs_arm5",
                      lambda d: d["hydraulics"]["actuators"]["C2"]["valve"].update(discharge_coefficent=0.9))
    with pytest.raises(ModelError) as err:
        read_description(str(path))
    assert str(err.value) == (f"{path}: hydraulics.actuators.C2.valve.discharge_coefficent: unknown key "
                              "(did you mean 'discharge_coefficient'?)")


def test_bench_actuator_typo(tmp_path):
    path = robot_yaml(tmp_path, "hydroid_bench", lambda d: d["hydraulics"]["actuators"]["cylinder"].update(aera_a=5.0))
    with pytest.raises(ModelError) as err:
        load_plant(str(path))
    assert str(err.value) == f"{path}: hydraulics.actuators.cylinder.aera_a: unknown key (did you mean 'area_a'?)"


def test_hydraulics_built_in_code_is_checked_too():
    """A description changed in code (an experiment's variant) never passes unchecked."""
    spec = copy.deepcopy(raw(robots_directory() / "pbvs_arm5.yaml")["hydraulics"])
    spec["actuators"]["C3"]["friction"]["viscus"] = 1.0
    with pytest.raises(ModelError) as err:
        HydraulicSystem(spec, ["S1", "C2", "C3", "W4", "G5"], "pbvs_arm5.hydraulics")
    assert str(err.value) == "pbvs_arm5.hydraulics.actuators.C3.friction.viscus: unknown key (did you mean 'viscous'?)"


@pytest.mark.parametrize("name, change, message", [
    ("hdhsm7", lambda d: d.update(ee_fram="L8"), "ee_fram: unknown key (did you mean 'ee_frame'?)"),
    ("hdhsm7", lambda d: d["kinematics"]["joints"][2].update(orign=[0, 0, 0]),
     "kinematics.joints[2].orign: unknown key (did you mean 'origin'?)"),
    ("ur5", lambda d: d["links"][4]["inertia_source"].update(to_sorce=None),
     "links[4].inertia_source.to_sorce: unknown key (did you mean 'to_source'?)"),
    ("platform3", lambda d: d["legs"].update(strok=0.4), "legs.strok: unknown key (did you mean 'stroke'?)"),
    ("hydroid_bench", lambda d: d["bench"].update(dampng=1.0), "bench.dampng: unknown key (did you mean 'damping'?)"),
    ("hdhsm7", lambda d: d["hydraulics"]["supply"].update(relief_flow_gian=1.0),
     "hydraulics.supply.relief_flow_gian: unknown key (did you mean 'relief_flow_gain'?)"),
    ("hdhsm7", lambda d: d["hydraulics"]["actuators"]["D1"]["valve"]["dynamics"].update(omega=1.0),
     "hydraulics.actuators.D1.valve.dynamics.omega: unknown key (did you mean 'omega_n'?)"),
    ("hdhsm7", lambda d: d["hydraulics"]["actuators"]["D3"].update(type="cylindr"),
     "hydraulics.actuators.D3.type: must be one of 'cylinder', 'motor', got 'cylindr' (did you mean 'cylinder'?)"),
])
def test_description_typos(tmp_path, name, change, message):
    path = robot_yaml(tmp_path, name, change)
    with pytest.raises(ModelError) as err:
        read_description(str(path))
    assert str(err.value) == f"{path}: {message}"


def test_scenario_typo(tmp_path):
    desc = raw(CONFIG / "scenarios" / "hdhsm7_open_loop.yaml")
    desc["nodes"][1]["paramters"] = desc["nodes"][1].pop("parameters")
    path = write(tmp_path, "s.yaml", desc)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(err.value) == f"{path}: nodes[1].paramters: unknown key (did you mean 'parameters'?)"
    desc = raw(CONFIG / "scenarios" / "hdhsm7_open_loop.yaml")
    desc["durration"] = desc.pop("duration")
    with pytest.raises(ScenarioError, match=r"s2.yaml: durration: unknown key \(did you mean 'duration'\?\)"):
        load_scenario(write(tmp_path, "s2.yaml", desc))


def test_gains_typo(tmp_path):
    desc = raw(CONFIG / "controllers" / "backstepping.yaml")
    desc["robots"]["hdhsm7"]["k33"] = desc["robots"]["hdhsm7"].pop("k3")
    path = write(tmp_path, "backstepping.yaml", desc)
    with pytest.raises(GainError) as err:
        read_gains_file(path, "hdhsm7")
    assert str(err.value) == f"{path}: robots.hdhsm7.k33: unknown key (did you mean 'k3'?)"
    desc = {"gains": {"position_kp": 0.4, "positon_ki": 0.1}}
    with pytest.raises(GainError, match=r"gains.positon_ki: unknown key \(did you mean 'position_ki'\?\)"):
        read_gains_file(write(tmp_path, "mine.yaml", desc), controller="pid_position")


# -- wrong types and ranges ----------------------------------------------------------------------------
@pytest.mark.parametrize("name, change, message", [
    ("pbvs_arm5", lambda d: d["hydraulics"]["actuators"]["C2"].update(bore="abc"),
     "hydraulics.actuators.C2.bore: expected a number, got 'abc'"),
    ("pbvs_arm5", lambda d: d["hydraulics"]["actuators"]["C2"].update(bore=-1.0),
     "hydraulics.actuators.C2.bore: must be > 0, got -1.0"),
    ("pbvs_arm5", lambda d: d["hydraulics"]["actuators"]["C2"]["valve"].update(laps=[0.0, 0.0, 1.5, 0.0]),
     "hydraulics.actuators.C2.valve.laps[2]: must be ≤ 1, got 1.5"),
    ("pbvs_arm5", lambda d: d["hydraulics"]["fluid"].update(bulk_modulus=float("nan")),
     "hydraulics.fluid.bulk_modulus: must be a finite number, got nan"),
    ("pbvs_arm5", lambda d: d["hydraulics"]["actuators"]["C2"].update(end_stop={"enabled": "maybe"}),
     "hydraulics.actuators.C2.end_stop.enabled: expected true or false, got 'maybe'"),
    ("pbvs_arm5", lambda d: d.update(gravity=[0.0, -9.81]), "gravity: need 3 entries, got 2"),
    ("pbvs_arm5", lambda d: d["links"][2].update(mass=0.0), "links[2].mass: must be > 0, got 0.0"),
    ("pbvs_arm5", lambda d: d["kinematics"]["limits"].update(velocity=[1.0, 1.0, -1.0, 1.0, 1.0]),
     "kinematics.limits.velocity[2]: must be > 0, got -1.0"),
    ("hdhsm7", lambda d: d["hydraulics"]["supply"].update(pump_flow=[1.0]),
     "hydraulics.supply.pump_flow: expected a number, got [1.0]"),
    ("hydroid_bench", lambda d: d["bench"].update(initial_spool=1.5),
     "bench.initial_spool: must be ≤ 1, got 1.5"),
    ("hydroid_bench", lambda d: d["hydraulics"]["actuators"]["cylinder"].pop("stroke"),
     "hydraulics.actuators.cylinder: missing key 'stroke'"),
    ("platform3", lambda d: d["legs"]["piston"].update(mass=-6.5), "legs.piston.mass: must be > 0, got -6.5"),
])
def test_description_types_and_ranges(tmp_path, name, change, message):
    path = robot_yaml(tmp_path, name, change)
    with pytest.raises(ModelError) as err:
        read_description(str(path))
    assert str(err.value) == f"{path}: {message}"


def test_keys_of_two_forms_are_refused(tmp_path):
    """A key that the other form would have silently ignored is an error."""
    path = robot_yaml(tmp_path, "pbvs_arm5", lambda d: d["hydraulics"]["actuators"]["C2"].update(area_a=1e-3))
    with pytest.raises(ModelError, match=r"actuators.C2: give one of areas / diameters: 'area_a' and 'bore'"):
        read_description(str(path))
    path = robot_yaml(tmp_path, "pbvs_arm5", lambda d: d["hydraulics"]["actuators"]["S1"]["friction"].update(sigma0=1e5))
    with pytest.raises(ModelError, match=r"actuators.S1.friction.sigma0: is for model: lugre"):
        read_description(str(path))


def test_scenario_and_gains_types_and_ranges(tmp_path):
    desc = raw(CONFIG / "scenarios" / "bench_step.yaml")
    for value, message in (("long", "duration: expected a number, got 'long'"),
                           (-1.0, "duration: must be ≥ 0, got -1.0")):
        path = write(tmp_path, "s.yaml", dict(desc, duration=value))
        with pytest.raises(ScenarioError) as err:
            load_scenario(path)
        assert str(err.value) == f"{path}: {message}"
    for value, message in (("fast", "gains.Kp: expected a number or a list of numbers (one per actuator), got 'fast'"),
                           (-1.0, "gains.Kp: must be within [0, 1000], got -1.0"),
                           ([20.0, 2e3, 20.0], "gains.Kp: must be within [0, 1000], got 2000.0")):
        path = write(tmp_path, "velocity.yaml", {"gains": {"k1": "calibrate", "Kp": value}})
        with pytest.raises(GainError) as err:
            read_gains_file(path)
        assert str(err.value) == f"{path}: {message}"


# -- the reference docs ----------------------------------------------------------------------------------
def test_config_docs_are_what_the_schemas_generate():
    run = subprocess.run([sys.executable, str(REPO / "tools/gen_config_docs.py"), "--check"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr


def test_config_docs_list_the_keys_the_hydraulics_docstring_missed():
    text = (REPO / "docs" / "CONFIG.md").read_text()
    for key in ("valve.laps", "valve.input_range", "valve.dynamics", "relief", "leakage", "friction",
                "end_stop", "initial_pressures"):
        assert f"| `hydraulics.actuators.<name>.{key}` |" in text, key
    assert "| `hydraulics.supply.leakage` |" in text
    import hydro_sim.hydraulics
    assert "docs/CONFIG.md" in hydro_sim.hydraulics.__doc__


# -- (a) a pump's pressure comes from its relief --------------------------------------------------------------
def pump_bench(tmp_path, **supply):
    """hydroid_bench on a power unit, spool and laps at zero: the valve passes no oil."""
    def change(d):
        d["hydraulics"]["supply"] = dict({"type": "pump", "pump_flow": 1.0e-4, "line_volume": 1.0e-3,
                                          "relief_flow_gain": 2.0e-7, "relief_time_constant": 0.002}, **supply)
        d["hydraulics"]["fluid"].update(bulk_modulus_slope=0.0)
    return load_plant(str(robot_yaml(tmp_path, "hydroid_bench", change)))


def test_pump_pressure_defaults_to_its_relief_and_settles_where_pump_and_relief_flows_balance(tmp_path):
    p_c, p_full = 2.0e7, 2.2e7
    bench = pump_bench(tmp_path, cracking_pressure=p_c, full_open_pressure=p_full)
    assert bench.supply_pressure() == pytest.approx(p_c, rel=1e-12)       # starts at the cracking pressure
    for _ in range(500):
        bench.step([0.0])
    # steady state: Q_pump = k_r·y(p)·Δp/(Δp² + p_tr²)^¼ with y = (p − p_c)/(p_full − p_c) (relief valve law)
    p_t, p_tr = 1.0e5, 5.0e4
    balance = lambda p: 2.0e-7 * (p - p_c) / (p_full - p_c) * (p - p_t) / ((p - p_t) ** 2 + p_tr**2) ** 0.25 - 1.0e-4
    assert bench.supply_pressure() == pytest.approx(brentq(balance, p_c + 1.0, p_full), rel=1e-9)
    with pytest.raises(ModelError, match="hydraulics.supply: give pressure or cracking_pressure"):
        pump_bench(tmp_path)
    path = robot_yaml(tmp_path, "hydroid_bench", lambda d: d["hydraulics"]["supply"].pop("pressure"))
    with pytest.raises(ModelError, match=r"hydraulics.supply: missing key 'pressure'"):      # constant: required
        read_description(str(path))


# -- (d) pump leakage --------------------------------------------------------------------------------------
def test_pump_leakage_is_linear_in_pressure_and_sets_the_steady_pressure(tmp_path):
    """Valves closed, relief far above: the line settles where Q_pump = C_leak·(p_s − p_tank)."""
    q, c_leak, p_t = 1.0e-4, 1.0e-11, 1.0e5
    bench = pump_bench(tmp_path, pressure=5.0e6, cracking_pressure=3.0e7, leakage=c_leak)
    line = bench.size - 2                                          # the line's oil content state
    p0 = bench.supply_pressure()
    assert bench.rhs(bench.y)[line] == pytest.approx(q - c_leak * (p0 - p_t), rel=1e-12)
    no_leak = pump_bench(tmp_path, pressure=5.0e6, cracking_pressure=3.0e7)
    assert no_leak.rhs(no_leak.y)[line] == pytest.approx(q, rel=1e-12)
    for _ in range(1000):                                          # 15 time constants V/(β·C_leak) = 67 ms
        bench.step([0.0])
    assert bench.supply_pressure() == pytest.approx(p_t + q / c_leak, rel=1e-6)


# -- (b) any bench actuator name ----------------------------------------------------------------------------
def test_bench_actuator_may_have_any_name(tmp_path):
    original = load_plant("hydroid_bench")
    path = robot_yaml(tmp_path, "hydroid_bench", lambda d: d["hydraulics"].update(
        actuators={"servo_1": d["hydraulics"]["actuators"]["cylinder"]}))
    renamed = load_plant(str(path))
    assert renamed.joint_names == ["servo_1"] and renamed.hyd.names == ["servo_1"]
    for plant in (original, renamed):
        for k in range(200):
            plant.step([3.0 if k > 20 else 0.0])
    assert np.array_equal(original.y, renamed.y)
    desc = raw(path)
    desc["hydraulics"]["actuators"]["second"] = desc["hydraulics"]["actuators"]["servo_1"]
    with pytest.raises(ModelError, match="a bench has exactly one actuator, got 2"):
        ActuatorBench(desc)


# -- (c) initial chamber pressures ---------------------------------------------------------------------------
def test_initial_pressures_of_a_serial_arm_and_their_joint_effort(tmp_path):
    """hdhsm7's D2 (a linkage cylinder) started at given pressures: they are the outputs, and the joint
    effort is the transmission's ratio times (p_A − p_atm)·A_A − (p_B − p_atm)·A_B."""
    p_a, p_b = 1.2e7, 3.0e6
    base = load_plant("hdhsm7")
    path = robot_yaml(tmp_path, "hdhsm7", lambda d: d["hydraulics"]["actuators"]["D2"].update(initial_pressures=[p_a, p_b]))
    plant = load_plant(str(path))
    out, ref = plant.outputs(), base.outputs()
    assert out.p_a[1] == pytest.approx(p_a, rel=1e-12) and out.p_b[1] == pytest.approx(p_b, rel=1e-12)
    others = [0, 2, 3, 4, 5, 6]
    assert np.array_equal(out.p_a[others], ref.p_a[others]) and np.array_equal(out.p_b[others], ref.p_b[others])
    area_a = math.pi * 0.16**2 / 4
    area_b = area_a - math.pi * 0.11**2 / 4
    p_atm = 1.0e5
    arm = plant.robot.actuator("D2").transmission.ratio(0.0)               # dl/dθ of the linkage at q = 0
    assert out.effort[1] == pytest.approx(arm * ((p_a - p_atm) * area_a - (p_b - p_atm) * area_b), rel=1e-9)


def test_initial_pressures_of_the_platform_and_the_bench(tmp_path):
    path = robot_yaml(tmp_path, "platform3", lambda d: d["hydraulics"]["actuators"].update(
        leg2=dict(d["hydraulics"]["actuators"]["leg2"], initial_pressures=[8.0e5, 2.0e5])))
    out = load_plant(str(path)).outputs()
    assert (out.p_a[1], out.p_b[1]) == (pytest.approx(8.0e5, rel=1e-12), pytest.approx(2.0e5, rel=1e-12))
    # the bench: the actuator key and the bench key are the same start; Newton gives the first acceleration
    p_a, p_b = 3.0e6, 1.0e6
    by_actuator = load_plant(str(robot_yaml(tmp_path, "hydroid_bench", lambda d: d["hydraulics"]["actuators"]["cylinder"]
                                            .update(initial_pressures=[p_a, p_b]))))
    by_bench = load_plant(str(robot_yaml(tmp_path, "hydroid_bench", lambda d: d["bench"].update(initial_pressures=[p_a, p_b]))))
    assert np.array_equal(by_actuator.y, by_bench.y)
    x0, m, spring, p_atm = 0.01, 20.0, 1000.0, 1.0e5
    force = (p_a - p_atm) * 0.0025 - (p_b - p_atm) * 0.00125
    assert by_actuator.rhs(by_actuator.y)[1] == pytest.approx((force - spring * x0) / m, rel=1e-9)
    both = robot_yaml(tmp_path, "hydroid_bench", lambda d: (d["bench"].update(initial_pressures=[p_a, p_b]),
                      d["hydraulics"]["actuators"]["cylinder"].update(initial_pressures=[p_a, p_b])))
    with pytest.raises(ModelError, match="give them once"):
        load_plant(str(both))


QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.mark.dds
def test_initial_pressures_are_the_first_published_state(launch, ros, tmp_path):
    node, executor = ros
    states = {}

    def on_state(msg):
        (step, _), values = HYDRAULICS.read(msg)
        states.setdefault(step, HYDRAULICS.rows_by_name(values))

    node.create_subscription(Float64MultiArray, "hydraulics/state", on_state, QOS)
    p_a, p_b = 4.0e6, 2.5e6
    path = robot_yaml(tmp_path, "pbvs_arm5", lambda d: d["hydraulics"]["actuators"]["C3"].update(initial_pressures=[p_a, p_b]))
    plant = launch("hydro_sim", "plant_node", "-p", f"robot:={path}", "-p", "mode:=lockstep")
    assert spin_until(executor, lambda: 0 in states, 30), plant.log()
    assert states[0]["p_a"][2] == pytest.approx(p_a, rel=1e-12)
    assert states[0]["p_b"][2] == pytest.approx(p_b, rel=1e-12)


# -- a node given a bad file ---------------------------------------------------------------------------------
@pytest.mark.dds
def test_plant_node_with_a_typo_exits_2_naming_key_and_suggestion(launch, tmp_path):
    path = robot_yaml(tmp_path, "hdhsm7", lambda d: d["hydraulics"]["actuators"]["D2"].update(aera_a=5.0))
    plant = launch("hydro_sim", "plant_node", "-p", f"robot:={path}")
    assert plant.wait_exit(60) == 2
    log = plant.log()
    assert f"cannot start: {path}: hydraulics.actuators.D2.aera_a: unknown key (did you mean 'area_a'?)" in log
    assert "Traceback" not in log
