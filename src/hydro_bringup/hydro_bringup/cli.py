"""``hydro`` — run, launch, inspect, record and replay hydro nodes without ros2cli.

  hydro run PKG EXECUTABLE [--ros-args ...]        like ros2 run (hydro run -h: the executables)
  hydro launch SCENARIO.yaml [--duration S] [--record DIR] [--domain-id N]
  hydro param list | dump NODE | get | describe NODE NAME | set NODE NAME VALUE   like ros2 param
  hydro topic list | echo TOPIC [--once] [--field F] [--timeout S] | hz TOPIC | pub TOPIC TYPE VALUES
  hydro bag record -o DIR (-a | TOPICS...) [--storage mcap|sqlite3] | info DIR | play DIR [--rate R] [--loop] [--topics ...] [--clock [HZ]]
  hydro report BAG --out DIR [--signals q,error,p_a,volts] [--csv FILE]
                                                   results table and plots of a recorded run, any signal, CSV
  hydro experiment NAME [--out DIR] [--short] [--transport inprocess|dds] [--only GLOB]
                  [--mismatch SET|key=value,…] [--sensors ideal|rig] [--seed N]
                                                   the seeds' experiments (hydro_control, hydro_studies)
  hydro calibrate ROBOT [--controller C] [--mismatch M] [--sensors S] [--out GAINS.yaml]
                                                   k1/k2 identified on the machine → a gains file
  hydro view [BAG] [--robot R] [--port P]          a web page of the machine and its signals: a bag
                                                   replayed with a time slider, or live from the topics
"""
from __future__ import annotations

import argparse
import inspect
import os
import sys
from pathlib import Path

import numpy as np
import yaml

from hydro_common.cli_args import quantity
from hydro_common.errors import ModelError

# Each command imports its own modules when it runs (``# deferred``), so that ``hydro topic list``
# does not load pinocchio, the plants and viser, nor ``hydro view BAG`` rclpy.


SECONDS = quantity("s", 0, 3600, open_lo=True)        # a wait: more than 0, at most an hour


def positive_float(text: str) -> float:
    """argparse type: a number > 0 (as ros2bag's positive_float)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


class RunHelp(argparse.Action):
    """``hydro run -h``: the help, then every package's executables from the ament index (listed when
    asked, not each time ``hydro`` starts)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from .run import executables_text  # deferred: scans the index
        parser.epilog = executables_text()
        parser.print_help()
        parser.exit()


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Every subcommand's help: each option's default appended (as ArgumentDefaultsHelpFormatter does),
    except where there is none (None, False: a flag) or its help already says it (``%(default)s``);
    units are in the help texts (tests/test_ros2_tools.py checks both)."""

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if (action.option_strings and "%(default)" not in text and default is not argparse.SUPPRESS
                and default is not None and default is not False):
            text += " (default: %(default)s)"
        return text


def build_parser():
    parser = argparse.ArgumentParser(prog="hydro", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    def command(group, name, **kw):
        return group.add_parser(name, formatter_class=HelpFormatter, **kw)

    p = command(sub, "run", help="run a package's executable (like ros2 run)", add_help=False)
    p.add_argument("-h", "--help", action=RunHelp, help="show this help and the packages' executables, then exit")
    p.add_argument("package", help="a package of the ament index (listed below)")
    p.add_argument("executable", help="one of its executables (lib/<package>/<executable>)")
    p.add_argument("args", nargs=argparse.REMAINDER, help="passed on to the executable (e.g. --ros-args -p …)")
    p = command(sub, "launch", help="run a scenario's nodes as processes")
    p.add_argument("scenario", help="config/scenarios YAML")
    p.add_argument("--duration", type=quantity("s", 0, 1e7), help="stop after this much time, s: simulation time from a lockstep "
                   "plant's clock, else wall time (default: the scenario's duration, or until Ctrl-C)")
    p.add_argument("--record", metavar="DIR", help="record all topics into this bag folder (default: no recording)")
    p.add_argument("--domain-id", type=quantity("number", 0, 232, integer=True), metavar="N",
                   help="ROS_DOMAIN_ID, a number 0-232 (default: a private one)")
    p.add_argument("--log-dir", help="where the node logs go (default: results/logs/<scenario>-<time>)")
    p.add_argument("--quiet", action="store_true", help="do not echo node output")
    param = command(sub, "param", help="list, get, set, dump, describe a node's parameters (like ros2 param)"
                    ).add_subparsers(dest="verb", required=True)
    for verb in ("list", "dump", "get", "set", "describe"):
        p = command(param, verb)
        p.add_argument("node", help="node name, e.g. /controller")
        if verb in ("get", "set", "describe"):
            p.add_argument("name", help="parameter name")
        if verb == "set":
            p.add_argument("value", help="YAML, as ros2 param set parses it")
        p.add_argument("--timeout", type=SECONDS, default=5.0, help="wait this long for the node's answer, s")
    topic = command(sub, "topic", help="list, echo, hz, pub").add_subparsers(dest="verb", required=True)
    p = command(topic, "list")
    p.add_argument("-t", "--show-types", action="store_true", help="print each topic's type")
    p.add_argument("--wait", type=SECONDS, default=2.5, help="discovery window, s")
    p = command(topic, "echo")
    p.add_argument("topic")
    p.add_argument("--once", action="store_true", help="print the first message, then exit")
    p.add_argument("--field", help="print only this field (dotted path, e.g. position.0)")
    p.add_argument("--timeout", type=SECONDS, default=10.0,
                   help="wait this long, s, for the topic to appear and, with --once, for its first message "
                        "(counted from the start; none: exit 1 saying so)")
    p = command(topic, "hz")
    p.add_argument("topic")
    p.add_argument("--window", type=quantity("count", 1, 1e7, integer=True), default=1000, help="count of the last messages the rate is computed over")
    p.add_argument("--count", type=quantity("count", 0, integer=True), default=0, help="stop after this number of messages (0: never)")
    p.add_argument("--timeout", type=SECONDS, default=10.0, help="wait this long for the topic to appear, s")
    p = command(topic, "pub")
    p.add_argument("topic")
    p.add_argument("type", help="e.g. std_msgs/msg/Float64MultiArray")
    p.add_argument("values", nargs="?", default="{}", help="YAML, e.g. \"{data: [1.0, 2.0]}\"")
    p.add_argument("--once", action="store_true", help="publish one message, then exit")
    p.add_argument("--times", type=quantity("count", 0, integer=True), default=0, help="publish this number of messages, then exit (0: until Ctrl-C)")
    p.add_argument("-r", "--rate", type=quantity("Hz", 0, 1e5, open_lo=True), default=1.0, help="publishing rate, Hz")
    p.add_argument("--wait-matching", type=quantity("s", 0, 3600), default=2.0, help="wait this long for a subscriber, s")
    bag = command(sub, "bag", help="record, info, play").add_subparsers(dest="verb", required=True)
    p = command(bag, "record")
    p.add_argument("-o", "--output", required=True, help="bag folder to create (must not exist)")
    p.add_argument("-a", "--all", action="store_true", help="record every topic (but /rosout, /parameter_events)")
    p.add_argument("topics", nargs="*", help="topics to record (or -a)")
    p.add_argument("-x", "--exclude-regex", action="append", metavar="REGEX",
                   help="with -a: leave out topics matching this regular expression (repeatable), as ros2 bag record -x")
    p.add_argument("-s", "--storage", choices=["mcap", "sqlite3"], default="mcap", help="storage plugin")
    p = command(bag, "info")
    p.add_argument("bag", help="bag folder")
    p = command(bag, "play")
    p.add_argument("bag", help="bag folder")
    p.add_argument("-r", "--rate", type=quantity("times", 0, 1000, open_lo=True), default=1.0,
                   help="playback speed, a number: times the recorded speed")
    p.add_argument("-l", "--loop", action="store_true", help="start again at the end, until Ctrl-C")
    p.add_argument("--topics", nargs="*", help="play only these topics (default: all)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--clock", type=positive_float, nargs="?", const=40.0, default=None, metavar="HZ",
                       help="publish /clock at HZ, Hz (40 if the option is given without a number), the "
                            "player's time (the bag's receive times at --rate), as ros2 bag play --clock; a bag "
                            "with a recorded /clock (lockstep: simulation time) replays that one instead and "
                            "publishes none of its own (default: no /clock but a recorded one)")
    clock.add_argument("--clock-topics", nargs="+", metavar="TOPIC",
                       help="publish /clock (the message's receive time) before each message of these topics")
    clock.add_argument("--clock-topics-all", action="store_true",
                       help="publish /clock (the message's receive time) before each replayed message")
    p.add_argument("--wait-matching", type=quantity("s", 0, 3600), default=2.0, help="wait this long for subscribers, s")
    p = command(sub, "report", help="results table and plots of a recorded run")
    p.add_argument("bag", help="bag folder")
    p.add_argument("--out", default="results/report", help="output folder")
    p.add_argument("--signals", default=None, help="comma-separated signals to plot into signals.png "
                   "(q, q_d, error, q_true, qd, effort, p_a, p_b, spool, length, velocity, volts; default: none)")
    p.add_argument("--csv", default=None, help="export every signal to this CSV file (default: none)")
    p = command(sub, "experiment", help="the seeds' control experiments (metrics.json, table, plots)")
    p.add_argument("name", nargs="?", help="experiment (omit to list them)")
    p.add_argument("--out", default=None, help="output folder (default: results/<name>)")
    p.add_argument("--short", action="store_true", help="a shortened run (as CI does)")
    p.add_argument("--transport", choices=("inprocess", "dds"), default="inprocess",
                   help="in-process controller classes, or the plant, trajectory, feedforward and "
                        "controller nodes as processes over DDS in lockstep (the same logs)")
    p.add_argument("--only", default=None, help="glob over the run labels, e.g. 'platform3/T1/10/*' (default: all)")
    p.add_argument("--mismatch", default=None,
                   help="how the machine differs from the controllers' model: a config/mismatch set (typical) "
                        "or key=value,… (bulk_modulus=-30%%,friction=x2); default: none")
    p.add_argument("--sensors", default=None,
                   help="the machine's sensor set: ideal (exact; the default) or one of the robot YAML's (rig)")
    p.add_argument("--seed", type=quantity("number", 0, 2**32 - 1, integer=True), default=0, help="the sensors' noise seed, a number")
    p = command(sub, "calibrate", help="identify k1/k2 on the machine (valve sweeps, loaded motions) and "
                "write a gains file for the controller node")
    p.add_argument("robot", help="config/robots name or YAML path (the nominal description)")
    p.add_argument("--controller", default="computed_force",
                   help="velocity, computed_force, velocity+mccpm or computed_force+mccpm (whose gains are written)")
    p.add_argument("--mismatch", default=None,
                   help="the machine: the robot with this mismatch (as hydro experiment; default: none)")
    p.add_argument("--sensors", default=None,
                   help="the machine's sensor set the velocities are measured through (default: ideal)")
    p.add_argument("--out", default=None,
                   help="gains file to write (default: results/calibration/<robot>_<controller>.yaml)")
    p = command(sub, "view", help="web page of the machine in 3D and its signals (a bag, or live)")
    p.add_argument("bag", nargs="?", help="bag folder to replay (omit: live from the running nodes)")
    p.add_argument("--robot", default=None, help="config/robots name (default: found from the joint names)")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (0.0.0.0: every interface)")
    p.add_argument("--port", type=quantity("number", 0, 65535, integer=True), default=8080, help="TCP port number (0: any free one)")
    p.add_argument("--window", type=SECONDS, default=5.0, help="history shown in the charts, s")
    p.add_argument("--rate", type=quantity("Hz", 0, 1000, open_lo=True), default=30.0, help="page updates at most, Hz")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER,
                   help="live: ROS arguments for the view node (remaps, e.g. -r __ns:=/arm1)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _dispatch(args)
    except KeyboardInterrupt:           # Ctrl-C while a command still imports (rclpy, the plants)
        return 130
    except Exception as exc:
        # a typo the command did not check itself (a topic or node name rclpy refuses, an unwritable
        # --out, …): one line, not a traceback; HYDRO_DEBUG=1 shows the traceback
        if os.environ.get("HYDRO_DEBUG") or not isinstance(exc, _user_errors()):
            raise
        lines = [line.strip() for line in str(exc).splitlines() if line.strip() and set(line.strip()) != {"^"}]
        words = " ".join(args.command.split() + [getattr(args, "verb", "") or ""]).strip()
        text = " ".join(lines) or type(exc).__name__
        for key in ("topic", "topics", "node"):          # rcl's reason does not always say which name
            value = getattr(args, key, None)
            if value and not isinstance(exc, (ValueError, OSError, LookupError)) and not any(str(v) in text for v in np.atleast_1d(value)):
                text = f"{key} {value!r}: {text}"
        print(f"hydro {words}: error: {text}", file=sys.stderr)
        return 2


def _user_errors() -> tuple:
    """The exceptions a bad command-line input raises: ValueError, OSError, LookupError, and rclpy's
    name checks and RCLError if the command loaded rclpy (not imported here: ``hydro view BAG`` runs
    without it)."""
    errors = [ValueError, OSError, LookupError]
    exceptions, binding = sys.modules.get("rclpy.exceptions"), sys.modules.get("rclpy.impl.implementation_singleton")
    if exceptions is not None:
        errors.append(exceptions.NameValidationException)
    if binding is not None:
        errors.append(binding.rclpy_implementation.RCLError)
    return tuple(errors)


def _dispatch(args) -> int:
    if args.command == "run":
        from .run import cmd_run  # deferred: per command
        return cmd_run(args)
    if args.command == "launch":
        from .launcher import ScenarioError, launch, load_scenario  # deferred: per command
        try:
            scenario = load_scenario(args.scenario)
            return launch(scenario, args.duration, args.record, args.domain_id, args.log_dir, echo=not args.quiet)
        except (ScenarioError, FileNotFoundError) as exc:
            print(f"hydro launch: error: {exc}", file=sys.stderr)
            return 2
    if args.command == "topic":
        from . import topic  # deferred: per command
        return {"list": topic.cmd_list, "echo": topic.cmd_echo, "hz": topic.cmd_hz, "pub": topic.cmd_pub}[args.verb](args)
    if args.command == "bag":
        from . import bag  # deferred: per command
        return {"record": bag.cmd_record, "info": bag.cmd_info, "play": bag.cmd_play}[args.verb](args)
    if args.command == "report":
        from .report import cmd_report  # deferred: per command
        return cmd_report(args)
    if args.command == "experiment":
        return cmd_experiment(args)
    if args.command == "calibrate":
        return cmd_calibrate(args)
    if args.command == "view":
        return cmd_view(args)
    if args.command == "param":
        from .param import cmd_param  # deferred: per command
        return cmd_param(args)
    return 2


def cmd_experiment(args) -> int:
    from hydro_control.experiments import available as control_experiments   # deferred: every experiment module
    from hydro_studies.experiments import available as vision_experiments    # deferred: every experiment module
    found = {**control_experiments(), **vision_experiments()}
    if not args.name:
        for name, module in sorted(found.items()):
            print(f"{name:20s} {getattr(module, 'DESCRIPTION', '')}")
        return 0
    if args.name not in found:
        print(f"hydro experiment: unknown experiment {args.name!r} (available: {', '.join(sorted(found)) or 'none'})",
              file=sys.stderr)
        return 2
    module = found[args.name]
    accepted = inspect.signature(module.run).parameters
    options = {}
    if args.transport == "dds":
        if "transport" not in accepted:
            print(f"hydro experiment: {args.name} has no DDS transport (its runs are not controller-node "
                  "runs); run it without --transport", file=sys.stderr)
            return 2
        if getattr(module, "TRANSPORT", None) == "pbvs":
            from .pbvs_transport import run_pbvs_dds as run_dds   # deferred: rclpy, only over DDS
        else:
            from .transport import run_dds                       # deferred: rclpy, only over DDS
        options["transport"] = run_dds
    if args.only:
        if "only" not in accepted:
            print(f"hydro experiment: {args.name} does not select runs (--only)", file=sys.stderr)
            return 2
        options["only"] = args.only
    for key in ("mismatch", "sensors"):
        if getattr(args, key) is not None:
            if key not in accepted:
                print(f"hydro experiment: {args.name} does not take --{key}", file=sys.stderr)
                return 2
            options[key] = getattr(args, key)
    if options.get("sensors") and "seed" in accepted:
        options["seed"] = args.seed
    if options.get("mismatch"):
        from hydro_sim.mismatch import parse          # deferred: the plants, only for a mismatch
        try:
            parse(options["mismatch"], "--mismatch")
        except ModelError as exc:
            print(f"hydro experiment: {exc}", file=sys.stderr)
            return 2
    out = Path(args.out or f"results/{args.name}")
    try:
        runs = module.run(out, args.short, **options)
    except LookupError as exc:          # --only matching nothing, an unknown sensor set
        print(f"hydro experiment: {exc.args[0]}", file=sys.stderr)
        return 2
    table = sorted(out.glob("*.md"))
    for md in table:
        print(md.read_text())
    files = sorted(p for p in out.rglob("*") if p.is_file())
    series = [p for p in files if p.parent.name == "series"]
    print(f"{len(runs)} runs; wrote {out}/: " + ", ".join(p.name for p in files if p.parent == out)
          + (f"; {len(series)} time series in {out}/series/" if series else ""))
    return 0


def cmd_calibrate(args) -> int:
    """k1, k2 identified on the machine's benches through its sensors (hydro_control.calibration),
    merged into the controller's default gains and written as a gains file: what a user does on a
    real rig before ``controller_node --ros-args -p gains_file:=FILE`` (the node's own ``calibrate``
    identifies on its nominal model)."""
    from hydro_control.base import GainError  # deferred: the controllers and plants
    from hydro_control.calibration import calibrate, comparison_table  # deferred: the controllers and plants
    from hydro_control.registry import CALIBRATED, load_gains  # deferred: the controllers and plants
    from hydro_sim.mismatch import describe, machine_description, parse  # deferred: the controllers and plants
    from hydro_sim.model import load_model  # deferred: the controllers and plants
    from hydro_sim.sensors import sensor_names  # deferred: the controllers and plants

    family = ("velocity", "computed_force", "velocity+mccpm", "computed_force+mccpm")
    if args.controller not in family:
        print(f"hydro calibrate: k1/k2 belong to {', '.join(family)}, not {args.controller!r}", file=sys.stderr)
        return 2
    try:
        model = load_model(args.robot)
        machine = machine_description(args.robot, args.mismatch)
        sensors = args.sensors or "ideal"
        if sensors not in sensor_names(machine[1]):
            raise ModelError(f"no sensor set {sensors!r} (available: {', '.join(sensor_names(machine[1]))})")
        result = calibrate(model, machine=machine, sensors=None if sensors == "ideal" else sensors)
        gains = load_gains(args.controller, model=model, calibration=result)
    except (ModelError, GainError, TypeError) as exc:
        print(f"hydro calibrate: {exc}", file=sys.stderr)
        return 2
    name = Path(str(args.robot)).stem
    out = Path(args.out or f"results/calibration/{name}_{args.controller.replace('+', '_')}.yaml")
    out.parent.mkdir(parents=True, exist_ok=True)
    plain = {k: (np.asarray(v).tolist() if np.ndim(v) else float(v)) for k, v in gains.items()}
    header = (f"# {args.controller} gains for {name}: {', '.join(CALIBRATED)} identified on the machine "
              f"(mismatch {describe(parse(args.mismatch))}, sensors {sensors}) by hydro calibrate\n")
    out.write_text(header + yaml.safe_dump({"gains": plain}, sort_keys=False))
    if hasattr(model, "platform"):
        print(comparison_table(result))
    print("k1 (V per m/s or rad/s): " + ", ".join(f"{x:.4g}" for x in result["k1"]))
    print("k2 (V per N or N·m):     " + ", ".join(f"{x:.4g}" for x in result["k2"]))
    print(f"wrote {out}: hydro run hydro_control controller_node --ros-args -p robot:={args.robot} "
          f"-p controller:={args.controller} -p gains_file:={out}")
    return 0


def cmd_view(args) -> int:
    """``hydro view BAG``: replay a bag (view.View); ``hydro view``: the live view (view_node)."""
    if not args.bag:
        from .view_node import main as live            # deferred: rclpy, only for the live view
        ros_args = ["--ros-args", "-p", f"host:={args.host}", "-p", f"port:={args.port}",
                    "-p", f"window:={args.window}", "-p", f"rate:={args.rate}"]
        if args.robot:
            ros_args += ["-p", f"robot:={args.robot}"]
        return live(["hydro_view"] + ros_args + list(args.ros_args or []))   # later --ros-args win
    from .scene import robot_for_joints, scene_for     # deferred: the plants and pinocchio, only for a replay
    from .timeline import Timeline, read_bag          # deferred: only for a replay
    from .view import View                             # deferred: only for a replay
    try:
        timeline = read_bag(args.bag)
        robot = args.robot or robot_for_joints(timeline.joint_names)
        scene = scene_for(robot)
        if list(scene.joint_names) != timeline.joint_names:
            raise ModelError(f"{args.bag}: joints {timeline.joint_names} are not {robot}'s {scene.joint_names}")
        if timeline.u.shape[1] not in (0, len(scene.actuator_names)):
            raise ModelError(f"{args.bag}: {timeline.u.shape[1]} actuators, {robot} has {len(scene.actuator_names)}")
        timeline.actuator_names = list(scene.actuator_names)
        if timeline.u.shape[1] == 0:
            timeline = Timeline(timeline.joint_names, scene.actuator_names, timeline.t, q=timeline.q,
                                q_d=timeline.q_d)
        view = View(scene, host=args.host, port=args.port, window=args.window,
                    title=f"{args.bag} · {robot}", replay=timeline)
    except (ModelError, OSError) as exc:
        print(f"hydro view: error: {exc}", file=sys.stderr)
        return 2
    view.show(timeline, 0)
    print(f"hydro view: http://{args.host}:{view.port}/  ({args.bag}: {robot}, "
          f"{timeline.t[-1] - timeline.t[0]:.3f} s, {len(timeline)} samples; Ctrl-C to stop)", flush=True)
    try:
        view.run_replay(rate=args.rate)
    except KeyboardInterrupt:
        pass
    finally:
        view.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
