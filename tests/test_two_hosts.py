"""Issue 13.10 — two hosts: the plant on one "computer", the controller side on another, as two
network namespaces joined by a veth pair that this test makes (root; addresses only inside those
namespaces). Fast DDS may carry data over shared memory between processes of one kernel and
bypass the link (across these namespaces it chose UDP even by default), so every process here runs
with FASTDDS_BUILTIN_TRANSPORTS=UDPv4, and the test shows that the traffic really crosses the link (its byte counters, a tbf rate limit that slows the
lockstep loop down, and a link cut that stops the commands).

* lockstep: the four-process closed loop (plant in one namespace; trajectory, feedforward,
  controller and the recorder in the other) gives the in-process log sample by sample, with the link
  free and with it rate-limited by tbf;
* realtime: taking the link down for 200 ms trips the plant's watchdog (valves to neutral) and the
  loop resumes when it comes back.

Skipped with the reason where namespaces cannot be made (not root, no iproute2, no netns support).
"""
import itertools
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import NodeProcess, node_executable
from hydro_control.calibration import calibrate
from hydro_control.experiments import thesis_table45 as X

pytestmark = [pytest.mark.netns, pytest.mark.dds, pytest.mark.slow, pytest.mark.timeout(900)]
NODES = Path(__file__).parent / "nodes"
_ids = itertools.count()


def _ip(*args):
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


class TwoHosts:
    """Namespaces ``plant`` and ``controller`` joined by veth ``<tag>p`` ↔ ``<tag>c`` on 10.77.<k>.0/24,
    each with loopback up and a multicast route (DDS discovery) over the veth."""

    def __init__(self):
        n = next(_ids)
        tag = f"hv{os.getpid() % 100000}{n}"
        self.ns = {"plant": f"hydro-{tag}-plant", "controller": f"hydro-{tag}-ctrl"}
        self.dev = {"plant": f"{tag}p", "controller": f"{tag}c"}
        k = (os.getpid() + 7 * n) % 250 + 1
        self.addr = {"plant": f"10.77.{k}.1", "controller": f"10.77.{k}.2"}
        self.made = []
        p, c = self.ns["plant"], self.ns["controller"]
        steps = [("netns", "add", p), ("netns", "add", c),
                 ("link", "add", self.dev["plant"], "netns", p, "type", "veth", "peer", "name",
                  self.dev["controller"], "netns", c)]
        for host in ("plant", "controller"):
            ns, dev = self.ns[host], self.dev[host]
            steps += [("-n", ns, "link", "set", "lo", "up"), ("-n", ns, "addr", "add", f"{self.addr[host]}/24", "dev", dev),
                      ("-n", ns, "link", "set", dev, "up"), ("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)]
        for step in steps:
            run = _ip(*step)
            if step[:2] == ("netns", "add") and run.returncode == 0:
                self.made.append(step[2])
            if run.returncode != 0:
                self.close()
                raise RuntimeError(f"`ip {' '.join(step)}` failed: {run.stderr.strip()}")

    def prefix(self, host) -> list[str]:
        return ["ip", "netns", "exec", self.ns[host]]

    def set_link(self, up: bool) -> None:
        run = _ip("-n", self.ns["plant"], "link", "set", self.dev["plant"], "up" if up else "down")
        assert run.returncode == 0, run.stderr

    def limit(self, rate: str) -> None:
        """A token-bucket rate limit on both ends of the link (tc tbf; netem does not work here)."""
        for host in ("plant", "controller"):
            run = subprocess.run([*self.prefix(host), "tc", "qdisc", "add", "dev", self.dev[host], "root", "tbf",
                                  "rate", rate, "burst", "16kb", "latency", "500ms"],
                                 capture_output=True, text=True, timeout=30)
            assert run.returncode == 0, run.stderr

    def counters(self, host) -> dict:
        """The veth's byte and packet counters on ``host``'s side (rx: into that host)."""
        run = _ip("-n", self.ns[host], "-s", "-j", "link", "show", self.dev[host])
        assert run.returncode == 0, run.stderr
        stats = json.loads(run.stdout)[0]["stats64"]
        return {"rx_bytes": stats["rx"]["bytes"], "tx_bytes": stats["tx"]["bytes"],
                "rx_packets": stats["rx"]["packets"], "tx_packets": stats["tx"]["packets"]}

    def close(self) -> None:
        for ns in self.made:
            pids = _ip("netns", "pids", ns).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), 9)
                except (ProcessLookupError, ValueError):
                    pass
            _ip("netns", "del", ns)                       # deletes the veth with it
        self.made = []


@pytest.fixture
def hosts():
    if shutil.which("ip") is None:
        pytest.skip("two hosts: iproute2's `ip` is not installed")
    if os.geteuid() != 0:
        pytest.skip("two hosts: making network namespaces needs root")
    try:
        pair = TwoHosts()
    except RuntimeError as exc:
        pytest.skip(f"two hosts: cannot make network namespaces here ({exc})")
    yield pair
    pair.close()


def udp_env():
    env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS="UDPv4", PYTHONUNBUFFERED="1", ROS_DOMAIN_ID="7")
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def lockstep_rate(log: str) -> float:
    found = re.search(r"lockstep rate: .* = ([0-9.]+) steps/s", log)
    assert found, log[-3000:]
    return float(found.group(1))


def test_lockstep_across_two_hosts_gives_the_single_host_log(hosts, tmp_path):
    model = X.make_plant("platform3")
    cal = calibrate(model)
    duration, strategy = 0.3, "computed_force"
    _, reference = X.run_one(strategy, "T1", 10, duration, "platform3", None, cal, model)
    steps = len(reference["t"])
    rates = {}
    for label, rate in (("free", None), ("tbf", "1mbit")):
        if rate:
            hosts.limit(rate)
        out = tmp_path / label
        out.mkdir()
        before = {h: hosts.counters(h) for h in ("plant", "controller")}
        run = NodeProcess([*hosts.prefix("controller"), sys.executable, NODES / "two_host_run.py",
                           "--plant-prefix", shlex.join(hosts.prefix("plant")), "--out", out,
                           "--strategy", strategy, "--duration", duration], udp_env(), tmp_path / f"{label}.log")
        code = run.wait_exit(600)
        plant_log = (out / "logs" / "plant.log").read_text() if (out / "logs" / "plant.log").is_file() else ""
        assert code == 0, run.log()[-4000:] + plant_log[-2000:]
        after = {h: hosts.counters(h) for h in ("plant", "controller")}
        log = dict(np.load(out / "log.npz"))
        assert log.keys() == reference.keys()
        for key in reference:
            assert np.array_equal(log[key], reference[key]), (label, key, np.abs(log[key] - reference[key]).max())
        # the traffic crossed the link: every step's state went plant → controller side and every
        # command back (≥ 200 and ≥ 50 bytes per step; observed ≈ 1 900 and 610 B per step)
        sent = after["plant"]["tx_bytes"] - before["plant"]["tx_bytes"]
        got = after["plant"]["rx_bytes"] - before["plant"]["rx_bytes"]
        assert sent > 200 * steps and got > 50 * steps, (sent, got, steps)
        rates[label] = lockstep_rate(plant_log)
        print(f"{label}: {rates[label]:.0f} steps/s, plant sent {sent / steps:.0f} B/step, received {got / steps:.0f} B/step")
    # the rate limit is on the path the data takes: the loop slows down under it
    assert rates["tbf"] < 0.7 * rates["free"], rates


def test_realtime_link_cut_trips_the_watchdog_and_the_loop_resumes(hosts, tmp_path):
    env = udp_env()
    plant = NodeProcess([*hosts.prefix("plant"), node_executable("hydro_sim", "plant_node"), "--ros-args",
                         "-p", "robot:=hdhsm7", "-p", "mode:=realtime", "-p", "watchdog:=0.05"], env,
                        tmp_path / "plant.log")
    record = tmp_path / "monitor.json"
    monitor = NodeProcess([*hosts.prefix("plant"), sys.executable, NODES / "link_monitor.py", record], env,
                          tmp_path / "monitor.log")
    commander = NodeProcess([*hosts.prefix("controller"), node_executable("hydro_bringup", "valve_signal_node"),
                             "--ros-args", "-p", "signal:=sine", "-p", "amplitude:=[1.0]", "-p", "offset:=[2.0]",
                             "-p", "frequency:=0.5"], env, tmp_path / "commander.log")
    procs = (plant, monitor, commander)
    try:
        # wait for the monitor's states (its reader was once matched only after the cut, in CI:
        # no state in the window before it) and for the loop: commands arriving on the plant's
        # side at ≥ 500 packets/s
        monitor.wait_for_output(lambda text: "states arriving" in text, 60, "the plant's states at the monitor",
                                extra=lambda: plant.log())
        end = time.monotonic() + 60
        while True:
            a = hosts.counters("plant")["rx_packets"]
            time.sleep(1.0)
            if hosts.counters("plant")["rx_packets"] - a > 500:
                break
            assert time.monotonic() < end, plant.log() + commander.log()
            assert all(p.proc.poll() is None for p in procs), plant.log() + commander.log() + monitor.log()
        time.sleep(1.0)
        t_down = time.monotonic()
        hosts.set_link(False)
        down = hosts.counters("plant")
        time.sleep(0.5)
        during = hosts.counters("plant")
        hosts.set_link(True)
        t_up = time.monotonic()
        time.sleep(4.0)
    finally:
        monitor.stop(10)
        commander.stop()
        plant.stop()
    data = json.loads(record.read_text())
    arrivals = np.array(data["commands"])
    states = np.array(data["states"])            # (monotonic, step, max |spool|)

    def count(a, b):
        return int(np.sum((arrivals >= a) & (arrivals < b)))

    def spool(a, b):
        inside = (states[:, 0] >= a) & (states[:, 0] < b)
        assert inside.sum() > 0.5 * 1000 * (b - a), (                           # the plant kept publishing
            f"{inside.sum()} states in [{a - t_down:.3f}, {b - t_down:.3f}] s from the cut; the monitor's "
            f"{len(states)} states span [{states[0, 0] - t_down:.3f}, {states[-1, 0] - t_down:.3f}] s")
        return states[inside, 2]

    assert count(t_down - 1.0, t_down) > 500                     # the loop ran at rate before the cut
    # the cut really cuts: nothing entered the plant's side while the link was down, and the monitor
    # saw no command once it had caught up with what had arrived before (its callbacks may lag a
    # loaded machine by tens of ms: one command arrived 10 ms after the cut in a CI run)
    assert during["rx_packets"] == down["rx_packets"], (down, during)
    assert count(t_down + 0.25, t_up) == 0       # (the monitor's callbacks lagged a CI run by > 0.1 s)
    assert count(t_up + 1.0, t_up + 2.0) > 500                   # and it runs at rate again afterwards
    assert spool(t_down - 0.5, t_down).min() > 0.05              # open before (2 V ± 1 V of 10 V)
    assert spool(t_down + 0.1, t_up).max() < 0.01                # neutral during the cut (the watchdog)
    # open again after it, and staying open: the first reopened state within 2.5 s of the link's
    # return (on a loaded CI machine it came only > 1 s after it, by the monitor's clock), then 1 s open
    closed = states[(states[:, 0] > t_down) & (states[:, 2] < 0.01), 0]
    reopened = states[(states[:, 0] > t_up) & (states[:, 2] > 0.05), 0]
    assert len(reopened) and reopened[0] - t_up < 2.5, (
        f"valves not open again within 2.5 s of the link's return (states until {states[-1, 0] - t_up:.3f} s)")
    assert spool(reopened[0] + 0.1, reopened[0] + 1.1).min() > 0.05
    print(f"commands before/during/after the cut: {count(t_down - 1.0, t_down)}/{count(t_down + 0.01, t_up)}/"
          f"{count(t_up + 1.0, t_up + 2.0)} per s; valves neutral {1e3 * (closed[0] - t_down):.0f} ms after the "
          f"cut, open again {1e3 * (reopened[0] - t_up):.0f} ms after the link came back")
    log = plant.log()
    assert "steps with neutral valves (watchdog): the newest valve command is" in log and "Traceback" not in log
