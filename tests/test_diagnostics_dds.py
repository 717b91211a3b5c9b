"""Issue 22.6: /diagnostics tells the truth — WARN while a watchdog or a stale-input rule holds the
valves at neutral (with the counts), WARN while a lockstep plant waits for its command — and
`hydro launch` names the signal that ended a node."""
import os
import signal
import subprocess
import sys
import uuid

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from conftest import PREFIX, spin_until

pytestmark = [pytest.mark.dds, pytest.mark.timeout(300)]
HYDRO = str(PREFIX / "bin" / "hydro")


class Statuses:
    """Every /diagnostics status of this test's domain, by node name."""

    def __init__(self, node):
        self.by_name: dict[str, list[DiagnosticStatus]] = {}
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on, 100)

    def _on(self, msg):
        for status in msg.status:
            self.by_name.setdefault(status.name, []).append(status)

    def find(self, name, predicate):
        """The first status of node ``name`` that satisfies predicate(status, values), or None."""
        for status in self.by_name.get(name, []):
            if predicate(status, {kv.key: kv.value for kv in status.values}):
                return status
        return None


WARN, OK = DiagnosticStatus.WARN, DiagnosticStatus.OK


def test_a_realtime_plant_without_commander_reports_its_watchdog_at_warn(launch, ros):
    """No controller: the watchdog holds the valves neutral every step — WARN, the steps counted,
    one log line (not one a second)."""
    node, executor = ros
    seen = Statuses(node)
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime")
    key = "steps with neutral valves (watchdog)"
    warned = lambda: seen.find("/plant", lambda s, v: s.level == WARN and int(v.get(key, 0)) > 100)  # noqa: E731
    assert spin_until(executor, warned, 60), (seen.by_name.get("/plant", [])[-1:], plant.log())
    assert spin_until(executor, lambda: seen.find("/plant", lambda s, v: int(v.get("step", 0)) > 3000), 60)
    statuses = seen.by_name["/plant"]
    since = statuses.index(warned())
    assert all(s.level == WARN for s in statuses[since:]), [s.level for s in statuses]     # every second after
    counts = [int({kv.key: kv.value for kv in s.values}[key]) for s in statuses[since:]]
    assert counts == sorted(counts) and counts[-1] > counts[0], counts
    assert plant.log().count("no valve command yet: valves to neutral") == 1, plant.log()


def test_a_lockstep_plant_says_it_waits_for_its_first_command(launch, ros):
    node, executor = ros
    seen = Statuses(node)
    plant = launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5")
    waiting = lambda: seen.find("/plant", lambda s, v: s.level == WARN and "waiting for valve_command of step 0"  # noqa: E731
                                in s.message)
    assert spin_until(executor, waiting, 60), (seen.by_name.get("/plant", [])[-1:], plant.log())
    plant.wait_for_output(lambda text: "waiting for valve_command of step 0: none for 2 s (is the controller running?)"
                          in text, 10, "the waiting line")


def test_a_controller_with_stale_inputs_reports_warn_with_the_count(launch, ros):
    """Realtime, no reference source: every state is answered with neutral valves (stale) — the
    controller is WARN with the stale count; once a trajectory node runs it goes back to OK."""
    node, executor = ros
    seen = Statuses(node)
    procs = [launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime"),
             launch("hydro_control", "controller_node", "-p", "robot:=pbvs_arm5", "-p", "controller:=backstepping",
                    "-p", "mode:=realtime")]
    stale = lambda: seen.find("/controller", lambda s, v: s.level == WARN and int(v.get("stale", 0)) > 100)  # noqa: E731
    assert spin_until(executor, stale, 90), (seen.by_name.get("/controller", [])[-1:], procs[1].log())
    before = len(seen.by_name["/controller"])
    procs.append(launch("hydro_control", "trajectory_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime"))
    ok = lambda: any(s.level == OK for s in seen.by_name["/controller"][before:])  # noqa: E731
    assert spin_until(executor, ok, 90), ([(s.level, s.message) for s in seen.by_name["/controller"][before:]],
                                          procs[1].log()[-2000:])


def test_launch_names_the_signal_that_ended_a_node(tmp_path):
    name = f"plant_{uuid.uuid4().hex[:8]}"
    scenario = tmp_path / "killed.yaml"
    scenario.write_text(yaml.safe_dump({"name": "killed", "nodes": [
        {"name": name, "package": "hydro_sim", "executable": "plant_node",
         "parameters": {"robot": "pbvs_arm5", "mode": "realtime"}}]}))
    launcher = subprocess.Popen([HYDRO, "launch", str(scenario), "--log-dir", str(tmp_path / "logs"), "--quiet"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        log = tmp_path / "logs" / f"{name}.log"
        for _ in range(1200):                     # its "active" line (the hang guard: 120 s)
            if log.exists() and "]: active" in log.read_text():
                break
            subprocess.run(["sleep", "0.1"])
        pid = int(subprocess.run(["pgrep", "-f", f"__node:={name}"], capture_output=True, text=True,
                                 timeout=30).stdout.split()[0])
        os.kill(pid, signal.SIGKILL)
        out, err = launcher.communicate(timeout=60)
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, signal.SIGINT)
            launcher.wait(30)
    assert f"required node {name} killed by SIGKILL" in err, out + err
    assert launcher.returncode == 1 and "Traceback" not in err, (launcher.returncode, err)


def test_exit_reason_names_codes_and_signals():
    from hydro_bringup.launcher import exit_reason
    assert exit_reason(0) == "exited with code 0" and exit_reason(2) == "exited with code 2"
    assert exit_reason(-9) == "killed by SIGKILL" and exit_reason(-15) == "killed by SIGTERM"
    assert exit_reason(-11) == "killed by SIGSEGV" and exit_reason(-200) == "killed by signal 200"


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
