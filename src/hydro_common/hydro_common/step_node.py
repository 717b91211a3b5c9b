"""The rclpy binding of the step host (:mod:`hydro_common.steps`): a node declares its clock, its
ports and how it publishes; :class:`StepHost` subscribes, decodes, feeds :class:`StepCore` and
publishes what it returns. A message that cannot be read is rejected with its reason (counted,
logged throttled, on ``/diagnostics``); the core's own counts (duplicates, late, skipped, timeouts,
stale inputs, repeated states) are on ``/diagnostics`` too.

A ``read(msg) -> (step, t, value)`` raises ValueError (LayoutError, StepError, …) with the reason for
a message it refuses. :func:`stamp_step` turns a header stamp into the plant step it must be.

A wall-clock watchdog says what an active node waits for: no clock message for ``WAIT`` s
(``waiting for hydraulics/state: none for 2 s (is the plant running?)``), or, lockstep, no step
computed for ``WAIT`` s while the step due lacks an input (``waiting for reference of step 812: none
for 2 s (is its publisher running?)``) — one warning line when the wait begins, one info line when
it ends, and the wait on ``/diagnostics`` (WARN, its reason) while it lasts.
"""
from __future__ import annotations

import struct
import time

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .health import Health
from .layout import REFERENCE
from .node import array_message, output_qos, time_stamp
from .steps import Emit, Port, StepCore, StepError, stamp_step, step_of  # noqa: F401  (stamp_step: for the nodes)

WAIT = 2.0      # wall s without the clock (or a computed step) before a node says what it waits for


def raw_stamp_step(raw: bytes, rate: float) -> tuple[int, float]:
    """:func:`stamp_step` of a serialised message that starts with a std_msgs/Header, read from its
    first bytes (CDR: 4 bytes of encapsulation, then int32 sec and uint32 nanosec) — no
    deserialisation, for a node that needs only some of the messages (the camera: every N-th)."""
    try:
        order = "<" if raw[1] & 1 else ">"
        sec, nanosec = struct.unpack_from(order + "iI", raw, 4)
    except (struct.error, IndexError):
        raise StepError("not a stamped message") from None
    return step_of(sec, nanosec, rate)


def read_joints(msg, names, rate: float, velocity: bool = False):
    """(step, t, q) — or (step, t, (q, q̇)) with ``velocity`` — of a sensor_msgs/JointState stamped
    with a plant step: q in the order of ``names`` (reordered by the message's names when it has
    them; it may name more joints), finite; q̇ NaN where the message has no velocities (empty: not
    measured), never ±inf. ValueError with the reason otherwise."""
    step, t = stamp_step(msg.header.stamp, rate)
    q, qd, n = np.asarray(msg.position, float), np.asarray(msg.velocity, float), len(names)
    if len(msg.name):
        index = {name: i for i, name in enumerate(msg.name)}
        if any(name not in index for name in names) or len(msg.name) != len(q) or qd.size not in (0, len(q)):
            raise ValueError(f"joints {list(msg.name)}: {list(names)} needed, one position (and velocity) each")
        order = [index[name] for name in names]
        q, qd = q[order], (qd[order] if qd.size else qd)
    qd = np.full(n, np.nan) if qd.size == 0 else qd
    if q.shape != (n,) or qd.shape != (n,) or not np.all(np.isfinite(q)) or np.any(np.isinf(qd)):
        raise ValueError(f"need {n} finite positions and {n} velocities (or none: not measured)")
    return step, t, ((q, qd) if velocity else q)


class StepHost:
    """One node's step protocol over DDS. ``clock(...)`` and ``port(...)`` declare the inputs (topic,
    type, ``read``, and the :class:`Port` options), ``start(publish, **core_options)`` builds the core
    and subscribes; ``publish(emit)`` sends one output."""

    def __init__(self, node, health: Health | None = None, depth: int = 100, values=None):
        """``node.health`` becomes the node's :class:`Health` (``values``: its own /diagnostics values)."""
        self.node = node
        self.health = node.health = health or Health(node, values=values)
        self.depth = depth
        self._specs: list[tuple] = []
        self.core: StepCore | None = None
        self.publish = None                      # publish(emit): set by start
        self.callbacks: dict = {}                # topic → the subscription's callback
        self.active = True                       # a managed node's host is active only while the node is
        self.closed = False                      # released: see close()
        self.health.add_values(lambda: dict(self.core.counts) if self.core is not None else {})
        self._last_clock = time.monotonic()      # the newest clock message (or the activation)
        self._clock_step = None                  # its step (None: none yet)
        self._wait_start = None                  # lockstep: computed_at when a wait for inputs began

    def clock(self, msg_type, topic: str, read, raw: bool = False, **options) -> "StepHost":
        self._specs.insert(0, (Port(topic, **options), msg_type, read, raw))
        return self

    def port(self, msg_type, topic: str, read, raw: bool = False, **options) -> "StepHost":
        self._specs.append((Port(topic, **options), msg_type, read, raw))
        return self

    def virtual(self, name: str, **options) -> "StepHost":
        """A port the node assembles itself (e.g. a camera frame from three topics) and gives with
        :meth:`feed`."""
        self._specs.append((Port(name, **options), None, None, False))
        return self

    def feed(self, name: str, step: int, t: float, value) -> None:
        """The input of a :meth:`virtual` port; its outputs are published at once."""
        if self.active:
            self._send(self.core.offer(name, step, t, value, now=time.monotonic()))

    @property
    def neutral(self):
        """The core's neutral output (the controller's zero valve command), or None."""
        return None if self.core is None else self.core.neutral

    def activate(self) -> None:
        """Go on with a fresh protocol state (nothing of before the pause is held or re-sent) and
        the core's ``on_stale`` hook run (the controller's law and estimator reset), as after stale
        inputs."""
        if self.core is not None:
            self.core.restart()
            if self.core.on_stale is not None:
                self.core.on_stale()
        self._last_clock = time.monotonic()
        self.active = True

    def deactivate(self) -> None:
        """Compute nothing; with a ``neutral`` output, answer every state (clock) with it."""
        self.active = False

    def close(self) -> None:
        """Released with the node's entities (a managed node's cleanup or shutdown): nothing more is
        read or published, not even a message the executor had already queued (its publisher is gone)."""
        self.active, self.closed = False, True

    def start(self, publish, qos=None, **options) -> StepCore:
        """Build the core (``options``: StepCore's compute, start, mode, lead, decimation, …) and
        subscribe every input."""
        (clock, *_), *rest = self._specs
        self.core = StepCore(clock, tuple(spec[0] for spec in rest), report=self._report,
                             buffer=options.pop("buffer", 256), **options)
        self.publish = publish
        qos = qos or QoSProfile(depth=self.depth, reliability=ReliabilityPolicy.RELIABLE)
        for port, msg_type, read, raw in self._specs:
            if msg_type is None:
                continue
            self.callbacks[port.name] = self._callback(port.name, read)
            self.node.create_subscription(msg_type, port.name, self.callbacks[port.name], qos, raw=raw)
        if any(spec[0].timeout for spec in self._specs):
            self.node.create_timer(0.05, lambda: self.active and self._send(self.core.expire(time.monotonic())))
        self._last_clock = time.monotonic()
        self.node.create_timer(0.5, self._watch)
        return self.core

    def _watch(self) -> None:
        """The wall-clock watchdog (module docstring): say once what the node waits for, and when
        the wait ends."""
        clock, now = self._specs[0][0].name, time.monotonic()
        waits = self.health.conditions
        if not self.active or self.core is None:
            for kind in (f"waiting for {clock}", "waiting for inputs"):
                self.health.condition(kind, None)
            self._wait_start = None
            return
        silent = now - self._last_clock
        if silent >= WAIT:
            what = "none yet" if self._clock_step is None else f"none since step {self._clock_step}"
            self.health.condition(f"waiting for {clock}", f"waiting for {clock}: {what} for {silent:.0f} s "
                                  "(is the plant running?)")
            return
        wait = self.core.waiting(now)
        if wait is not None and wait[2] >= WAIT:
            step, ports, since = wait
            self._wait_start = self.core.computed_at if self._wait_start is None else self._wait_start
            self.health.condition("waiting for inputs", f"waiting for {', '.join(ports)} of step {step}: none for "
                                  f"{since:.0f} s (is {'its' if len(ports) == 1 else 'their'} publisher running?)")
        elif "waiting for inputs" in waits:
            gap = (self.core.computed_at or now) - (self._wait_start or now)
            self.health.condition("waiting for inputs", None, cleared=f"inputs again: step {self.core.next - 1} "
                                  f"computed after {gap:.1f} s")
            self._wait_start = None

    def _callback(self, name: str, read):
        clock = self._specs[0][0].name
        waiting = f"waiting for {clock}"
        def on_message(msg):
            if self.closed:           # released (cleanup, shutdown): a message the executor still had queued
                return
            try:
                step, t, value = read(msg)                  # its reason: LayoutError, StepError, …
            except ValueError as exc:
                self.health.count(f"{name} rejected", str(exc))
                return
            if name == clock:
                now = time.monotonic()
                if waiting in self.health.conditions:
                    self.health.condition(waiting, None, cleared=f"{clock} again after {now - self._last_clock:.1f} s "
                                          f"(step {step})")
                self._last_clock, self._clock_step = now, step
            if not self.active:
                if name == clock and self.core.neutral is not None:     # inactive: valves to neutral
                    self._send([Emit(step + self.core.lead, t, self.core.neutral)])
                return
            try:
                emits = self.core.offer(name, step, t, value, now=time.monotonic())
            except StepError as exc:                        # a step that is no step (negative, …)
                self.health.count(f"{name} rejected", str(exc))
                return
            self._send(emits)
        return on_message

    def _send(self, emits) -> None:
        try:
            for emit in emits:
                self.publish(emit)
        except Exception:
            if self.node.context.ok():
                raise
            # else: the context went down under a publish (Ctrl-C / SIGTERM): a clean stop

    def _report(self, kind: str, reason: str) -> None:
        self.health.count(kind, reason)


class ReferenceOutput:
    """``reference`` (stamped rows q_d, q̇_d, q̈_d[, q⃛_d] × joints) and ``desired_joint_states`` of a
    reference source (the trajectory and PBVS nodes): ``publish(emit)`` sends the rows of emit.step,
    stamped (step, step·dt)."""

    def __init__(self, health: Health, names, dt: float):
        self.pub = health.publisher(Float64MultiArray, "reference", output_qos())
        self.pub_js = health.publisher(JointState, "desired_joint_states", output_qos())
        self.dt, self._msg, self._js = float(dt), None, JointState(name=list(names))
        self.last_step = -1                     # the newest step published

    def publish(self, emit) -> None:
        step, rows = emit.step, emit.value
        t = step * self.dt
        self.last_step = max(self.last_step, step)
        self._msg = array_message(REFERENCE, rows, stamp=(step, t), msg=self._msg)
        self.pub.publish(self._msg)
        self._js.header.stamp.sec, self._js.header.stamp.nanosec = time_stamp(t)
        self._js.position, self._js.velocity, self._js.effort = rows[0].tolist(), rows[1].tolist(), rows[2].tolist()
        self.pub_js.publish(self._js)
