#!/usr/bin/env python3
"""Soak test (issue 13, ``make soak``; not part of ``make test``): the realtime plant (pbvs_arm5,
1 kHz) under a commander (the valve signal node: a 0.5 Hz, 6 V sine on every valve) while this
process floods ``valve_command`` at ≈ 10 kHz with a mix of valid commands (stamped with the plant's
current step, random volts within the input range) and invalid ones (NaN, wrong size, a stamp from
the future); the commander is killed (SIGKILL) and restarted twice. Checked throughout: no
non-finite value in ``joint_states`` / ``hydraulics/state``, no joint outside its limits, the plant's
resident memory growth (RSS after 10 s → end) < 5 MB (the realtime plant takes its commands itself,
once per step, from a reader no executor serves — hydro_common.node.PolledSubscription — so a flood
cannot queue up in it), the plant publishing at rate in every phase
and the commander's commands back at rate after each restart. Prints the figures; exit 1 if a check
fails.

    .venv/bin/python bench/soak.py [--seconds 60]
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PREFIX = Path(sys.prefix)


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (/proc/<pid>/stat fields 14–15)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def start(name, args, env, logdir):
    exe = PREFIX / "lib" / name[0] / name[1]
    log = open(Path(logdir) / f"{name[1]}-{time.monotonic_ns()}.log", "w")
    return subprocess.Popen([str(exe), "--ros-args", *args], env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True), log


def stop(proc, sig=signal.SIGINT):
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def flood(rate_hz: float) -> int:
    """The flooder (its own process, ``soak.py --flood``): valid commands stamped with the plant's
    newest step (7 in 10) and invalid ones (NaN, wrong size, from the future) at ``rate_hz``; prints
    its counts on SIGINT."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from hydro_common.layout import HYDRAULICS
    from hydro_common.node import make_executor

    rclpy.init()
    node = rclpy.create_node("soak_flood", start_parameter_services=False)
    executor = make_executor()
    executor.add_node(node)
    latest = {"step": None, "t": 0.0, "n": 0}

    def on_state(msg):
        (step, t), values = HYDRAULICS.read(msg)
        latest["step"], latest["t"], latest["n"] = step, t, values.shape[1]

    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(Float64MultiArray, "hydraulics/state", on_state, qos)
    pub = node.create_publisher(Float64MultiArray, "valve_command", qos)
    rng = np.random.default_rng(13)
    kinds = ["valid"] * 7 + ["nan", "size", "future"]
    sent = {k: 0 for k in set(kinds)}
    stop_flag = []
    signal.signal(signal.SIGINT, lambda *a: stop_flag.append(1))
    signal.signal(signal.SIGTERM, lambda *a: stop_flag.append(1))
    next_send = time.monotonic()
    try:
        while not stop_flag:
            now = time.monotonic()
            if latest["step"] is not None and now >= next_send:
                for _ in range(10):                                  # bursts of 10 every 10/rate s
                    kind = kinds[int(rng.integers(len(kinds)))]
                    n = latest["n"] + (1 if kind == "size" else 0)
                    msg = Float64MultiArray()
                    msg.layout.dim = [MultiArrayDimension(label="actuator", size=n, stride=n)]
                    msg.layout.data_offset = 2
                    volts = rng.uniform(-10.0, 10.0, n)
                    if kind == "nan":
                        volts[0] = float("nan")
                    t = latest["t"] + (1e6 if kind == "future" else 0.0)
                    msg.data = [float(latest["step"]), float(t)] + [float(v) for v in volts]
                    pub.publish(msg)
                    sent[kind] += 1
                next_send += 10.0 / rate_hz
                if next_send < now - 0.1:                            # fell behind: do not burst forever
                    next_send = now
            executor.spin_once(timeout_sec=max(0.0, min(next_send - time.monotonic(), 0.01)))
    finally:
        print("sent " + " ".join(f"{k}={v}" for k, v in sorted(sent.items())), flush=True)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--rate", type=float, default=10000.0, help="flood rate, messages/s")
    parser.add_argument("--flood", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.flood:
        return flood(args.rate)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from hydro_common.node import make_executor
    from hydro_sim.model import load_model

    model = load_model("pbvs_arm5")
    lo, hi = model.robot.model.lowerPositionLimit, model.robot.model.upperPositionLimit
    domain = 1 + (os.getpid() * 23) % 100
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("soak", context=context, start_parameter_services=False)
    executor = make_executor(context)
    executor.add_node(node)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    stats = dict(states=0, non_finite=0, outside=0, worst_outside=0.0)
    js_times = []
    diag = {}                     # node name → [(monotonic, {key: value})]

    def on_js(msg):
        js_times.append(time.monotonic())
        stats["states"] += 1
        q = np.asarray(msg.position, dtype=float)
        values = np.concatenate([q, np.asarray(msg.velocity, float), np.asarray(msg.effort, float)])
        if not np.all(np.isfinite(values)):
            stats["non_finite"] += 1
        out = np.maximum(lo - q, 0) + np.maximum(q - hi, 0)
        if np.any(out > 1e-9):
            stats["outside"] += 1
            stats["worst_outside"] = max(stats["worst_outside"], float(out.max()))

    def on_diag(msg):
        for status in msg.status:
            diag.setdefault(status.name.rsplit("/", 1)[-1], []).append(
                (time.monotonic(), {kv.key: kv.value for kv in status.values}))

    node.create_subscription(JointState, "joint_states", on_js, qos)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)

    rss_trace = []               # (s since start, plant RSS MB) every 5 s

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if plant.poll() is None and (not rss_trace or time.monotonic() - t_start - rss_trace[-1][0] >= 5.0):
                rss_trace.append((time.monotonic() - t_start, rss_mb(plant.pid)))

    failures = []
    with tempfile.TemporaryDirectory(prefix="soak_") as logdir:
        plant, plant_log = start(("hydro_sim", "plant_node"), ["-p", "robot:=pbvs_arm5", "-p", "mode:=realtime"],
                                 env, logdir)
        commander_args = ["-p", "signal:=sine", "-p", "amplitude:=[6.0]", "-p", "frequency:=0.5"]
        commander, _ = start(("hydro_bringup", "valve_signal_node"), commander_args, env, logdir)
        flood_log = open(Path(logdir) / "flood.log", "w")
        flooder = subprocess.Popen([sys.executable, __file__, "--flood", "--rate", str(args.rate)], env=env,
                                   stdout=flood_log, stderr=subprocess.STDOUT, start_new_session=True)
        t_start = time.monotonic()
        phases, rss0 = [], None
        try:
            spin_for(10.0)
            rss0 = rss_mb(plant.pid)
            cpu0 = {"plant": cpu_seconds(plant.pid), "flooder": cpu_seconds(flooder.pid), "t": time.monotonic()}
            phase_start = t_start
            third = args.seconds / 3
            spin_for(max(0.0, third - 10.0))
            for _ in range(2):
                phases.append((phase_start, time.monotonic()))
                stop(commander, signal.SIGKILL)
                spin_for(1.0)
                commander, _ = start(("hydro_bringup", "valve_signal_node"), commander_args, env, logdir)
                phase_start = time.monotonic()
                spin_for(third)
            phases.append((phase_start, time.monotonic()))
            rss1 = rss_mb(plant.pid)
            span = time.monotonic() - cpu0["t"]
            cpu = {k: (cpu_seconds(proc.pid) - cpu0[k]) / span for k, proc in (("plant", plant), ("flooder", flooder))}
        finally:
            stop(flooder)
            stop(commander)
            stop(plant)
            plant_log.close()
            flood_log.close()
            plant_text = Path(plant_log.name).read_text()
            flood_text = Path(flood_log.name).read_text()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)

    js = np.array(js_times)

    def rate(times, a, b):
        return float(np.sum((times >= a) & (times < b)) / max(b - a, 1e-9))

    def counter_rate(name, key, a, b):
        """Rate of a /diagnostics counter of node ``name`` over [a, b] (its 1 Hz samples)."""
        samples = [(t, float(v[key])) for t, v in diag.get(name, []) if a <= t <= b and key in v]
        if len(samples) < 2:
            return float("nan")
        (t0, c0), (t1, c1) = samples[0], samples[-1]
        return (c1 - c0) / (t1 - t0)

    rows = []
    for i, (a, b) in enumerate(phases):
        a_settle = a + (3.0 if i == 0 else 2.0)              # start-up / restart and discovery excluded
        rows.append((i, rate(js, a_settle, b), counter_rate("valve_signal", "valve_command published", a_settle, b),
                     counter_rate("plant", "valve_command rejected, valves to neutral", a_settle, b)))
    last = diag.get("plant", [(0, {})])[-1][1]
    sent = dict(kv.split("=") for kv in flood_text.split("sent ", 1)[-1].split()) if "sent " in flood_text else {}
    total = sum(int(v) for v in sent.values())
    print(f"\n## Soak: pbvs_arm5 realtime plant (1 kHz), valve-signal commander killed and restarted twice, "
          f"flood at {args.rate:.0f}/s asked, {args.seconds:g} s, {os.cpu_count()} cores\n")
    print(f"flood sent {total} commands ({total / args.seconds:.0f}/s): {sent}; the plant rejected "
          f"{last.get('valve_command rejected, valves to neutral', '?')} and superseded "
          f"{last.get('valve_command superseded', '?')} unread (its /diagnostics)")
    print(f"plant: overruns {last.get('overruns', '?')}, skipped steps {last.get('skipped steps', '?')}, "
          f"sim-vs-wall drift {last.get('sim-vs-wall drift ms', '?')} ms at the end")
    print(f"CPU (share of one core, from 10 s to the end): plant {100 * cpu['plant']:.0f} %, flooder "
          f"{100 * cpu['flooder']:.0f} %")
    print(f"joint_states received {stats['states']}; non-finite values {stats['non_finite']}; joints outside "
          f"limits {stats['outside']} (worst {stats['worst_outside']:.2e} rad)")
    print(f"plant RSS after 10 s {rss0:.1f} MB → end {rss1:.1f} MB (growth {rss1 - rss0:+.2f} MB); every 5 s: "
          + ", ".join(f"{m:.1f}" for _, m in rss_trace) + "\n")
    print("| phase | joint_states received Hz | commander's commands Hz | plant rejections Hz |")
    print("|---|---:|---:|---:|")
    for i, js_rate, cmd_rate, rej_rate in rows:
        label = "start" if i == 0 else f"after restart {i}"
        print(f"| {label} | {js_rate:.0f} | {cmd_rate:.0f} | {rej_rate:.0f} |")
    if stats["non_finite"]:
        failures.append("non-finite values published")
    if stats["outside"]:
        failures.append("a joint outside its limits")
    if not rss1 - rss0 < 5.0:
        failures.append(f"RSS grew {rss1 - rss0:.1f} MB")
    # back at rate after each restart: the plant publishing at ≥ 85 % of its rate (the flood takes a
    # core of this 2-core machine) and the restarted commander answering ≥ 85 % of the states the
    # plant publishes in that phase (it answers each state; on a saturated machine its share of the
    # CPU, not the restart, sets how many: 835 of 915 Hz in one run, 979 of 989 before the kills)
    for i, js_rate, cmd_rate, _ in rows:
        if not (js_rate > 850 and cmd_rate > 0.85 * js_rate):
            failures.append(f"phase {i}: joint_states {js_rate:.0f} Hz, commands {cmd_rate:.0f} Hz")
    if "Traceback" in plant_text:
        failures.append("the plant printed a traceback")
    print("\n" + ("all checks passed" if not failures else "FAILED: " + "; ".join(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
