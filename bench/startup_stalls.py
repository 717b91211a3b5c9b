#!/usr/bin/env python3
"""Start-up stalls of the four-process lockstep loop (issue 20; ``make stalls``, not part of make
bench or make test): the nodes of a scenario (default ``platform3_closed_loop``: plant, trajectory,
feedforward, controller) are started N times (default 50), each time in a ROS_DOMAIN_ID of its own,
in a random order with a random delay (0 … ``--max-delay`` s) before each node, optionally beside
one busy CPU burner per core (``--burn``). The plant runs ``--steps`` steps (its ``max_steps``) and
logs its achieved rate with the CLOCK_MONOTONIC time of its last step; the time to that step is
counted from the start of the last node (all four processes exist). A start that has not reached it
within ``--bound`` wall seconds is a STALL (the plant's ``lockstep_timeout`` is set well above the
bound, so a stall is not hidden by a step with neutral valves). Nothing subscribes to the loop
itself (an observer's reader would cost the plant a delivery per step); ``/diagnostics`` (1 Hz, every
node: the plant's step, the step host's counts) is watched for the report of a stall.

Prints one line per start and a table (starts, stalls, failures, median / p95 / max time), and for
each stall or failure the order, the delays, the last /diagnostics of every node and the last lines of
every node's log; the logs stay in a temporary folder whose path is printed. Every process started
here (the nodes' process groups and the burners) is killed at the end, also on an error, Ctrl-C or
SIGTERM. Exit code 1 if a start stalled or failed.

    .venv/bin/python bench/startup_stalls.py [--starts 50] [--burn] [--steps 200] [--bound 30]
        [--max-delay 1.0] [--seed S] [--domains 101-150] [--scenario platform3_closed_loop]
        [--set NODE.PARAM=VALUE ...]   (e.g. --set controller.decimation=10)

``--domains`` (default 101–150): the ROS_DOMAIN_IDs used in turn, apart from the 1–100 that the
tests and hydro's private domains use, so a test suite running meanwhile on the machine is never
in the same domain.
"""
from __future__ import annotations

import argparse
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from hydro_bringup.launcher import Process, load_scenario, node_command, terminate_cleanly

RATE_LINE = re.compile(r"lockstep rate: .*monotonic ([\d.]+) … ([\d.]+)\)")


def parse_domains(text: str) -> range:
    try:
        lo, hi = (int(v) for v in text.split("-"))
    except ValueError:
        lo = hi = -1
    if not 0 <= lo <= hi <= 232:
        raise SystemExit(f"--domains {text!r}: expected LO-HI with 0 <= LO <= HI <= 232")
    return range(lo, hi + 1)


def parse_sets(items: list[str], names: list[str], parser) -> dict[str, dict]:
    """--set NODE.PARAM=VALUE options as {node: {param: value}} (VALUE read as YAML)."""
    out: dict[str, dict] = {}
    for item in items:
        key, eq, value = item.partition("=")
        node, dot, param = key.partition(".")
        if not eq or not dot or not param:
            parser.error(f"--set {item!r}: expected NODE.PARAM=VALUE")
        if node not in names:
            parser.error(f"--set {item!r}: no node {node!r} in the scenario (nodes: {', '.join(names)})")
        out.setdefault(node, {})[param] = yaml.safe_load(value)
    return out


def start_burners() -> list[subprocess.Popen]:
    """One busy Python process per core, each in its own session (killed by process group)."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True)
            for _ in range(os.cpu_count() or 1)]


def kill_groups(procs: list[subprocess.Popen], sig=signal.SIGKILL) -> None:
    for proc in procs:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
    for proc in procs:
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def stop_nodes(procs: list[Process]) -> None:
    """SIGINT to every node's process group at once, SIGKILL to what is left after 5 s."""
    kill_groups([p.proc for p in procs], signal.SIGINT)
    for p in procs:
        p.stop()                     # already exited: joins the log pump, closes the log


class Watch:
    """The newest /diagnostics values of every node of one domain (1 Hz: no load on the loop)."""

    def __init__(self, domain: int):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("hydro_stall_watch", context=self.context, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.values: dict[str, dict[str, str]] = {}
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50)

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            self.values[status.name] = {kv.key: kv.value for kv in status.values}

    def spin(self, seconds: float) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def one_start(index: int, scenario: dict, domain: int, work: Path, rng: random.Random, args) -> dict:
    """Start the scenario's nodes in a random order with random delays; wait for the plant's last
    step (``args.steps``) up to ``args.bound`` s after the last node started."""
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    nodes = [dict(n) for n in scenario["nodes"]]
    for node in nodes:
        params = {**(node.get("parameters") or {}), **args.set.get(node["name"], {})}
        if node["executable"] == "plant_node":
            params.update(max_steps=args.steps, lockstep_timeout=max(60.0, 2 * args.bound))
        node["parameters"] = params
    plant = next(n for n in nodes if n["executable"] == "plant_node")
    order = rng.sample(nodes, len(nodes))
    delays = [rng.uniform(0.0, args.max_delay) for _ in order]
    result = {"index": index, "domain": domain, "work": work, "time": None, "status": "stall",
              "order": [f"{n['name']} +{d:.2f}s" for n, d in zip(order, delays)]}
    watch = Watch(domain)
    procs: dict[str, Process] = {}
    try:
        for node, delay in zip(order, delays):
            end = time.monotonic() + delay
            while time.monotonic() < end:
                watch.spin(min(0.05, max(0.0, end - time.monotonic())))
            params_file = work / f"{node['name']}.params.yaml"
            params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": node["parameters"]}}))
            procs[node["name"]] = Process(node["name"], node_command(node, scenario.get("namespace"), params_file),
                                          env, work / f"{node['name']}.log", echo=False)
        started = time.monotonic()
        plant_proc = procs[plant["name"]]
        deadline = started + args.bound
        while time.monotonic() < deadline:
            watch.spin(0.05)
            match = next((m for line in list(plant_proc.lines) if (m := RATE_LINE.search(line))), None)
            if match:
                result.update(time=float(match.group(2)) - started, status="ok")
                break
            dead = [name for name, p in procs.items() if p.proc.poll() is not None]
            if dead and not (dead == [plant["name"]] and plant_proc.proc.returncode == 0):
                result["status"] = "failed"
                result["dead"] = {name: procs[name].proc.returncode for name in dead}
                break
        if result["status"] != "ok":
            for _ in range(30):                  # one more /diagnostics of every node for the report
                watch.spin(0.05)
            result["diagnostics"] = dict(watch.values)
    finally:
        stop_nodes(list(procs.values()))
        watch.close()
    result["logs"] = {name: p.lines[-12:] for name, p in procs.items()}
    result["neutral"] = any("stepping with neutral valves" in line for line in procs[plant["name"]].lines)
    return result


def report_problem(r: dict) -> None:
    print(f"\n=== start {r['index']}: {r['status'].upper()} (ROS_DOMAIN_ID {r['domain']}, logs {r['work']})")
    print(f"    order: {', '.join(r['order'])}")
    if r.get("dead"):
        print(f"    exited: {r['dead']}")
    for name, values in sorted(r.get("diagnostics", {}).items()):
        print(f"    /diagnostics {name}: " + ", ".join(f"{k}={v}" for k, v in values.items()))
    for name, lines in r["logs"].items():
        print(f"    --- {name} (last {len(lines)} lines)")
        for line in lines:
            print(f"      {line}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--starts", type=int, default=50, help="number of starts (default 50)")
    parser.add_argument("--steps", type=int, default=200, help="plant steps a start must reach (default 200)")
    parser.add_argument("--bound", type=float, default=30.0,
                        help="wall s after the last node started: later is a stall (default 30)")
    parser.add_argument("--max-delay", type=float, default=1.0, help="random delay before each node, 0 … this s")
    parser.add_argument("--burn", action="store_true", help="one busy CPU burner per core beside the loop")
    parser.add_argument("--seed", type=int, default=None, help="seed of the orders and delays (default: random)")
    parser.add_argument("--domains", default="101-150", help="ROS_DOMAIN_IDs used in turn, LO-HI (default 101-150)")
    parser.add_argument("--scenario", default="platform3_closed_loop", help="a lockstep scenario (name or path)")
    parser.add_argument("--logs", default=None, help="folder for the nodes' logs (default: a new temporary one)")
    parser.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        help="a node parameter over the scenario's (VALUE as YAML), e.g. controller.decimation=10")
    args = parser.parse_args(argv)
    if args.starts < 1 or args.steps < 20 or args.bound <= 0 or args.max_delay < 0:
        parser.error("--starts ≥ 1, --steps ≥ 20, --bound > 0 and --max-delay ≥ 0 needed")
    domains = parse_domains(args.domains)
    scenario = load_scenario(args.scenario)
    args.set = parse_sets(args.set, [n["name"] for n in scenario["nodes"]], parser)
    if not any(n["executable"] == "plant_node" for n in scenario["nodes"]):
        parser.error(f"scenario {args.scenario}: no plant_node")
    seed = args.seed if args.seed is not None else random.SystemRandom().randrange(1 << 30)
    rng = random.Random(seed)
    logs = Path(args.logs) if args.logs else Path(tempfile.mkdtemp(prefix="hydro-stalls-"))
    logs.mkdir(parents=True, exist_ok=True)
    print(f"{args.starts} starts of {scenario['name']} ({', '.join(n['name'] for n in scenario['nodes'])}), "
          f"random order, delays 0–{args.max_delay:g} s, {args.steps} steps within {args.bound:g} s, "
          f"{'beside ' + str(os.cpu_count()) + ' CPU burners' if args.burn else 'no CPU burner'}; "
          + "".join(f"{node}: {params}; " for node, params in args.set.items()) +
          f"seed {seed}; logs in {logs}", flush=True)
    terminate_cleanly()
    burners = start_burners() if args.burn else []
    results = []
    try:
        for i in range(args.starts):
            r = one_start(i, scenario, domains[i % len(domains)], logs / f"start-{i:03d}", rng, args)
            results.append(r)
            shown = f"{r['time']:6.2f} s" if r["time"] is not None else r["status"].upper()
            print(f"start {i:3d} (domain {r['domain']}): {shown}   order {', '.join(r['order'])}"
                  + ("   [stepped with neutral valves]" if r["neutral"] else ""), flush=True)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
    finally:
        kill_groups(burners)
    times = np.array([r["time"] for r in results if r["time"] is not None])
    stalls = [r for r in results if r["status"] == "stall"]
    failed = [r for r in results if r["status"] == "failed"]
    for r in stalls + failed:
        report_problem(r)
    print(f"\n| starts | stalls | failed | median s | p95 s | max s |  (time from the last node's start to "
          f"step {args.steps}; {'burn' if args.burn else 'no burn'})")
    print("|---|---|---|---|---|---|")
    stat = (lambda f: f"{f(times):.2f}") if times.size else (lambda f: "—")
    print(f"| {len(results)} | {len(stalls)} | {len(failed)} | {stat(np.median)} | "
          f"{stat(lambda x: np.percentile(x, 95))} | {stat(np.max)} |")
    print(f"logs: {logs}")
    return 1 if stalls or failed or len(results) < args.starts else 0


if __name__ == "__main__":
    sys.exit(main())
