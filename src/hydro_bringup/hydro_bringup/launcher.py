"""``hydro launch SCENARIO.yaml`` — start a scenario's nodes as separate processes (what
``ros2 launch`` does), with parameters, remappings, namespace and a private ROS_DOMAIN_ID; keep
and prefix their logs; stop them all on Ctrl-C, at ``--duration`` (simulation time from the
plant's clock in lockstep, wall time in realtime) or when a required node dies; never leave
orphans. With ``--record`` the plants start paused and are resumed once every node is up and the
recorder has matched all their topics (so the bag starts at step 0 on every topic)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import yaml

from hydro_common.paths import config_directory
from hydro_common.schema import Number, Schema, field, validate

from .run import find_executable
from .transitions import bring_up, is_managed


class ScenarioError(ValueError):
    pass


class ScenarioNode(Schema):
    """A node process of a scenario."""
    name: str = field(desc="node name (remaps __node), also its log file's name")
    package: str = field(desc="package of the executable")
    executable: str = field(desc="the executable (lib/<package>/<executable>)")
    parameters: dict[str, Any] = field({}, desc="ROS parameters (each node validates its own at start)")
    remappings: dict[str, str] = field({}, desc="topic remappings, from: to")
    namespace: str = field(None, default_doc="the scenario's", desc="ROS namespace")
    required: bool = field(True, desc="its exit stops the scenario (a non-zero exit code is the launch's)")
    arguments: list[Any] = field([], desc="command-line arguments before --ros-args")


class Scenario(Schema):
    """A scenario (config/scenarios/<name>.yaml): the processes ``hydro launch`` starts."""
    name: str = field(None, default_doc="file name", desc="scenario name")
    description: str = field(None, default_doc="name", desc="one line (the generated launch file's docstring)")
    duration: Number = field(0.0, ge=0, unit="s", desc="stop at this simulation time (a lockstep plant's "
                                                       "clock, else wall time); 0: at Ctrl-C or when a required node exits")
    namespace: str = field(None, default_doc="none", desc="ROS namespace of every node")
    domain_id: int = field(None, ge=0, le=232, default_doc="private", desc="ROS_DOMAIN_ID (default: one private to the launch)")
    nodes: list[ScenarioNode] = field(min_length=1, desc="the node processes, started in this order")
    record_exclude: list[str] = field([], desc="topic regexes `hydro launch --record` leaves out (e.g. camera images)")


def load_scenario(path) -> dict:
    """The scenario of a YAML path (or a name in config/scenarios), validated against
    :class:`Scenario` (ScenarioError names the file and key); ``name`` and ``path`` filled in."""
    path = Path(path)
    if not path.is_file():
        candidate = config_directory("hydro_bringup") / "scenarios" / f"{path.stem}.yaml"
        if not candidate.is_file():
            raise ScenarioError(f"scenario {path} not found")
        path = candidate
    try:
        desc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from None
    validate(Scenario, desc, str(path), error=ScenarioError)
    desc.setdefault("name", path.stem)
    desc["path"] = str(path)
    return desc


def node_command(node: dict, namespace: str | None, params_file: Path | None) -> list[str]:
    exe = find_executable(node["package"], node["executable"])
    cmd = [str(exe), *[str(a) for a in node.get("arguments", [])], "--ros-args", "-r", f"__node:={node['name']}"]
    ns = node.get("namespace", namespace)
    if ns:
        cmd += ["-r", f"__ns:={ns}"]
    for src, dst in (node.get("remappings") or {}).items():
        cmd += ["-r", f"{src}:={dst}"]
    if params_file is not None:
        cmd += ["--params-file", str(params_file)]
    return cmd


def exit_reason(code: int) -> str:
    """How a process ended, from its return code: ``exited with code 1``, or for a negative code (the
    signal that ended it, as subprocess reports) ``killed by SIGKILL`` (an OOM killer, a kill -9)."""
    if code >= 0:
        return f"exited with code {code}"
    try:
        name = signal.Signals(-code).name
    except ValueError:
        name = f"signal {-code}"
    return f"killed by {name}"


def terminate_cleanly() -> None:
    """SIGTERM (``timeout``, a CI runner) raises SystemExit in the main thread, so the ``finally``
    blocks that stop the node processes run: they are in their own sessions and would otherwise be
    left running. A no-op outside the main thread."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))


class Process:
    def __init__(self, name, cmd, env, log_path, echo):
        self.name = name
        self.log_path = log_path
        self._log = open(log_path, "wb")
        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        self.lines = []
        self._thread = threading.Thread(target=self._pump, args=(echo,), daemon=True)
        self._thread.start()

    def _pump(self, echo):
        for raw in iter(self.proc.stdout.readline, b""):
            self._log.write(raw)
            self._log.flush()
            line = raw.decode(errors="replace").rstrip()
            self.lines.append(line)
            del self.lines[:-200]
            if echo:
                sys.stdout.write(f"[{self.name}] {line}\n")
                sys.stdout.flush()

    def stop(self, timeout=5.0):
        if self.proc.poll() is None:
            try:
                # SIGTERM, not SIGINT: a node still importing (pinocchio, scipy: seconds) ends without a
                # KeyboardInterrupt traceback; once rclpy is up its handler stops it as Ctrl-C does
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
            except ProcessLookupError:
                pass
        self._thread.join(2.0)
        self._log.close()
        return self.proc.returncode


def _wait_for_recorder(recorder, timeout=15.0, settle=1.0, cancelled=lambda: False):
    """Block until the recorder has subscribed to and matched every topic it sees, with no new
    topic for ``settle`` s — so the topics of the nodes up so far are recorded from their first
    message. False at ``timeout`` (or when ``cancelled()``: Ctrl-C meanwhile)."""
    end = time.monotonic() + timeout
    last_change, last_state = time.monotonic(), None
    while time.monotonic() < end and not cancelled():
        lines = list(recorder.lines)
        recording = {l.split()[1] for l in lines if l.startswith("recording ")}
        matched = {l.split()[1] for l in lines if l.startswith("matched ")}
        state = (len(recording), len(matched))
        if state != last_state:
            last_state, last_change = state, time.monotonic()
        if recording and recording <= matched and time.monotonic() - last_change > settle:
            time.sleep(0.2)          # the writers' side of the match
            return True
        time.sleep(0.05)
    return False


def _is_plant(node: dict) -> bool:
    return node.get("package") == "hydro_sim" and node.get("executable") == "plant_node"


def _node_path(node: dict, namespace: str | None) -> tuple[str, str]:
    """(name, namespace) of a scenario node as the ROS graph lists it."""
    ns = node.get("namespace", namespace) or ""
    return node["name"], "/" + ns.strip("/")


def _fqn(node: dict, namespace: str | None) -> str:
    name, ns = _node_path(node, namespace)
    return f"{ns.rstrip('/')}/{name}"


def _wait_for_nodes(watcher, nodes, namespace, procs, timeout=60.0, cancelled=lambda: False) -> list[str]:
    """Block until every scenario node is in the graph with an endpoint of its own (a publisher or a
    subscription besides /rosout and /parameter_events: it has got through its constructor), or
    its process has exited, or ``cancelled()``; returns the nodes still missing then."""
    import rclpy  # deferred: ROS only to run (Scenario loads without)
    builtin = {"/rosout", "/parameter_events"}
    missing = {_node_path(n, namespace) for n in nodes}
    end = time.monotonic() + timeout
    while missing and time.monotonic() < end and not cancelled():
        rclpy.spin_once(watcher, timeout_sec=0.05)
        present = set(watcher.get_node_names_and_namespaces())
        for name, ns in list(missing):
            if (name, ns) not in present:
                continue
            try:
                topics = {t for t, _ in watcher.get_publisher_names_and_types_by_node(name, ns)}
                topics |= {t for t, _ in watcher.get_subscriber_names_and_types_by_node(name, ns)}
            except Exception:        # rclpy.NodeNameNonExistentError: left the graph meanwhile
                continue
            if topics - builtin:
                missing.discard((name, ns))
        if any(p.proc.poll() is not None for p in procs):
            break                    # the main loop reports the dead node
    return sorted(f"{ns.rstrip('/')}/{name}" for name, ns in missing)


def _resume(watcher, fqn: str, timeout: float = 30.0) -> str | None:
    """Set ``paused`` false on a plant node; None, or why it failed."""
    import rclpy  # deferred: ROS only to run (Scenario loads without)
    from rclpy.parameter import Parameter  # deferred: ROS only to run (Scenario loads without)
    from rclpy.parameter_client import AsyncParameterClient  # deferred: ROS only to run (Scenario loads without)
    client = AsyncParameterClient(watcher, fqn)       # (its service clients go with the watcher)
    if not client.wait_for_services(timeout_sec=timeout):
        return f"{fqn}: no parameter service within {timeout:g} s"
    future = client.set_parameters([Parameter("paused", value=False)])
    end = time.monotonic() + timeout
    while not future.done() and time.monotonic() < end:
        rclpy.spin_once(watcher, timeout_sec=0.05)
    if not future.done():
        return f"{fqn}: no answer to 'set paused false' within {timeout:g} s"
    result = future.result().results[0]
    return None if result.successful else f"{fqn}: paused false refused: {result.reason}"


def private_domain_ids() -> range:
    """The ROS_DOMAIN_IDs a private domain is drawn from: HYDRO_DOMAIN_IDS=LO-HI when set (the tests
    give each pytest-xdist worker its own, so runs of two workers never share a domain), else 1–100."""
    text = os.environ.get("HYDRO_DOMAIN_IDS", "1-100")
    try:
        lo, hi = (int(v) for v in text.split("-"))
    except ValueError:
        lo = hi = -1
    if not 0 <= lo <= hi <= 232:
        raise ValueError(f"HYDRO_DOMAIN_IDS={text!r}: expected LO-HI with 0 <= LO <= HI <= 232")
    return range(lo, hi + 1)


def _private_domain():
    ids = private_domain_ids()
    return ids[(os.getpid() * 7) % len(ids)]


def launch(scenario: dict, duration: float | None = None, record: str | None = None, domain_id=None,
           log_dir=None, echo=True, progress=None) -> int:
    """Run a scenario; returns 0 on a normal stop, the exit code of a required node that died."""
    import rclpy  # deferred: ROS only to run (Scenario loads without)
    from rclpy.node import Node  # deferred: ROS only to run (Scenario loads without)
    from rosgraph_msgs.msg import Clock  # deferred: ROS only to run (Scenario loads without)

    name = scenario["name"]
    duration = float(duration if duration is not None else scenario.get("duration", 0.0) or 0.0)
    domain = int(domain_id if domain_id is not None else scenario.get("domain_id", _private_domain()))
    namespace = scenario.get("namespace")
    logs = Path(log_dir or Path("results") / "logs" / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}")
    logs.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    progress = sys.stderr.isatty() if progress is None else progress
    print(f"[hydro] scenario {name}: {len(scenario['nodes'])} nodes, ROS_DOMAIN_ID={domain}, logs in {logs}",
          flush=True)
    procs: list[Process] = []
    lockstep = any(_is_plant(n) and (n.get("parameters") or {}).get("mode", "lockstep") == "lockstep"
                   for n in scenario["nodes"])
    recorder = None
    stop_reason, code = "", 0
    stopping = []
    old_int = signal.signal(signal.SIGINT, lambda *a: stopping.append("Ctrl-C"))
    old_term = signal.signal(signal.SIGTERM, lambda *a: stopping.append("SIGTERM"))
    from rclpy.signals import SignalHandlerOptions  # deferred: ROS only to run (Scenario loads without)
    # rclpy's own handlers would replace the two above and shut the context down under the watcher
    # (a SIGTERM, e.g. from `timeout`, ended in an ExternalShutdownException traceback)
    rclpy.init(domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    watcher = Node("hydro_launch", start_parameter_services=False)
    sim_time = [None]

    def on_clock(msg):
        sim_time[0] = msg.clock.sec + msg.clock.nanosec * 1e-9

    clock_topic = f"{namespace.rstrip('/')}/clock" if namespace else "clock"
    watcher.create_subscription(Clock, clock_topic, on_clock, 10)
    try:
        if record:
            cmd = [sys.executable, "-m", "hydro_bringup.cli", "bag", "record", "-o", str(record), "-a",
                   *[arg for x in scenario.get("record_exclude", []) for arg in ("-x", x)]]
            recorder = Process("record", cmd, env, logs / "record.log", echo)
        # a recorded run: the plants start paused and go on once every node is up and the recorder
        # has matched all their topics, so the bag holds every topic from step 0 (a node that is
        # discovered late would otherwise lose its first messages: its first second, once, in CI)
        gated, managed = [], []
        for node in scenario["nodes"]:
            params = dict(node.get("parameters") or {})
            if is_managed(node):                        # configured and activated below, through its lifecycle
                params["autostart"] = False
                managed.append(node)
            if recorder is not None and _is_plant(node) and "paused" not in params:
                params["paused"] = True
                gated.append(node)
            params_file = None
            if params:
                params_file = logs / f"{node['name']}.params.yaml"
                params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
            cmd = node_command(node, namespace, params_file)
            procs.append(Process(node["name"], cmd, env, logs / f"{node['name']}.log", echo))
            if recorder is not None and node is scenario["nodes"][0] and not gated:
                _wait_for_recorder(recorder)
        if managed:
            by_name = {n["name"]: p for n, p in zip(scenario["nodes"], procs)}
            error = bring_up(watcher, [(_fqn(n, namespace), _is_plant(n), lambda p=by_name[n["name"]]: p.proc.poll() is None)
                                       for n in managed], cancelled=lambda: bool(stopping))
            if error and not stopping:
                name = next(n["name"] for n in managed if error.startswith(_fqn(n, namespace)))
                end = time.monotonic() + 2.0            # its reason, logged before it answered, read by the pump
                while not any("failed" in line for line in by_name[name].lines) and time.monotonic() < end:
                    time.sleep(0.05)
                print(f"\n[hydro] {error}; its last log lines:", file=sys.stderr)
                for line in by_name[name].lines[-15:]:
                    print(f"  [{name}] {line}", file=sys.stderr)
                stopping.append(error)
                code = 2
        if gated and not stopping:
            cancelled = lambda: bool(stopping)          # noqa: E731  (Ctrl-C while starting)
            missing = _wait_for_nodes(watcher, scenario["nodes"], namespace, procs, cancelled=cancelled)
            if missing and not stopping:
                print(f"[hydro] warning: not up within 60 s: {', '.join(missing)}", file=sys.stderr)
            if not _wait_for_recorder(recorder, cancelled=cancelled) and not stopping:
                print("[hydro] warning: the recorder had not matched every topic within 15 s", file=sys.stderr)
            for node in gated:
                name, ns = _node_path(node, namespace)
                if stopping or any(p.proc.poll() is not None for p in procs):
                    break                # the main loop reports the dead node or the signal
                error = _resume(watcher, f"{ns.rstrip('/')}/{name}")
                if error:
                    print(f"[hydro] {error}", file=sys.stderr)
                    stopping.append(f"could not resume the plant ({error})")
                    code = 1
        start = time.monotonic()
        while True:
            rclpy.spin_once(watcher, timeout_sec=0.05)
            if stopping:
                stop_reason = stopping[0]
                break
            # a lockstep run's duration is simulation time only: until the first clock message it is
            # 0 (not wall time, which, in a slow start, once ended a 1 s run before its first step)
            elapsed = sim_time[0] if sim_time[0] is not None else (0.0 if lockstep else time.monotonic() - start)
            if progress:
                total = f" / {duration:.3f}" if duration else ""
                clock = "sim" if sim_time[0] is not None or lockstep else "wall"
                sys.stderr.write(f"\r[hydro] {clock} time {elapsed:.3f}{total} s ")
                sys.stderr.flush()
            if duration and elapsed >= duration:
                stop_reason = f"duration {duration:g} s reached"
                break
            dead = [(n, p) for n, p in zip(scenario["nodes"], procs) if p.proc.poll() is not None]
            if dead:
                node, proc = dead[0]
                if node.get("required", True):
                    rc = proc.proc.returncode
                    stop_reason = f"required node {node['name']} {exit_reason(rc)}"
                    if rc != 0:
                        code = rc if rc > 0 else 1
                        print(f"\n[hydro] {stop_reason}; its last log lines:", file=sys.stderr)
                        for line in proc.lines[-15:]:
                            print(f"  [{node['name']}] {line}", file=sys.stderr)
                    break
    finally:
        if progress:
            sys.stderr.write("\n")
        for proc in reversed(procs):
            proc.stop()
        if recorder is not None:
            recorder.stop(timeout=15.0)
        watcher.destroy_node()
        rclpy.try_shutdown()
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)
    print(f"[hydro] stopped: {stop_reason or 'done'}; logs in {logs}" + (f"; bag {record}" if record else ""),
          flush=True)
    return code
