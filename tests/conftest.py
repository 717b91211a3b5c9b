"""Shared fixtures: a private ROS_DOMAIN_ID per test and node processes that are always cleaned up."""
import itertools
import os
import time
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PREFIX = Path(sys.prefix)
_counter = itertools.count()


def _worker_domains() -> tuple[range, range]:
    """(the ids the domain_id fixture hands out, the ids of the private domains that hydro's own code
    draws: HYDRO_DOMAIN_IDS) of this pytest process: ROS_DOMAIN_ID 1–100 split between the
    pytest-xdist workers (make test runs two), and each worker's share split between the two, so no
    two tests that run at the same time, nor the processes they start, ever share a domain."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    index = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0")[2:])
    size = 100 // workers
    if size < 2:
        raise pytest.UsageError(f"{workers} pytest-xdist workers: at most 50 (each needs two ROS domains)")
    first = 1 + index * size
    return range(first, first + size // 2), range(first + size // 2, first + size)


FIXTURE_DOMAINS, PRIVATE_DOMAINS = _worker_domains()
os.environ["HYDRO_DOMAIN_IDS"] = f"{PRIVATE_DOMAINS[0]}-{PRIVATE_DOMAINS[-1]}"   # inherited by every child


def new_domain_id() -> int:
    """A ROS_DOMAIN_ID of this worker's own, the next one each call (this process's id picks where in
    the range it starts: two pytest runs side by side rarely meet)."""
    return FIXTURE_DOMAINS[(os.getpid() * 13 + next(_counter)) % len(FIXTURE_DOMAINS)]


TIER_MARKERS = ("dds", "slow", "browser", "netns")


@pytest.hookimpl(tryfirst=True)     # before pytest-xdist's, which reads xdist_group (--dist loadgroup)
def pytest_collection_modifyitems(config, items):
    """A test that takes a ROS domain (the launch, ros or domain_id fixture) must be marked dds, or
    make test-fast would start node processes. Under pytest-xdist, the netns tests run on one worker
    (one after the other), and the tests of a module with a module-scoped fixture (an expensive setup
    shared by its tests) on one worker, so that the setup is made once."""
    unmarked = [item.nodeid for item in items
                if "domain_id" in item.fixturenames and item.get_closest_marker("dds") is None]
    if unmarked:
        raise pytest.UsageError("these take a ROS domain but are not marked dds: " + ", ".join(unmarked))
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        if item.get_closest_marker("netns"):
            item.add_marker(pytest.mark.xdist_group("netns"))
        elif any(d.scope == "module" for defs in item._fixtureinfo.name2fixturedefs.values() for d in defs):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


def node_executable(package: str, executable: str) -> Path:
    """Where `ros2 run PACKAGE EXECUTABLE` finds it: <prefix>/lib/<package>/<executable>."""
    path = PREFIX / "lib" / package / executable
    if not path.is_file():
        pytest.fail(f"{path} missing: run `make venv` (ros2_ws/bootstrap.py)")
    return path


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID private to this test (and to this pytest process, for parallel runs)."""
    return new_domain_id()


class NodeProcess:
    """A process in its own session, stdout and stderr to a log file (never a pipe that could fill up
    or block a reader); every wait on it is bounded and fails with its log."""

    def __init__(self, args, env, log_path):
        self.args = [str(a) for a in args]
        self.log_path = log_path
        self._log = open(log_path, "w")
        self.proc = subprocess.Popen(self.args, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return Path(self.log_path).read_text()

    def _fail(self, what, extra=""):
        pytest.fail(f"{Path(self.args[0]).name}: {what}{extra}\n--- log {self.log_path} ---\n{self.log()}",
                    pytrace=False)

    def wait_exit(self, timeout: float, extra: str = "") -> int:
        """The exit code, waiting at most timeout s (then: a failure with the log; the process is
        stopped by the fixture)."""
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self._fail(f"still running after {timeout} s", extra)

    def wait_for_output(self, predicate, timeout: float, what: str, extra=lambda: "") -> str:
        """Poll the log until predicate(text) holds; fail with the log if the process exits first or
        timeout (s) passes. Returns the log text. extra() adds other processes' logs to a failure."""
        end = time.monotonic() + timeout
        while True:
            text = self.log()
            if predicate(text):
                return text
            if self.proc.poll() is not None:
                self._fail(f"exited with code {self.proc.returncode} before {what}", extra())
            if time.monotonic() > end:
                self._fail(f"no {what} within {timeout} s", extra())
            time.sleep(0.05)

    def stop(self, timeout=5.0):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._log.close()
        return self.proc.returncode


@pytest.fixture
def launch(domain_id, tmp_path):
    """launch(package, executable, *ros_args) -> NodeProcess in this test's domain; all stopped at the end."""
    started = []

    def _launch(package, executable, *ros_args):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
        args = [str(node_executable(package, executable))]
        if ros_args:
            args += ["--ros-args", *ros_args]
        node = NodeProcess(args, env, tmp_path / f"{executable}-{len(started)}.log")
        started.append(node)
        return node

    def _script(path, *args):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
        node = NodeProcess([sys.executable, str(path), *args], env, tmp_path / f"{Path(path).stem}-{len(started)}.log")
        started.append(node)
        return node

    def _command(*args):
        """Any command (e.g. the `hydro` CLI) as a NodeProcess in this test's domain."""
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
        node = NodeProcess(list(args), env, tmp_path / f"{Path(str(args[0])).name}-{len(started)}.log")
        started.append(node)
        return node

    _launch.script = _script
    _launch.command = _command
    yield _launch
    for node in started:
        node.stop()


def spin_until(executor, predicate, timeout):
    """Spin an executor until predicate() holds or timeout (s) passes; return predicate()."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and not predicate():
        executor.spin_once(timeout_sec=0.05)
    return predicate()


@pytest.fixture
def ros(domain_id):
    """(node, executor) of this test process, in the test's private domain."""
    import rclpy
    import rclpy.executors
    from rclpy.node import Node

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = Node("hydro_test", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)
