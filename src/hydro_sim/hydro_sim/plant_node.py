"""plant_node — thin rclpy adapter around :mod:`hydro_sim.plant` (topic contract: docs/topics.md).

Publishes ``joint_states`` (q, q̇, actuator effort at the joint), ``hydraulics/state`` (stamped,
rows p_A, p_B, spool, length, velocity × actuators) and, in lockstep, ``clock``; subscribes
``valve_command`` (stamped volts × actuators). Publishes once, at start, the robot's URDF on
``robot_description`` (std_msgs/String, reliable, transient local, depth 1, as robot_state_publisher
does: a late subscriber still gets it); a plant without a URDF (platform, bench) publishes none.

Parameters: ``robot``, ``rate`` (Hz, default 1000), ``mode`` (``lockstep`` | ``realtime``),
``initial_positions`` (one per joint; empty = model default), ``watchdog`` (s, default 0.05),
``lockstep_timeout`` (wall s to wait for a step's command before stepping with neutral valves,
default 1.0), ``max_steps`` (0 = run until shut down), ``disturbance`` (a load of
hydro_sim.disturbances, e.g. ``milling`` on the platform; default none), ``paused`` (settable, as
Gazebo's: while true the plant neither steps nor publishes states; started paused it publishes its
first state only when resumed — ``hydro launch --record`` starts it so and resumes it once the
recorder has matched every node's topics, so a bag holds every topic from step 0);
``mismatch`` (how the simulated machine differs from the robot's nominal description, which the
other nodes load: a hydro_sim.mismatch set name such as ``typical`` or ``key=value,…``; start
only), ``sensors`` (the machine's sensor set: ``ideal`` or a set of the robot YAML's ``sensors:``
such as ``rig``; start only) and ``seed`` (their noise seed). With sensors other than ``ideal``
the plant publishes what they measure (an unmeasured velocity: empty ``velocity`` in
``joint_states``, NaN in ``hydraulics/state``) and its exact state on ``ground_truth/joint_states``
and ``ground_truth/hydraulics/state`` (same layouts; for logs and metrics, never for a
controller — the architecture test enforces it).

A managed node (hydro_common.lifecycle): configure builds the machine (model, mismatch, sensors)
and its publishers, activate starts the simulation, deactivate puts the valves to neutral and
holds it (no steps, no states, as ``paused``), cleanup releases the machine; ``autostart``
(default true) does configure + activate at start.

Lockstep: the plant publishes the state of step k (stamp (k, t_k)) and advances to k+1 only when
a valve command stamped with step k has arrived; commands for other steps are ignored. Time is
the plant's, published on ``clock``. Realtime: a wall-clock timer steps the plant with the latest
command; a command older than ``watchdog`` (sim time since its stamp, or wall time since it
arrived) puts the valves to neutral. Malformed commands are rejected with a logged reason and
the valves go to neutral; the plant never stops on input.
"""
from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
import rclpy.executors
from rclpy.duration import Duration
from rcl_interfaces.msg import SetParametersResult
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from hydro_dynamics.parallel import PlatformError
from hydro_common.paths import read_description
from hydro_common.layout import HYDRAULICS, VALVE_COMMAND, LayoutError
from hydro_common.lifecycle import ManagedNode
from hydro_common.node import (Health, Inbox, PolledSubscription, array_message, as_bool, as_float, as_floats, as_int, declare, one_of, spin_node,
                               run_node)

from .disturbances import DISTURBANCES, make_disturbance
from .limits import plant_limits
from .mismatch import machine_description, named_sets
from .plant import load_plant
from .plant_watch import PlantWatch, rate_line
from .sensors import Machine, sensor_names
from .schedule import DeadlineSchedule


class PlantNode(ManagedNode):
    NAME = "plant"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mode = declare(self, "mode", "lockstep", "lockstep | realtime (start only)",
                            check=one_of("lockstep", "realtime"))      # the loop to run, before configure
        self.paused, self.step_index, self.commands, self._told = False, 0, None, False

    def configure(self):
        robot = declare(self, "robot", "hdhsm7", "config/robots name or YAML path (start only)")
        rate = declare(self, "rate", 1000.0, "plant steps per second (start only)", check=as_float(0.0, 1e6))
        self.rate = rate
        self.mode = declare(self, "mode", "lockstep", "lockstep | realtime (start only)",
                            check=one_of("lockstep", "realtime"))
        mismatch = declare(self, "mismatch", "", "machine vs model: a config/mismatch set "
                           f"({', '.join(named_sets())}) or key=value,… (start only)")
        sensors = declare(self, "sensors", "ideal", "sensor set of the robot YAML (start only)")
        seed = declare(self, "seed", 0, "the sensors' noise seed (start only)", check=as_int(0))
        machine = machine_description(robot, mismatch)
        if sensors not in sensor_names(machine[1]):
            raise ValueError(f"parameter 'sensors' = {sensors!r}: one of {', '.join(sensor_names(machine[1]))}")
        self.plant = load_plant(machine, dt=1.0 / rate)
        n_mech = self.plant.n_mech
        default = [float(x) for x in self.plant.y[:n_mech]]
        initial = declare(self, "initial_positions", default, "start pose, one per joint (start only)",
                          check=as_floats(n_mech, allow_empty=True))
        if initial and initial != default:
            reason = plant_limits(self.plant)(np.asarray(initial)) if plant_limits(self.plant) else None
            if reason:
                raise ValueError(f"parameter 'initial_positions' = {initial}: {reason}")
            self.plant = load_plant(machine, dt=1.0 / rate, initial=initial)
        self.machine = Machine(self.plant, sensors, seed, description=machine[1])
        self.watchdog = declare(self, "watchdog", 0.05, "s: an older command → neutral valves (realtime; "
                                "settable)", read_only=False, check=as_float(0.0))
        self.lockstep_timeout = declare(self, "lockstep_timeout", 1.0, "wall s to wait for a step's command "
                                        "(lockstep; settable)", read_only=False, check=as_float(0.0))
        self.max_steps = declare(self, "max_steps", 0, "stop after this many steps, 0 = never (start only)",
                                 check=as_int(0))
        disturbance = declare(self, "disturbance", "", "load disturbance (hydro_sim.disturbances; start only)",
                              check=one_of("", *DISTURBANCES))
        self.paused = declare(self, "paused", False, "hold the simulation: no steps, no states (settable)",
                              read_only=False, check=as_bool())
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.disturbance = make_disturbance(disturbance, self.plant)
        self.n = len(self.plant.hyd.specs)
        self.names = list(self.plant.joint_names)
        self.step_index = 0
        self.command_step = -1             # step the current command answers to (-1: none)
        self.command_time = None           # wall time of arrival (realtime watchdog)
        self.command_stamp = 0.0
        self.rejected = 0
        self._js = JointState()
        self._js.name = self.names
        self._hs = None
        # 1 s of history at 1 kHz: a momentarily slow reader (a recorder, a test) loses nothing
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.health = Health(self, values=lambda: {"overruns": self.overruns, "skipped steps": self.skipped,
                                                   "sim-vs-wall drift ms": f"{1e3 * self.drift:.3f}",
                                                   "valve_command superseded": self.superseded,
                                                   "step": self.step_index})
        self.watch = PlantWatch(self.health)       # neutral valves, waits, overruns → /diagnostics
        if self.mode == "realtime":
            self.create_timer(1.0, lambda: self.watch.sample(self.step_index, self.overruns, self.skipped))
        self.pub_js = self.health.publisher(JointState, "joint_states", reliable)
        self.pub_hs = self.health.publisher(Float64MultiArray, "hydraulics/state", reliable, allow_nan=True)
        self.pub_clock = self.create_publisher(Clock, "clock", reliable) if self.mode == "lockstep" else None
        latched = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)     # a recorder joining late
        self.pub_truth = None if self.machine.ideal else (
            self.create_publisher(JointState, "ground_truth/joint_states", latched),
            self.create_publisher(Float64MultiArray, "ground_truth/hydraulics/state", latched))
        self._truth_js, self._truth_hs = JointState(), None
        self._truth_js.name = self.names
        # commands are decoded by the step loops, not by callbacks, so a flood can cost this node CPU
        # but never unbounded memory: realtime takes them once per step from a subscription no
        # executor serves (its KEEP_LAST depth of 10 bounds memory and the work per step); lockstep,
        # which must wake when the command for its step arrives, keeps them serialized (Inbox)
        if self.mode == "realtime":
            self.commands = PolledSubscription(self, Float64MultiArray, "valve_command",
                                               QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        else:
            self.commands = Inbox(self, Float64MultiArray, "valve_command", reliable, maxlen=256)
        self.superseded = 0                # realtime: commands replaced by a newer one before a step
        self.pub_description = self._publish_description(robot)
        self.get_logger().info(
            f"{robot}: {self.n} actuators, {rate:g} Hz, {self.mode}, {self.plant.substeps} RK4 sub-steps"
            + (f"; machine mismatch: {mismatch}" if mismatch else "") + f"; sensors: {sensors}")
        self.overruns = 0                  # realtime: steps taken later than one period after their deadline
        self.skipped = 0                   # realtime: steps dropped beyond the catch-up bound (sim time lags)
        self.drift = 0.0                   # realtime: wall time − simulation time at the last step, s

    def _publish_description(self, robot):
        """Latch the robot's nominal URDF text on ``robot_description`` (None without a URDF) — the
        model's, not the machine's (a mass mismatch generates the machine's own URDF)."""
        urdf = getattr(getattr(self.plant, "robot", None), "urdf_path", None)
        if urdf is not None and not isinstance(robot, tuple):
            path, desc = read_description(robot)
            urdf = path.parent / desc["urdf"]
        if urdf is None:
            self.get_logger().info(f"{robot}: no URDF, robot_description not published")
            return None
        pub = self.create_publisher(String, "robot_description", QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        pub.publish(String(data=urdf.read_text()))
        return pub

    def released(self):
        if isinstance(self.commands, PolledSubscription):
            self.commands.destroy()
        self.commands = None

    def activated(self):
        self._tell_paused()

    def _tell_paused(self):
        if self.paused and self.active and not self._told:
            self.get_logger().info(f"paused at step {self.step_index}: set paused false to go on")
        self._told = self.paused and self.active

    def deactivated(self):
        self.machine.neutral()
        self.get_logger().info(f"deactivated at step {self.step_index} (t = {self.plant.t:.6g} s): valves to "
                               "neutral, the simulation holds until activated")

    def destroy_node(self):
        self.released()
        return super().destroy_node()

    @property
    def holding(self) -> bool:
        """Paused (the parameter) or not active (the lifecycle): no steps, no states."""
        return self.paused or not self.active

    # -- parameters -------------------------------------------------------------------------------
    SETTABLE = {"watchdog": as_float(0.0), "lockstep_timeout": as_float(0.0), "paused": as_bool()}

    def _on_set_parameters(self, params):
        """watchdog, lockstep_timeout and paused apply at once when valid; the others are read-only
        (rclpy refuses a set with "read-only" before this runs)."""
        values = {}
        for p in params:
            if p.name not in self.SETTABLE:
                continue
            try:
                values[p.name] = self.SETTABLE[p.name](p.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=f"{p.name} = {p.value!r}: {exc}")
        for name, value in values.items():
            if name == "paused":
                if value != self.paused:
                    self.get_logger().info(f"{'paused' if value else 'resumed'} at step {self.step_index} "
                                           f"(t = {self.plant.t:.6g} s)")
            else:
                self.get_logger().info(f"{name} set to {value:g}")
            setattr(self, name, value)
        return SetParametersResult(successful=True)

    def hold(self, executor) -> bool:
        """While :attr:`holding`: serve callbacks (the parameter and lifecycle services resume it),
        nothing else. False if the node is shut down meanwhile."""
        self._tell_paused()
        while self.holding:
            executor.spin_once(timeout_sec=0.05)
            if not rclpy.ok(context=self.context):
                return False
        self._told = False
        return True

    # -- input ------------------------------------------------------------------------------------
    def read_commands(self, newest_only: bool = False) -> None:
        """Apply the commands that arrived since the last call, in order. ``newest_only`` (realtime,
        just before a step): only the newest counts — applying each in turn would leave the same
        valves (a later command, valid or rejected, replaces an earlier one) — so the older ones
        are not decoded; /diagnostics counts them as superseded."""
        messages, skipped = self.commands.take(newest_only)
        self.superseded += skipped
        for msg in messages:
            self._on_command(msg)

    def _on_command(self, msg: Float64MultiArray):
        try:
            (step, stamp), volts = VALVE_COMMAND.read(msg, self.n)
            if stamp > self.plant.t + self.plant.dt + 1e-9:     # would defeat the sim-time watchdog
                raise LayoutError(f"stamp t = {stamp:g} s is from the future (plant at {self.plant.t:.6g} s)")
        except LayoutError as exc:
            self.rejected += 1
            self.machine.neutral()
            self.command_step = -1
            self.health.count("valve_command rejected, valves to neutral", str(exc))
            return
        if self.mode == "lockstep" and step != self.step_index:
            self.get_logger().debug(f"ignoring command for step {step} (at step {self.step_index})")
            return
        self.machine.set_valves(volts)
        self.command_step, self.command_stamp, self.command_time = step, stamp, time.monotonic()

    # -- output -----------------------------------------------------------------------------------
    def publish_state(self):
        st = self.machine.measure()
        t = self.plant.t
        # the header from the step count in integer nanoseconds (step·10⁹/rate), not from the
        # accumulated float time: 0.399 s is 399000000 ns, not 399000001
        sec, nsec = divmod(round(self.step_index * 1e9 / self.rate), 1_000_000_000)
        self._js.header.stamp.sec, self._js.header.stamp.nanosec = sec, nsec
        self._js.position, self._js.effort = st.q.tolist(), st.effort.tolist()
        self._js.velocity = [] if np.any(np.isnan(st.qd)) else st.qd.tolist()    # empty: not measured
        self.pub_js.publish(self._js)
        rows = np.array([getattr(st, name) for name in HYDRAULICS.row_names])
        self._hs = array_message(HYDRAULICS, rows, stamp=(self.step_index, t), msg=self._hs)
        self.pub_hs.publish(self._hs)
        if self.pub_truth is not None:
            true = self.machine.truth          # of the step just measured
            self._truth_js.header.stamp = self._js.header.stamp
            self._truth_js.position, self._truth_js.velocity = true.q.tolist(), true.qd.tolist()
            self._truth_js.effort = true.effort.tolist()
            self.pub_truth[0].publish(self._truth_js)
            rows = np.array([getattr(true, name) for name in HYDRAULICS.row_names])
            self._truth_hs = array_message(HYDRAULICS, rows, stamp=(self.step_index, t), msg=self._truth_hs)
            self.pub_truth[1].publish(self._truth_hs)
        if self.pub_clock is not None:
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = sec, nsec
            self.pub_clock.publish(clock)

    def advance(self):
        try:
            if self.disturbance is not None:
                self.disturbance(self.plant)
            self.machine.step()
        except (FloatingPointError, PlatformError) as exc:   # diverged, or a singular platform pose
            self.get_logger().error(f"simulation stopped: {exc}")
            raise FloatingPointError(str(exc)) from exc
        self.step_index += 1

    def _realtime_tick(self):
        self.read_commands(newest_only=True)
        stale = (self.command_time is None or time.monotonic() - self.command_time > self.watchdog
                 or self.plant.t - self.command_stamp > self.watchdog + 1e-9)
        if stale:
            age = None if self.command_time is None else time.monotonic() - self.command_time
            self.watch.stale(self.machine, age, self.watchdog)
        self.advance()
        self.publish_state()

    def run_lockstep(self, executor):
        """Step k+1 only after the command for step k. While it waits, the plant re-publishes state k
        every 0.5 s (so a node that joined late, or whose reader was matched only after state k went
        out, gets it: the others answer a repeated state idempotently). Until the first command ever
        arrives it waits indefinitely; afterwards a missing command for ``lockstep_timeout`` makes
        it step with neutral valves. ``paused`` holds it before a step (the time paused does not count
        towards ``lockstep_timeout``)."""
        if not self.hold(executor):
            return
        self.publish_state()
        started = False
        walls = np.full(self.max_steps + 1, np.nan) if self.max_steps else None   # wall time of each step
        while rclpy.ok(context=self.context):
            deadline = time.monotonic() + self.lockstep_timeout
            republish = time.monotonic() + 0.5
            self.read_commands()
            while (self.command_step != self.step_index and (not started or time.monotonic() < deadline)
                   or self.holding):
                if self.holding:
                    if not self.hold(executor):
                        return
                    self.publish_state()               # resumed (or configured anew): the state it waits on
                    deadline = time.monotonic() + self.lockstep_timeout
                    republish = time.monotonic() + 0.5
                    continue
                executor.spin_once(timeout_sec=0.01)
                if not rclpy.ok(context=self.context):
                    return
                self.read_commands()
                if time.monotonic() > republish:       # a late joiner, or a message lost in discovery
                    self.publish_state()
                    republish = time.monotonic() + 0.5
                    self.watch.waiting(self.step_index, republish - 0.5 - (deadline - self.lockstep_timeout))
            started = True
            self.watch.waiting(self.step_index, None)
            if self.command_step != self.step_index:
                self.machine.neutral()
                self.watch.timed_out(self.step_index, self.lockstep_timeout)
            self.advance()
            self.publish_state()
            if walls is not None:
                walls[self.step_index] = time.monotonic()
            if self.max_steps and self.step_index >= self.max_steps:
                if walls is not None:
                    self._log_rate(walls)
                self.drain()
                return

    def _log_rate(self, walls, lateness=None):
        """The loop's achieved rate, measured here so that no extra subscriber loads the loop it
        measures (hydro_sim.plant_watch.rate_line)."""
        line = rate_line(self.mode, walls, self.max_steps, self.drift, self.overruns, self.skipped, lateness)
        if line is not None:
            self.get_logger().info(line)

    def drain(self, timeout: float = 1.0):
        """Before a ``max_steps`` exit: keep the writers alive until every reliable reader has
        acknowledged the last states (bounded by ``timeout``: Fast DDS acknowledges on its
        heartbeat, so this often lasts the timeout), so the final state is not lost with them."""
        for pub in (self.pub_js, self.pub_hs, self.pub_clock):
            if pub is not None and not pub.wait_for_all_acked(Duration(seconds=timeout)):
                self.get_logger().debug(f"{pub.topic_name}: not every reader acknowledged within {timeout:g} s")


MAX_CATCHUP = 50        # realtime: at most this many late steps (50 ms at 1 kHz) are caught up at once
STARVE_LIMIT = 0.01     # s: while catching up, callbacks are still served at least this often


def run_realtime(node: PlantNode, executor) -> None:
    """Step at absolute deadlines t₀ + k/rate (hydro_sim.schedule.DeadlineSchedule: never a period
    timer, whose lateness accumulates), serving callbacks in between; late steps catch up back to
    back up to MAX_CATCHUP, a larger backlog is dropped (skipped). Overruns, skipped steps and the
    sim-vs-wall drift are on /diagnostics; a ``max_steps`` run logs its rate line."""
    if not node.hold(executor):                      # (unconfigured under hydro launch: no rate yet)
        return
    period = 1.0 / node.rate
    walls = np.full(node.max_steps + 1, np.nan) if node.max_steps else None
    lateness = np.full(node.max_steps + 1, np.nan) if node.max_steps else None
    node._realtime_tick()                             # the first step loads the kernels: not scheduled
    schedule = DeadlineSchedule(period, time.monotonic(), MAX_CATCHUP)
    last_spin = time.monotonic()
    while rclpy.ok(context=node.context):
        if node.holding:                              # resumed: the schedule starts again from now
            if not node.hold(executor):
                return
            schedule.restart(time.monotonic())
        now = time.monotonic()
        deadline = schedule.take(now)
        if deadline is None:
            executor.spin_once(timeout_sec=min(schedule.next_deadline() - now, 0.05))
            last_spin = time.monotonic()
            continue
        node.overruns, node.skipped = schedule.overruns, schedule.skipped
        if walls is not None:
            walls[node.step_index + 1] = now           # the instant step k + 1 starts
            lateness[node.step_index + 1] = now - deadline
        node._realtime_tick()
        node.drift = schedule.drift(now)
        if time.monotonic() - last_spin > STARVE_LIMIT:
            # catching up for a while: still serve a callback (commands, parameter services) every
            # STARVE_LIMIT, so a chronically overloaded plant never starves its inputs
            executor.spin_once(timeout_sec=0.0)
            last_spin = time.monotonic()
        if node.max_steps and node.step_index >= node.max_steps:
            if walls is not None:
                node._log_rate(walls, lateness)
            node.drain()
            return


def _spin(node: PlantNode) -> int:
    # the EventsExecutor in both modes (its callback rate: lockstep throughput, realtime lateness);
    # its unbounded event queue under a command flood is kept short by the Inbox (make soak)
    run = node.run_lockstep if node.mode == "lockstep" else (lambda executor: run_realtime(node, executor))
    try:
        return spin_node(node, loop=run)
    except FloatingPointError:
        return 1


def main(args=None):
    return run_node(PlantNode, "plant", args, spin=_spin)


if __name__ == "__main__":
    sys.exit(main())
