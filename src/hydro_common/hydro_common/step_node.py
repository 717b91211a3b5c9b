"""The rclpy binding of the step host (:mod:`hydro_common.steps`): a node declares its clock, its
ports and how it publishes; :class:`StepHost` subscribes, decodes, feeds :class:`StepCore` and
publishes what it returns. A message that cannot be read is rejected with its reason (counted,
logged throttled, on ``/diagnostics``); the core's own counts (duplicates, late, skipped, timeouts,
stale inputs, repeated states) are on ``/diagnostics`` too.

A ``read(msg) -> (step, t, value)`` raises ValueError (LayoutError, StepError, …) with the reason for
a message it refuses. :func:`stamp_step` turns a header stamp into the plant step it must be.
"""
from __future__ import annotations

import time

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.qos import QoSProfile, ReliabilityPolicy

from .node import Health
from .steps import Port, StepCore, StepError


def stamp_step(stamp, rate: float) -> tuple[int, float]:
    """(step, t) of a header stamp that must be a step of ``rate`` Hz (the plant stamps its states
    with step·10⁹/rate integer ns); StepError otherwise."""
    ns = stamp.sec * 1_000_000_000 + stamp.nanosec
    step = round(ns * rate / 1e9)
    if stamp.sec < 0 or round(step * 1e9 / rate) != ns:
        raise StepError(f"stamp {stamp.sec}.{stamp.nanosec:09d} s is not a step of {rate:g} Hz")
    return step, step / rate


class StepHost:
    """One node's step protocol over DDS. ``clock(...)`` and ``port(...)`` declare the inputs (topic,
    type, ``read``, and the :class:`Port` options), ``start(publish, **core_options)`` builds the core
    and subscribes; ``publish(emit)`` sends one output."""

    def __init__(self, node, health: Health | None = None, depth: int = 100):
        self.node = node
        self.health = health or Health(node)
        self.depth = depth
        self._specs: list[tuple] = []
        self.core: StepCore | None = None
        self.publish = None                      # publish(emit): set by start
        self.callbacks: dict = {}                # topic → the subscription's callback
        self.health.add_values(lambda: dict(self.core.counts) if self.core is not None else {})

    def clock(self, msg_type, topic: str, read, raw: bool = False, **options) -> "StepHost":
        self._specs.insert(0, (Port(topic, **options), msg_type, read, raw))
        return self

    def port(self, msg_type, topic: str, read, raw: bool = False, **options) -> "StepHost":
        self._specs.append((Port(topic, **options), msg_type, read, raw))
        return self

    def start(self, publish, qos=None, **options) -> StepCore:
        """Build the core (``options``: StepCore's compute, start, mode, lead, decimation, …) and
        subscribe every input."""
        (clock, *_), *rest = self._specs
        self.core = StepCore(clock, tuple(spec[0] for spec in rest), report=self._report,
                             buffer=options.pop("buffer", 256), **options)
        self.publish = publish
        qos = qos or QoSProfile(depth=self.depth, reliability=ReliabilityPolicy.RELIABLE)
        for port, msg_type, read, raw in self._specs:
            self.callbacks[port.name] = self._callback(port.name, read)
            self.node.create_subscription(msg_type, port.name, self.callbacks[port.name], qos, raw=raw)
        if any(spec[0].timeout for spec in self._specs):
            self.node.create_timer(0.05, lambda: self._send(self.core.expire(time.monotonic())))
        return self.core

    def _callback(self, name: str, read):
        def on_message(msg):
            try:
                step, t, value = read(msg)                  # its reason: LayoutError, StepError, …
            except ValueError as exc:
                self.health.count(f"{name} rejected", str(exc))
                return
            try:
                emits = self.core.offer(name, step, t, value, now=time.monotonic())
            except StepError as exc:                        # a step that is no step (negative, …)
                self.health.count(f"{name} rejected", str(exc))
                return
            self._send(emits)
        return on_message

    def _send(self, emits) -> None:
        for emit in emits:
            self.publish(emit)

    def _report(self, kind: str, reason: str) -> None:
        self.health.count(kind, reason)


def settable(node, prefix: str, values: dict, apply, describe: str = "gain") -> None:
    """Each entry of ``values`` as a ROS parameter ``<prefix>.<key>`` (one number or a list): a value
    given at start (``-p prefix.key:=…``, a params file) is applied at once, and ``ros2 param set``
    applies a valid one while running; ``apply(changes)`` raises ValueError with the reason for a bad
    one (at start: the node does not start, naming the parameter; running: the set is refused and
    the old value stays)."""
    given = {}
    for key, value in values.items():
        default = [float(v) for v in np.ravel(value)] if np.ndim(value) else float(value)
        actual = node.declare_parameter(f"{prefix}.{key}", default, ParameterDescriptor(
            dynamic_typing=True, description=f"{describe} {key}")).value
        if actual != default:
            given[key] = actual
    if given:
        try:
            apply(given)
        except ValueError as exc:
            raise ValueError(f"parameter '{prefix}.{next(iter(given))}': {exc}") from None
        node.get_logger().info(f"{prefix} from the parameters: {given}")

    def on_set(params):
        changes = {p.name[len(prefix) + 1:]: p.value for p in params if p.name.startswith(prefix + ".")}
        if changes:
            try:
                apply(changes)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            node.get_logger().info(f"{prefix} changed: {changes}")
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(on_set)
