"""Issue 22.7, a clean stop: start/Ctrl-C cycles of a four-process closed loop end with no traceback
and no FATAL line in any node's log, whatever the moment of the Ctrl-C (while the nodes import,
configure, or run); ``hydro bag record`` ends at once on Ctrl-C and keeps what had arrived; a typo
in any ``hydro`` command (or hydro-size, hydro-study) ends in one line, never a traceback."""
from __future__ import annotations

import os
import random
import signal
import subprocess
import time

import pytest

from conftest import PREFIX, REPO, spin_until

HYDRO = str(PREFIX / "bin" / "hydro")
BAD = ("Traceback", "FATAL", "Unable to convert")


def _hydro_env(domain_id):
    return dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")


@pytest.mark.dds
@pytest.mark.slow
@pytest.mark.timeout(900)
def test_start_and_ctrl_c_cycles_leave_no_traceback_and_no_fatal(domain_id, tmp_path):
    """10 cycles of ``hydro launch platform3_closed_loop.yaml`` (plant, trajectory, feedforward,
    controller), each stopped with SIGINT to its process group — a terminal's Ctrl-C — at a random
    moment (seeded) from 0.3 s (the nodes still importing) to 12 s (running): the launch exits 0 and
    no node log holds a Traceback, a FATAL line or pybind11's 'Unable to convert'."""
    rng = random.Random(22)
    delays = sorted(rng.uniform(0.3, 12.0) for _ in range(10))
    delays[0] = 0.3                                              # one surely during the imports
    scenario = REPO / "config" / "scenarios" / "platform3_closed_loop.yaml"
    found = []
    for i, delay in enumerate(delays):
        logs = tmp_path / f"cycle{i}"
        with open(tmp_path / f"launch{i}.out", "w") as out:
            proc = subprocess.Popen([HYDRO, "launch", str(scenario), "--duration", "0", "--log-dir", str(logs),
                                     "--quiet"], env=_hydro_env(domain_id), stdout=out, stderr=subprocess.STDOUT,
                                    start_new_session=True)
            time.sleep(delay)
            os.killpg(proc.pid, signal.SIGINT)
            try:
                code = proc.wait(60)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                pytest.fail(f"cycle {i} (Ctrl-C at {delay:.1f} s): hydro launch still running 60 s after Ctrl-C")
        texts = {p.name: p.read_text(errors="replace") for p in sorted(logs.glob("*.log"))}
        texts["hydro launch"] = (tmp_path / f"launch{i}.out").read_text(errors="replace")
        # 130: the Ctrl-C came while hydro itself was still importing (it had started nothing)
        assert code in (0, 130), f"cycle {i} (Ctrl-C at {delay:.1f} s): exit {code}\n{texts['hydro launch']}"
        assert len(texts) == 5 or code == 130, f"cycle {i}: node logs {sorted(texts)}"
        for name, text in texts.items():
            if any(word in text for word in BAD):
                found.append(f"--- cycle {i}, Ctrl-C at {delay:.1f} s, {name}\n{text[-3000:]}")
    assert not found, "\n".join(found)


@pytest.mark.dds
def test_bag_record_stops_at_once_on_ctrl_c_keeping_what_arrived(launch, ros, tmp_path):
    """Beside a realtime plant publishing at 1 kHz (never silent), ``hydro bag record`` ends within
    about the drain budget after Ctrl-C (it drained until the topics were silent for 0.3 s: 10 s
    more with a plant running), and its bag holds joint_states up to the Ctrl-C: the newest recorded
    stamp is within 0.5 s of the newest one this test received before sending it."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import JointState
    node, executor = ros
    newest = []
    node.create_subscription(JointState, "joint_states", lambda m: newest.append(
        m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec), QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    launch("hydro_sim", "plant_node", "-p", "robot:=pbvs_arm5", "-p", "mode:=realtime")
    assert spin_until(executor, lambda: newest, 60), "no joint_states from the plant"
    bag = tmp_path / "bag"
    rec = launch.command(HYDRO, "bag", "record", "-o", bag, "joint_states")
    rec.wait_for_output(lambda text: "matched /joint_states" in text, 60, "the match")
    spin_until(executor, lambda: False, 2.0)
    last_seen = newest[-1]
    t0 = time.monotonic()
    os.killpg(rec.proc.pid, signal.SIGINT)
    code = rec.wait_exit(30)
    took = time.monotonic() - t0
    print(f"bag record: exit {took:.3f} s after Ctrl-C")
    assert code == 0, rec.log()
    assert took < 2.0, f"{took:.2f} s from Ctrl-C to exit (the drain budget is 0.3 s)\n{rec.log()}"   # hang guard
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        stamps = [(m := reader.deserialize(raw, c.msgtype)).header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                  for c, _, raw in reader.messages()]
    assert len(stamps) > 100 and stamps == sorted(stamps), len(stamps)
    assert stamps[-1] > last_seen - 0.5, (stamps[-1], last_seen)


#: (command line, what its one error line says) — typos in every subcommand that get past argparse
TYPOS = [
    (["topic", "pub", "probe", "std_msgs/msg/Float64MultiArra", "{data: [1.0]}", "--once"], "did you mean std_msgs/msg/Float64MultiArray"),
    (["topic", "pub", "probe", "nonsense", "{}", "--once"], "expected pkg/msg/Type"),
    (["topic", "pub", "probe", "nopkg_msgs/msg/X", "{}", "--once"], "no interface package"),
    (["topic", "pub", "probe", "std_msgs/msg/Float64MultiArray", "{dat: [1.0]}", "--once"], "no field 'dat'"),
    (["topic", "pub", "probe", "std_msgs/msg/Float64MultiArray", "{data: [1.0", "--once"], "not valid YAML"),
    (["param", "set", "/nobody", "x", "{a: [1", "--timeout", "1"], "not valid YAML"),
    (["topic", "pub", "bad topic", "std_msgs/msg/Float64MultiArray", "{}", "--once"], "bad topic"),
    (["topic", "echo", "bad topic", "--once", "--timeout", "1"], "bad topic"),
    (["topic", "hz", "bad topic", "--timeout", "1"], "bad topic"),
    (["topic", "echo", "/nothing_here", "--once", "--timeout", "1"], "not found"),
    (["param", "get", "bad node", "x", "--timeout", "1"], "bad node"),
    (["param", "list", "/bad//node", "--timeout", "1"], "repeated '/'"),
    (["param", "get", "/nobody", "x", "--timeout", "1"], "not found"),
    (["bag", "record", "-o", "{tmp}/b1", "bad topic"], "bad topic"),
    (["bag", "record", "-o", "{tmp}/b2", "-a", "-x", "[unclosed"], "--exclude-regex"),
    (["bag", "record", "-o", "/proc/none/b3", "-a"], "No such file"),
    (["bag", "info", "/nonexistent"], "does not exist"),
    (["bag", "play", "{tmp}"], "does not exist"),
    (["report", "/nonexistent", "--out", "{tmp}/r"], "no such bag"),
    (["launch", "nonexistent.yaml"], "not found"),
    (["launch", "/etc/hostname"], "expected a mapping"),
    (["run", "nopkg", "noexe"], "not found"),
    (["run", "hydro_sim", "noexe"], "no executable 'noexe'"),
    (["experiment", "nonsense"], "unknown experiment"),
    (["calibrate", "nonsense"], "unknown robot"),
    (["calibrate", "platform3", "--controller", "pid"], "k1/k2 belong to"),
    (["calibrate", "platform3", "--sensors", "nonsense"], "no sensor set"),
    (["view", "/nonexistent"], "no such bag"),
    (["hydro-size", "platform3", "T1", "--supply-pressure", "10"], "implausible"),
    (["hydro-size", "platform3", "T1", "--supply-pressure", "250barr"], "cannot read pressure"),
    (["hydro-size", "platform3", "T9", "--supply-pressure", "250bar"], "unknown platform trajectory"),
    (["hydro-size", "platform3", "T1", "--supply-pressure", "250bar", "--out", "/proc/none/x"], "No such file"),
    (["hydro-study", "platform", "--out", "/proc/none/x"], "No such file"),
]


@pytest.mark.dds
@pytest.mark.timeout(600)
def test_a_typo_in_any_command_ends_in_one_line(domain_id, tmp_path):
    """Each typo exits non-zero with one error line naming what is wrong, never a traceback (a
    misspelt message type, an invalid topic or node name, an unwritable --out, …)."""
    bad = []
    for args, says in TYPOS:
        args = [a.replace("{tmp}", str(tmp_path)) for a in args]
        exe = str(PREFIX / "bin" / args[0]) if args[0].startswith("hydro-") else HYDRO
        cmd = [exe, *(args[1:] if args[0].startswith("hydro-") else args)]
        done = subprocess.run(cmd, env=_hydro_env(domain_id), capture_output=True, text=True, timeout=120,
                              cwd=tmp_path)
        text = done.stdout + done.stderr
        last = text.strip().splitlines()[-1] if text.strip() else ""
        if done.returncode == 0 or "Traceback" in text or says not in last:
            bad.append(f"$ {' '.join(args)}  → exit {done.returncode}\n{text[-1500:]}")
    assert not bad, "\n".join(bad)


def test_every_number_option_refuses_an_implausible_value(capsys):
    """Every option of every ``hydro`` subcommand whose type is a quantity (a number with a unit,
    hydro_common.cli_args): -1e12 and 1e12 are refused by argparse with one line saying the unit
    and the range (--timeout -5 waited for ever; --domain-id 999 reached rcl), and the default passes."""
    import argparse
    from hydro_bringup.cli import build_parser

    def walk(parser, path=()):
        yield path, parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield from walk(sub, (*path, name))
    checked, bad = 0, []
    for path, parser in walk(build_parser()):
        for action in parser._actions:
            unit = getattr(action.type, "unit", None)
            if unit is None:
                continue
            checked += 1
            for value in ("-1e12", "1e12", "abc"):
                try:
                    action.type(value)
                    bad.append(f"{' '.join(path)} {action.option_strings[-1]} {value}: accepted")
                except argparse.ArgumentTypeError as exc:
                    if "\n" in str(exc) or (unit not in ("number", "count", "fraction", "times") and value != "abc"
                                            and unit not in str(exc)):
                        bad.append(f"{' '.join(path)} {action.option_strings[-1]} {value}: {exc}")
            if action.default is not None and action.type(str(action.default)) != action.default:
                bad.append(f"{' '.join(path)} {action.option_strings[-1]}: the default {action.default} is refused")
    assert checked >= 20 and not bad, (checked, bad)
    with pytest.raises(SystemExit) as exit_:
        from hydro_bringup.cli import main
        main(["topic", "echo", "x", "--timeout", "-5"])
    assert exit_.value.code == 2
    assert "argument --timeout: -5 s is implausible: give a number in (0, 3600] s" in capsys.readouterr().err


def test_a_supply_pressure_is_read_with_its_unit_and_refused_when_implausible():
    from hydro_studies.sizing import parse_pressure
    assert parse_pressure("250bar") == pytest.approx(2.5e7) and parse_pressure("2.5e7") == pytest.approx(2.5e7)
    assert parse_pressure("3000psi") == pytest.approx(3000 * 6894.757)
    for text, says in (("10", "10 Pa (a number without a unit is Pa)"), ("0.5bar", "0.5 bar"),
                       ("2000bar", "2000 bar"), ("250 barr", "cannot read"), ("1.2.3bar", "cannot read")):
        with pytest.raises(ValueError, match=r"implausible|cannot read") as exc:
            parse_pressure(text)
        assert says in str(exc.value), str(exc.value)


@pytest.mark.dds
def test_health_logs_each_kind_at_its_own_level_without_dying(ros):
    """rclpy's logger refuses a second severity from one call site (ValueError: 'Logger severity
    cannot be changed between calls'): a controller died in its input watchdog after a supervisor
    trip, both conditions logged through one line of Health.condition. Conditions and counts at
    error, warning and info, in turn and again, all log."""
    from hydro_common.health import Health
    node, _ = ros
    health = Health(node)
    for _ in range(2):
        for i, level in enumerate(("error", "warning", "info", "error")):
            health.condition(f"condition {i}", f"reason {i}", level)
            health.count(f"kind {i}", f"reason {i}", level, always=True)
        for i in range(4):
            health.condition(f"condition {i}", None)
    assert all(health.totals[f"condition {i}"] == 2 and health.totals[f"kind {i}"] == 2 for i in range(4))
