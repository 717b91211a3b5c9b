"""The allowed dependencies between hydro's packages, read from the source (every import statement,
also those inside functions) and from each package.xml:

* packages depend only downwards: common ← dynamics ← sim ← control; vision on common and dynamics;
  studies and bringup on anything;
* every hydro package a module imports is an <exec_depend> of its package.xml;
* rclpy (and the ROS message packages' runtime) only in nodes (``*_node.py``), in hydro_common's node
  runner and in the ROS tools of hydro_bringup — never in an algorithm module;
* hydro_dynamics imports without ROS or plotting (checked by importing all of it in a fresh
  interpreter and looking at sys.modules);
* no import cycle between hydro's modules (every import statement, also inside functions), no file
  in src over MAX_LINES lines, and every import inside a function marked ``# deferred: <why>`` (a
  heavy optional dependency loaded only where it is used) — issue 20.
"""
import ast
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from conftest import REPO

SRC = REPO / "src"
MAX_LINES = 450
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file())
ALLOWED = {
    "hydro_common": set(),
    "hydro_dynamics": {"hydro_common"},
    "hydro_sim": {"hydro_common", "hydro_dynamics"},
    "hydro_control": {"hydro_common", "hydro_dynamics", "hydro_sim"},
    "hydro_vision": {"hydro_common", "hydro_dynamics"},
    "hydro_studies": {"hydro_common", "hydro_dynamics", "hydro_sim", "hydro_control", "hydro_vision"},
    "hydro_bringup": set(PACKAGES) - {"hydro_bringup"},
}
ROS_RUNTIME = {"rclpy", "launch", "launch_ros"}
# modules that are ROS adapters or ROS tools by purpose (besides every *_node.py)
ROS_MODULES = {"hydro_common/node.py", "hydro_common/health.py", "hydro_common/parameters.py", "hydro_common/polling.py",
               "hydro_common/images.py", "hydro_common/lifecycle.py", "hydro_bringup/bag.py", "hydro_bringup/topic.py",
               "hydro_bringup/launcher.py", "hydro_bringup/transitions.py", "hydro_bringup/transport.py", "hydro_bringup/pbvs_transport.py", "hydro_bringup/param.py",
               "hydro_control/follow_joint_trajectory.py", "hydro_control/manager_services.py"}


def modules(package):
    return sorted((SRC / package / package).rglob("*.py"))


def imports(path):
    """Top-level names of every module imported by a file; relative imports resolved to its package."""
    tree = ast.parse(path.read_text(), str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add(path.parent.name if node.level else node.module.split(".")[0])
    return names


def test_every_package_is_in_the_dependency_table():
    assert set(PACKAGES) == set(ALLOWED)


@pytest.mark.parametrize("package", PACKAGES)
def test_packages_depend_only_on_what_they_may_and_declare_it(package):
    declared = {e.text for e in ET.parse(SRC / package / "package.xml").getroot() if e.tag.endswith("depend")}
    for path in modules(package):
        ours = {name for name in imports(path) if name.startswith("hydro_") and name != package}
        rel = path.relative_to(SRC)
        assert ours <= ALLOWED[package], f"{rel} imports {sorted(ours - ALLOWED[package])}"
        assert ours <= declared, f"{rel} imports {sorted(ours - declared)}, not an exec_depend of {package}"


@pytest.mark.parametrize("package", PACKAGES)
def test_no_algorithm_module_imports_rclpy(package):
    for path in modules(package):
        rel = path.relative_to(SRC / package).as_posix()
        if path.name.endswith("_node.py") or f"{package}/{rel.split('/', 1)[-1]}" in ROS_MODULES:
            continue
        assert not imports(path) & ROS_RUNTIME, f"{package}/{rel} imports {sorted(imports(path) & ROS_RUNTIME)}"


# third-party imports → the package.xml key that provides them (rosdep names)
EXTERNAL = {"numpy": "python3-numpy", "yaml": "python3-yaml", "scipy": "python3-scipy",
            "matplotlib": "python3-matplotlib", "pinocchio": "pinocchio", "rclpy": "rclpy",
            "std_msgs": "std_msgs", "sensor_msgs": "sensor_msgs", "rosgraph_msgs": "rosgraph_msgs",
            "trajectory_msgs": "trajectory_msgs", "rcl_interfaces": "rcl_interfaces",
            "control_msgs": "control_msgs", "controller_manager_msgs": "controller_manager_msgs",
            "builtin_interfaces": "builtin_interfaces",
            "ament_index_python": "ament_index_python", "launch": "launch", "launch_ros": "launch_ros",
            "diagnostic_msgs": "diagnostic_msgs", "pydantic": "python3-pydantic",
            "pydantic_core": "python3-pydantic", "cv2": "python3-opencv",
            "yourdfpy": "python3-yourdfpy",   # yourdfpy: tests only (an independent URDF parser)
            "viser": "python3-viser-pip"}


@pytest.mark.parametrize("package", PACKAGES)
def test_third_party_imports_are_declared(package):
    declared = {e.text for e in ET.parse(SRC / package / "package.xml").getroot() if e.tag.endswith("depend")}
    for path in modules(package):
        needed = {EXTERNAL[name] for name in imports(path) if name in EXTERNAL}
        assert needed <= declared, f"{path.relative_to(SRC)} needs {sorted(needed - declared)} in package.xml"


def test_hydro_dynamics_imports_without_ros_or_plotting():
    names = [f"hydro_dynamics.{p.stem}" for p in modules("hydro_dynamics") if p.stem != "__init__"]
    code = ("import sys\n" + "".join(f"import {n}\n" for n in names)
            + "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'matplotlib', 'std_msgs'))\n"
            + "print(','.join(bad))\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "", f"importing hydro_dynamics loads {run.stdout.strip()}"


# -- issue 19: the controllers get the model and the measurements, never the plant ------------------------
#: hydro_control modules that are the rig, not a controller: they drive the machine through commands
#: and measurements (the closed-loop harness, calibration and relay tuning on the machine, the
#: experiments) or are ROS adapters; everything else in hydro_control, and all of hydro_vision, is
#: controller or estimator code
RIG = {"runner.py", "calibration.py", "tuning.py", "trajectories.py"}
SIMULATOR_CALLS = {"step", "outputs", "set_valves", "neutral", "power", "port_flows", "measured_force",
                   "measure", "reset_io"}
SIMULATOR_STATE = {"y", "cmd", "plant", "machine", "contact_force", "contact_impulse"}


def controller_modules():
    out = [p for p in modules("hydro_control") if p.name not in RIG and "experiments" not in p.parts
           and not p.name.endswith("_node.py")]
    return out + [p for p in modules("hydro_vision") if not p.name.endswith("_node.py")]


@pytest.mark.parametrize("path", controller_modules(), ids=lambda p: p.name)
def test_no_controller_code_drives_or_reads_a_simulator(path):
    """No call of a plant's stepping/output methods, no read of its state, no import of a plant
    class or the sensors: a controller sees the model (robot, linkages, actuator records) and the
    measurements only."""
    tree = ast.parse(path.read_text(), str(path))
    # Measurement.from_plant: the ideal rig's shortcut for tests and benches (what a plant reports);
    # the runner and the nodes build measurements from the machine's readings (from_outputs)
    skip = {id(n) for f in ast.walk(tree) if isinstance(f, ast.FunctionDef) and f.name == "from_plant"
            for n in ast.walk(f)}
    called = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        # a simulator method counts where it is called (an Image message's .step field is no call)
        if isinstance(node, ast.Attribute) and (node.attr in SIMULATOR_STATE
                                                or node.attr in SIMULATOR_CALLS and id(node) in called):
            owner = ast.unparse(node.value)
            # the controller's own methods (self.measured_force), the estimator's, Pinocchio's
            if node.attr in SIMULATOR_CALLS and (owner in ("self", "pin") or owner.startswith("self._est")):
                continue
            pytest.fail(f"{path.relative_to(SRC)}:{node.lineno}: {ast.unparse(node)} (a controller touches the plant)")
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("hydro_sim"):
            names = {a.name for a in node.names}
            bad = names & {"load_plant", "SerialPlant", "PlatformPlant", "ActuatorBench", "Machine", "Sensors"}
            assert not bad and node.module not in ("hydro_sim.sensors", "hydro_sim.mismatch"), \
                f"{path.relative_to(SRC)}:{node.lineno} imports {sorted(bad) or node.module}"


class _ModelOnly:
    """A nominal plant as a controller may see it: its model (robot or platform, hydraulics records,
    transmissions) — any read of its simulation state or call of its stepping is an error."""
    FORBIDDEN = SIMULATOR_STATE | SIMULATOR_CALLS | {"t", "reset", "rhs"}

    def __init__(self, plant):
        object.__setattr__(self, "_plant", plant)

    def __getattr__(self, name):
        if name in self.FORBIDDEN:
            raise AssertionError(f"a controller read the plant's '{name}'")
        return getattr(self._plant, name)


@pytest.mark.parametrize("name, robot, gains", [
    ("velocity", "platform3", {"k1": 50.0}),
    ("computed_force", "platform3", {"k1": 50.0, "k2": 1e-3}),
    ("computed_force+mccpm", "platform3", {"k1": 50.0, "k2": 1e-3}),
    ("adaptive_computed_force", "platform3", {"k1": 50.0, "k2": 1e-3}),
    ("pid_position", "hydroid_bench", None),
    ("backstepping", "hdhsm7", None),
])
def test_every_controller_runs_on_the_model_and_the_measurements_alone(name, robot, gains):
    """Each controller, built on a model that refuses every access to simulation state, closes the
    loop on a machine (with the typical mismatch where it applies) through its measurements."""
    import numpy as np
    from hydro_control.registry import load_gains, make_controller
    from hydro_control.runner import run_closed_loop
    from hydro_control.trajectories import make_reference
    from hydro_sim.mismatch import machine_description
    from hydro_sim.plant import load_plant
    from hydro_sim.sensors import Machine

    model = load_plant(robot)
    merged = load_gains(name, robot=robot)
    merged.update(gains or {})
    controller = make_controller(name, _ModelOnly(model), merged, model.dt)
    mismatch = "friction=x2,valve_flow_gain=-15%"
    machine = Machine(load_plant(machine_description(robot, mismatch)), "rig")
    ff = None
    if controller.needs_feedforward:
        from hydro_dynamics.feedforward import load_feedforward
        ff = load_feedforward(robot).compute
    log = run_closed_loop(machine, controller, make_reference(model, "hold"), 20, ff, model=model)
    assert np.all(np.isfinite(log["volts"]))


# -- issue 20: no import cycles, imports at module level, no file over MAX_LINES ---------------------------
def module_files(src=None) -> dict:
    """Dotted module name → file, for every module of every package in src (a package's
    ``__init__.py`` is the package's own name)."""
    src = src or SRC
    out = {}
    for pkg in sorted(p for p in src.iterdir() if (p / "package.xml").is_file()):
        for path in sorted((pkg / pkg.name).rglob("*.py")):
            parts = list(path.relative_to(pkg).with_suffix("").parts)
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def import_edges(name: str, path, known) -> dict:
    """The hydro modules one module imports → the line of the first such import: every import
    statement (also inside functions and under ``if``), relative imports resolved, ``from pkg import
    name`` counted as the submodule ``pkg.name`` when that is a module, else as ``pkg``."""
    tree = ast.parse(path.read_text(), str(path))
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        for target in targets:
            parts = target.split(".")
            while parts and ".".join(parts) not in known:       # a name inside a module: that module
                parts.pop()
            target = ".".join(parts)
            if target and target != name:
                out.setdefault(target, node.lineno)
    return out


def import_graph(src=None) -> tuple[dict, dict]:
    files = module_files(src)
    return {name: import_edges(name, path, files) for name, path in files.items()}, files


def import_cycles(graph: dict) -> list[list[str]]:
    """One cycle (a path that returns to its start) per strongly connected component of more than
    one module (Tarjan, iterative)."""
    index, low, on_stack, stack, components = {}, {}, set(), [], []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(graph[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(graph[w])))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = set()
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.add(w)
                        if w == v:
                            break
                    if len(component) > 1:
                        components.append(component)
    cycles = []
    for component in components:
        start = min(component)
        previous, queue = {start: None}, [start]            # shortest way back to start inside the component
        for v in queue:
            for w in sorted(graph[v]):
                if w == start:
                    path = [v]
                    while previous[path[-1]] is not None:
                        path.append(previous[path[-1]])
                    cycles.append(path[::-1] + [start])
                    break
                if w in component and w not in previous:
                    previous[w] = v
                    queue.append(w)
            else:
                continue
            break
    return cycles


def test_no_import_cycle_between_hydros_modules():
    """An import cycle hidden by an import inside a function is still a cycle: the module graph of
    src counts every import statement; a cycle fails with its modules and the import lines."""
    graph, files = import_graph()
    bad = []
    for cycle in import_cycles(graph):
        bad.append(" → ".join(f"{a} ({files[a].relative_to(SRC)}:{graph[a][b]})" for a, b in zip(cycle, cycle[1:]))
                   + f" → {cycle[-1]}")
    assert not bad, "import cycles:\n" + "\n".join(bad)


def test_no_file_in_src_is_over_the_line_limit():
    long = {p.relative_to(SRC).as_posix(): n for p in sorted(SRC.rglob("*.py"))
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"over {MAX_LINES} lines (split along a seam): {long}"


#: the node adapters on the step host (issue 20): what is left in them is the node's own business
ADAPTERS = ["hydro_control/hydro_control/controller_node.py", "hydro_control/hydro_control/trajectory_node.py",
            "hydro_control/hydro_control/feedforward_node.py", "hydro_vision/hydro_vision/pbvs_node.py",
            "hydro_sim/hydro_sim/camera_node.py"]


def code_lines(path) -> int:
    """The lines of a file without its docstrings (module, class and function)."""
    tree = ast.parse(path.read_text(), str(path))
    docs = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef)) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            docs |= set(range(body[0].lineno, body[0].end_lineno + 1))
    return len(path.read_text().splitlines()) - len(docs)


@pytest.mark.parametrize("adapter", ADAPTERS, ids=lambda a: a.rsplit("/", 1)[-1])
def test_a_node_adapter_is_at_most_80_lines_without_docstrings(adapter):
    """The step protocol lives in hydro_common.steps and the algorithms in their modules: a node adapter
    declares its parameters, inputs and outputs (≤ 80 lines, docstrings not counted)."""
    n = code_lines(SRC / adapter)
    assert n <= 80, f"{adapter}: {n} lines without docstrings (move the logic to the step host or an algorithm module)"


def inner_imports(path):
    """(line, source text) of every import statement inside a function (def or async def, nested too)."""
    text = path.read_text()
    lines = text.splitlines()
    found = {}
    for fn in ast.walk(ast.parse(text, str(path))):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    found[node.lineno] = "\n".join(lines[node.lineno - 1:node.end_lineno])
    return sorted(found.items())


def test_imports_are_at_module_level_unless_deliberately_deferred():
    """An import inside a function hides a dependency (and it hid the import cycles): only a heavy
    optional dependency loaded where it is used (viser, cv2, matplotlib, rclpy in a CLI command, …)
    may be imported there, marked ``# deferred: <why>`` on the import's line."""
    bad = [f"{path.relative_to(SRC)}:{line}: {code.strip()}"
           for path in sorted(SRC.rglob("*.py"))
           for line, code in inner_imports(path) if "# deferred:" not in code]
    assert not bad, f"{len(bad)} imports inside functions without '# deferred: <why>':\n" + "\n".join(bad)


def test_the_cycle_finder_finds_a_cycle_hidden_in_a_function(tmp_path):
    """The checks above on a small made-up tree: a → b at module level, b → a inside a function
    through ``from . import a``; a → c only inside a function (no cycle)."""
    pkg = tmp_path / "demo_pkg"
    (pkg / "demo_pkg").mkdir(parents=True)
    (pkg / "package.xml").write_text("<package/>")
    (pkg / "demo_pkg" / "__init__.py").write_text("")
    (pkg / "demo_pkg" / "a.py").write_text("from .b import f\n\ndef g():\n    from . import c  # deferred: test\n")
    (pkg / "demo_pkg" / "b.py").write_text("def f():\n    from . import a\n    return a\n")
    (pkg / "demo_pkg" / "c.py").write_text("import os\n")
    graph, files = import_graph(tmp_path)
    assert graph["demo_pkg.a"] == {"demo_pkg.b": 1, "demo_pkg.c": 4}
    assert graph["demo_pkg.b"] == {"demo_pkg.a": 2}
    assert import_cycles(graph) == [["demo_pkg.a", "demo_pkg.b", "demo_pkg.a"]]
    assert [line for line, _ in inner_imports(files["demo_pkg.b"])] == [2]
    assert "# deferred:" in inner_imports(files["demo_pkg.a"])[0][1]
