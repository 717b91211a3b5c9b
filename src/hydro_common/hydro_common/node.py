"""What hydro's rclpy nodes share — the one module of hydro_common that imports rclpy.

* :func:`run_node`: ``main()`` of every node: init with the command-line arguments (so
  ``--ros-args``, remapping and namespaces work), a start-up error is one logged line and exit code 2
  (never a traceback), Ctrl-C / SIGTERM end cleanly.
* :func:`array_message`: the writer of the labelled Float64MultiArray layouts of
  :mod:`hydro_common.layout` (reusing a message's dimensions on a hot path).
* :func:`time_stamp`: simulation time as (sec, nanosec) for headers and ``clock``.
* :class:`Health`: what every node reports about bad data — rejected inputs and non-finite outputs
  counted per kind, logged at most once per second per kind with the count (a flood of bad
  messages cannot drown the log), and published at 1 Hz as ``diagnostic_msgs/DiagnosticArray`` on
  ``/diagnostics`` (the ROS convention; docs/topics.md). :meth:`Health.publisher` gives a publisher
  that never sends a non-finite number: such a message is counted and dropped with a reason; the
  messages it did send are counted too (``<topic> published``: a monitor's rate without subscribing).
"""
from __future__ import annotations

import array
import sys
import time

import numpy as np
import rclpy
import rclpy.exceptions
import rclpy.executors
import rclpy.logging
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from .layout import ArrayLayout


def output_qos(depth: int = 1000):
    """QoS of the computed streams (``valve_command``, ``reference``, ``feedforward``,
    ``desired_joint_states``): reliable, ``depth`` samples of history (1 s at 1 kHz), and
    transient-local, so a recorder or a late subscriber that asks for it (transient-local reader)
    gets the samples published before it matched; volatile readers (the plant, ``ros2 topic echo``)
    are compatible and get only the new ones."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def make_executor(context=None, kind: str | None = None):
    """rclpy's EventsExecutor (2–4× the callback rate of the SingleThreadedExecutor here), or the
    SingleThreadedExecutor (``kind='single'``, the environment's ``HYDRO_EXECUTOR=single``, or where
    the EventsExecutor is missing). Spin either with bounded ``spin_once`` calls: the EventsExecutor's
    ``spin()`` hangs on these machines. Under a flood it cannot keep up with, the EventsExecutor's
    event queue grows without bound (measured: +60 MB in 50 s of 10 kHz commands at the realtime
    plant); the wait-set executor sheds the excess through the readers' keep-last history instead
    (+0.8 MB), but costs latency (realtime p99 lateness 370–760 µs against 260–290) and once died
    with SIGSEGV on SIGINT in the realtime plant — so the EventsExecutor stays the default."""
    import os
    kind = kind or os.environ.get("HYDRO_EXECUTOR", "events")
    if kind == "single":
        return rclpy.executors.SingleThreadedExecutor(context=context)
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    except ImportError:
        return rclpy.executors.SingleThreadedExecutor(context=context)


def spin_node(node, loop=None, kind: str | None = None) -> int:
    """Spin a node on its own executor (:func:`make_executor` of ``kind``) with a bounded wait per
    turn until shutdown — or run ``loop(executor)`` (a node's own schedule, e.g. the plant's
    lockstep or deadline loop) on it and return what it returns. Either way a shutdown that lands
    inside a callback or a publish (Ctrl-C / SIGTERM: the context goes down under it) is a clean
    stop, exit 0. (rclpy.spin on the global executor left a many-subscription node without
    callbacks on these machines; a bounded spin_once loop does not.)"""
    executor = make_executor(node.context, kind)
    executor.add_node(node)
    try:
        if loop is not None:
            return loop(executor) or 0
        while rclpy.ok(context=node.context):
            executor.spin_once(timeout_sec=0.1)
    except Exception:
        if rclpy.ok(context=node.context):
            raise
    finally:
        executor.shutdown()
    return 0


def use_dds_profile(name: str = "fastdds.xml") -> None:
    """Before ``rclpy.init``: point Fast DDS at ``config/dds/<name>`` (a shorter reliable-writer
    heartbeat, so a lost fragment of a camera image is resent in milliseconds, not 3 s) unless the
    user has chosen a profile (FASTRTPS_DEFAULT_PROFILES_FILE) or another RMW."""
    import os
    if os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return
    from .paths import config_directory
    try:
        path = config_directory() / "dds" / name
    except FileNotFoundError:
        return
    if path.is_file():
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(path)


def run_node(factory, name: str, args=None, spin=None) -> int:
    """Build ``factory()`` and spin it (``spin(node)``, default :func:`spin_node`); return the exit code."""
    try:
        rclpy.init(args=args)
    except Exception as exc:       # rcl rejects the command line (e.g. an unreadable --params-file)
        print(f"[ERROR] [{name}]: cannot start: {exc}", file=sys.stderr)
        return 2
    try:
        node = factory()
    except (ValueError, FileNotFoundError, rclpy.exceptions.ParameterException) as exc:
        # ModelError / InertiaError / LayoutError name the bad key; ParameterException: wrong type
        rclpy.logging.get_logger(name).error(f"cannot start: {exc}")
        rclpy.try_shutdown()
        return 2
    code = 0
    try:
        code = (spin or spin_node)(node) or 0
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        try:
            node.destroy_node()
        except Exception:          # already invalid after a shutdown in the middle of a callback
            pass
        rclpy.try_shutdown()
    return code


def array_message(layout: ArrayLayout, values, stamp=None, msg: Float64MultiArray | None = None
                  ) -> Float64MultiArray:
    """A Float64MultiArray holding ``values`` in ``layout`` (stamped with (step, time) if the layout
    is). Pass the previous message as ``msg`` to refill it: its dimensions are kept when unchanged."""
    dims, offset, data = layout.encode(values, stamp)
    if msg is None:
        msg = Float64MultiArray()
    if [(d.label, d.size, d.stride) for d in msg.layout.dim] != dims:
        msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride)
                          for label, size, stride in dims]
    msg.layout.data_offset = offset
    msg.data = data
    return msg


def time_stamp(t: float) -> tuple[int, int]:
    """(sec, nanosec) of a time in seconds (builtin_interfaces/Time)."""
    sec = int(t)
    nsec = int(round((t - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return sec, nsec


# -- parameters ---------------------------------------------------------------------------------------
def declare(node, name: str, default, description: str = "", *, read_only: bool = True, check=None):
    """Declare a parameter with a value (so ``ros2 param get/dump`` always answer), read-only unless
    it can change at run time (``ros2 param set`` on a start-only parameter is refused by rclpy with
    the reason), dynamically typed (an integer list for a float list is accepted and converted by
    ``check``), and validated: ``check(value)`` returns the converted value or raises ValueError
    with the reason — the start then fails with a message naming the parameter (run_node: exit 2)."""
    from rcl_interfaces.msg import ParameterDescriptor
    descriptor = ParameterDescriptor(description=description, read_only=read_only, dynamic_typing=True)
    value = node.declare_parameter(name, default, descriptor).value
    if check is None:
        return value
    try:
        return check(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"parameter '{name}' = {value!r}: {exc}") from None


def as_float(lo: float | None = None, hi: float | None = None, strict: bool = True):
    """A check: a finite number, > lo (``strict``) or ≥ lo, and ≤ hi."""
    def check(value):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError("must be a number")
        x = float(value)
        if not np.isfinite(x):
            raise ValueError("must be finite")
        if lo is not None and (x <= lo if strict else x < lo):
            raise ValueError(f"must be {'>' if strict else '≥'} {lo:g}")
        if hi is not None and x > hi:
            raise ValueError(f"must be ≤ {hi:g}")
        return x
    return check


def as_int(lo: int = 0):
    def check(value):
        if isinstance(value, bool) or not isinstance(value, int) or value < lo:
            raise ValueError(f"must be an integer ≥ {lo}")
        return int(value)
    return check


def as_bool():
    """A check: true or false (not 0/1 or a string: ``paused:=1`` is refused, not read as true)."""
    def check(value):
        if not isinstance(value, bool):
            raise ValueError("must be true or false")
        return value
    return check


def one_of(*choices):
    def check(value):
        if value not in choices:
            raise ValueError(f"must be one of {', '.join(repr(c) for c in choices)}")
        return value
    return check


def as_floats(size: int | None = None, allow_empty: bool = True):
    """A check: a list of finite numbers (of ``size`` entries, or empty if ``allow_empty``)."""
    def check(value):
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
            raise ValueError("must be a list of numbers")
        if len(value) == 0 and allow_empty:
            return []
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            raise ValueError("must be a list of numbers")
        arr = [float(v) for v in value]
        if not all(np.isfinite(arr)):
            raise ValueError("every value must be finite")
        if size is not None and len(arr) != size:
            raise ValueError(f"needs {size} values, got {len(arr)}")
        return arr
    return check


def _non_finite(msg, allow_nan: bool = False) -> str | None:
    """The first field of a message holding a non-finite number (Float64MultiArray.data, JointState
    position/velocity/effort), or None; ``allow_nan``: only ±inf counts (NaN: not measured)."""
    for field in ("data", "position", "velocity", "effort"):
        values = getattr(msg, field, None)
        if values is None or len(values) == 0:
            continue
        # rclpy holds sequence<double> as array('d'): a view, no copy, on the 1 kHz path
        arr = np.frombuffer(values, dtype=float) if isinstance(values, array.array) else np.asarray(values, float)
        if not np.all(np.isfinite(arr)):
            mask = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
            if mask.any():
                bad = int(np.flatnonzero(mask)[0])
                return f"{field}[{bad}] = {arr[bad]}"
    return None


class CheckedPublisher:
    """An rclpy publisher that drops (and reports through its :class:`Health`) any message holding a
    non-finite number: the contract (docs/topics.md) says every published value is finite."""

    def __init__(self, health: "Health", msg_type, topic: str, qos, allow_nan: bool = False):
        self.health = health
        self.allow_nan = allow_nan
        self.publisher = health.node.create_publisher(msg_type, topic, qos)
        self.topic = topic
        self.published = 0
        health.publishers.append(self)

    def publish(self, msg) -> bool:
        bad = _non_finite(msg, self.allow_nan)
        if bad is not None:
            self.health.count(f"{self.topic} not published", f"non-finite output {bad}")
            return False
        self.publisher.publish(msg)
        self.published += 1
        return True

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    @property
    def topic_name(self) -> str:
        return self.publisher.topic_name

    def wait_for_all_acked(self, timeout) -> bool:
        return self.publisher.wait_for_all_acked(timeout)


class Health:
    """Counters of a node's rejected inputs and dropped outputs, a throttled log and ``/diagnostics``.

    ``count(kind, reason)`` counts one event of ``kind`` (e.g. ``'valve_command rejected'``) and
    logs ``<kind> (<n> in the last <s> s): <reason>`` at most once per ``interval`` s per kind; the
    1 Hz ``/diagnostics`` message carries every kind's total, the level WARN while events arrive
    (within the last 2 s) and OK otherwise, plus the node's own ``values()`` (e.g. overruns)."""

    def __init__(self, node, interval: float = 1.0, values=None):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node, self.interval = node, float(interval)
        self.totals: dict[str, int] = {}
        self._pending: dict[str, int] = {}
        self._last_log: dict[str, float] = {}
        self._last_event = -1e9
        self._values = [values] if values is not None else []
        self.publishers: list[CheckedPublisher] = []
        self._diag = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        node.create_timer(1.0, self.publish_diagnostics)

    def count(self, kind: str, reason: str, level: str = "warning", always: bool = False) -> None:
        """Count one event; ``always``: log this one too (a rare, user-made request such as a
        rejected joint_trajectory, whose reason the user is waiting for)."""
        now = time.monotonic()
        self.totals[kind] = self.totals.get(kind, 0) + 1
        self._pending[kind] = self._pending.get(kind, 0) + 1
        self._last_event = now
        if always or now - self._last_log.get(kind, -1e9) >= self.interval:
            n, since = self._pending.pop(kind), now - self._last_log.get(kind, now)
            what = f"{kind}: {reason}" if n == 1 else f"{kind} ({n} in the last {since:.1f} s): {reason}"
            getattr(self.node.get_logger(), level)(what)
            self._last_log[kind] = now

    def publisher(self, msg_type, topic: str, qos, allow_nan: bool = False) -> CheckedPublisher:
        """A publisher that drops non-finite messages; ``allow_nan``: NaN passes (a layout's
        ``nan_rows``: not measured), ±inf does not."""
        return CheckedPublisher(self, msg_type, topic, qos, allow_nan)

    def add_values(self, values) -> None:
        """One more source of ``/diagnostics`` values (a callable returning a dict)."""
        self._values.append(values)

    def publish_diagnostics(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        status = DiagnosticStatus()
        status.name = self.node.get_fully_qualified_name()
        status.hardware_id = "hydro"
        recent = time.monotonic() - self._last_event < 2.0
        status.level = DiagnosticStatus.WARN if recent else DiagnosticStatus.OK
        status.message = "rejecting data" if recent else "ok"
        extra = {key: value for values in self._values for key, value in values().items()}
        sent = {f"{p.topic} published": p.published for p in self.publishers}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in {**self.totals, **sent, **extra}.items()]
        msg = DiagnosticArray()
        msg.status = [status]
        sec, nsec = divmod(time.time_ns(), 1_000_000_000)
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), int(nsec)
        try:
            self._diag.publish(msg)
        except Exception:        # the context is going down with the node (shutdown race)
            pass


class Inbox:
    """A subscription whose callback only keeps the serialized message (``raw=True`` into a bounded
    deque: a few µs), decoded later by the node's own loop with :meth:`take`.

    Why: the EventsExecutor queues one event per arriving message, without bound; a typed callback
    (deserialization plus checks, ~50–100 µs in Python) that cannot keep up with a flood makes that
    queue — and the process — grow for as long as the flood lasts (make soak: +55 MB in 50 s at
    10 kHz). Storing bytes keeps up with far more than any sane publisher sends, the deque holds at
    most ``maxlen`` messages (the oldest drop first, as with a KEEP_LAST history), and the node
    decides how many it decodes per step."""

    def __init__(self, node, msg_type, topic: str, qos, maxlen: int = 64):
        from collections import deque
        self.msg_type = msg_type
        self._queue: deque = deque(maxlen=int(maxlen))
        queue = self._queue

        def keep(raw):             # rclpy reads the callback's signature: a plain function, not deque.append
            queue.append(raw)
        self.subscription = node.create_subscription(msg_type, topic, keep, qos, raw=True)

    def __len__(self) -> int:
        return len(self._queue)

    def take(self, newest_only: bool = False) -> tuple[list, int]:
        """The waiting messages, decoded, oldest first (``newest_only``: just the newest one), and how
        many older ones were skipped unread."""
        queue = self._queue
        if not queue:
            return [], 0
        if newest_only:
            raw, skipped = queue[-1], len(queue) - 1
            queue.clear()
            return [deserialize_message(raw, self.msg_type)], skipped
        raws = list(queue)
        queue.clear()
        return [deserialize_message(raw, self.msg_type) for raw in raws], 0


class PolledSubscription:
    """A subscription that no executor serves: the node's own loop takes its messages with
    :meth:`take` (the realtime plant, once per step). Nothing is queued outside DDS, so memory is
    bounded by the QoS depth (KEEP_LAST drops the oldest) and the work per call by that depth, even
    when the loop is overloaded and a flood arrives faster than anything could handle it — where an
    event-driven callback (even :class:`Inbox`'s) lets the EventsExecutor's event queue grow.

    rclpy has no public "subscription without executor": this creates the rcl subscription the way
    ``Node.create_subscription`` does and keeps it out of ``node.subscriptions`` (which is what an
    executor serves); :meth:`destroy` before the node is destroyed."""

    def __init__(self, node, msg_type, topic: str, qos):
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.type_support import check_is_valid_msg_type
        check_is_valid_msg_type(msg_type)
        self.msg_type = msg_type
        with node.handle:
            self.handle = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())

    def take(self, newest_only: bool = False) -> tuple[list, int]:
        """Every message waiting, decoded, oldest first (``newest_only``: only the newest is decoded),
        and how many older ones were skipped unread."""
        raws = []
        while True:
            taken = self.handle.take_message(self.msg_type, True)
            if taken is None:
                break
            raws.append(taken[0])
        if not raws:
            return [], 0
        if newest_only:
            return [deserialize_message(raws[-1], self.msg_type)], len(raws) - 1
        return [deserialize_message(raw, self.msg_type) for raw in raws], 0

    def destroy(self) -> None:
        self.handle.destroy_when_not_in_use()
