"""What hydro's rclpy nodes share (the rest of the ROS side of hydro_common: :mod:`.health`,
:mod:`.parameters`, :mod:`.polling`, :mod:`.step_node`; their names are importable from here too).

* :func:`run_node`: ``main()`` of every node: init with the command-line arguments (so
  ``--ros-args``, remapping and namespaces work), a start-up error is one logged line and exit code 2
  (never a traceback), Ctrl-C / SIGTERM end cleanly.
* :func:`array_message`: the writer of the labelled Float64MultiArray layouts of
  :mod:`hydro_common.layout` (reusing a message's dimensions on a hot path).
* :func:`time_stamp`: simulation time as (sec, nanosec) for headers and ``clock``.
* :func:`make_executor`, :func:`spin_node`, :func:`output_qos`, :func:`use_dds_profile`.
"""
from __future__ import annotations

import os
import signal
import sys
import threading

import rclpy
import rclpy.exceptions
import rclpy.executors
import rclpy.logging
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from .health import CheckedPublisher, Health  # noqa: F401  (re-exported: the nodes import them from here)
from .layout import ArrayLayout
from .parameters import as_bool, as_float, as_floats, as_int, declare, one_of  # noqa: F401  (re-exported)
from .paths import config_directory
from .polling import Inbox, PolledSubscription  # noqa: F401  (re-exported)

try:
    from rclpy.experimental import EventsExecutor
except ImportError:            # an rclpy without it: the wait-set executor
    EventsExecutor = None


def output_qos(depth: int = 1000):
    """QoS of the computed streams (``valve_command``, ``reference``, ``feedforward``,
    ``desired_joint_states``): reliable, ``depth`` samples of history (1 s at 1 kHz), and
    transient-local, so a recorder or a late subscriber that asks for it (transient-local reader)
    gets the samples published before it matched; volatile readers (the plant, ``ros2 topic echo``)
    are compatible and get only the new ones."""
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
    kind = kind or os.environ.get("HYDRO_EXECUTOR", "events")
    if kind == "single":
        return rclpy.executors.SingleThreadedExecutor(context=context)
    if EventsExecutor is None:
        return rclpy.executors.SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def spin_node(node, loop=None, kind: str | None = None) -> int:
    """Spin a node on its own executor (:func:`make_executor` of ``kind``) with a bounded wait per
    turn until shutdown — or run ``loop(executor)`` (a node's own schedule, e.g. the plant's
    lockstep or deadline loop) on it and return what it returns. Either way a shutdown that lands
    inside a callback or a publish (Ctrl-C / SIGTERM: the context goes down under it) is a clean
    stop, exit 0. (rclpy.spin on the global executor left a many-subscription node without
    callbacks on these machines; a bounded spin_once loop does not.)"""
    executor = make_executor(node.context, kind)
    executor.add_node(node)
    guard_callbacks(node)
    _SPINNING.append(node)
    try:
        if loop is not None:
            return loop(executor) or 0
        while rclpy.ok(context=node.context):
            executor.spin_once(timeout_sec=0.1)
    except Exception:
        if rclpy.ok(context=node.context):
            raise
    finally:
        _SPINNING.remove(node)
        executor.shutdown()
    return 0


#: the nodes spin_node spins now: a Ctrl-C meanwhile raises no KeyboardInterrupt (rclpy's own
#: signal handler shuts the context down, and every loop ends at its rclpy.ok check)
_SPINNING: list = []


def _on_sigint(signum, frame):
    """SIGINT while a node spins: nothing here — rclpy's handler (installed by rclpy.init over this
    one, which it calls) shuts the context down. A KeyboardInterrupt raised inside a callback that
    the EventsExecutor runs is logged as ``[FATAL] Exception in 'subscriptions' callback`` with its
    stack, on 10 of 24 stops; outside spin_node (start-up, configure) Ctrl-C interrupts as usual."""
    if not _SPINNING:
        raise KeyboardInterrupt


def guard_callbacks(node) -> None:
    """Wrap every subscription, timer and service callback of ``node`` so that an exception raised
    while its context goes down ends the callback quietly (Ctrl-C / SIGTERM: rclpy's signal handler
    shuts the context down from its own thread while a callback runs here, and the next rcl call in
    it raises — the lifecycle state machine's transition publish, a publisher, a log to rosout —
    which the EventsExecutor logs as ``[FATAL] Exception in '…' callback`` with its stack). While
    the context is up, an exception propagates as before. Idempotent: call it again for the
    entities created later (a managed node's configure)."""
    services = set(node.services)
    for entity in (*node.subscriptions, *node.timers, *services):
        callback = entity.callback
        if callback is None or getattr(callback, "hydro_guarded", False):
            continue
        kind = getattr(entity, "_callback_type", None)      # a subscription's: message (and info)
        entity.callback = _guarded(node.context, callback, entity in services)
        if kind is not None:
            entity._callback_type = kind


def _guarded(context, callback, service: bool):
    def guarded(*args):
        try:
            return callback(*args)
        except Exception:
            if context.ok():
                raise
            return args[1] if service else None      # a service: its (empty) response
    guarded.hydro_guarded = True
    return guarded


def use_dds_profile(name: str = "fastdds.xml") -> None:
    """Before ``rclpy.init``: point Fast DDS at ``config/dds/<name>`` (a shorter reliable-writer
    heartbeat, so a lost fragment of a camera image is resent in milliseconds, not 3 s) unless the
    user has chosen a profile (FASTRTPS_DEFAULT_PROFILES_FILE) or another RMW."""
    if os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return
    try:
        path = config_directory() / "dds" / name
    except FileNotFoundError:
        return
    if path.is_file():
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(path)


def run_node(factory, name: str, args=None, spin=None) -> int:
    """Build ``factory()`` and spin it (``spin(node)``, default :func:`spin_node`); return the exit code.
    A managed node (:class:`hydro_common.lifecycle.ManagedNode`) with ``autostart`` is configured and
    activated first; a failed configure is exit 2."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_sigint)      # before rclpy.init, which chains to it
    try:
        rclpy.init(args=args)
    except Exception as exc:       # rcl rejects the command line (e.g. an unreadable --params-file)
        print(f"[ERROR] [{name}]: cannot start: {exc}", file=sys.stderr)
        return 2
    try:
        node = factory()
    except KeyboardInterrupt:      # Ctrl-C while the node is built: a stop
        rclpy.try_shutdown()
        return 0
    except (ValueError, FileNotFoundError, rclpy.exceptions.ParameterException) as exc:
        # ModelError / InertiaError / LayoutError name the bad key; ParameterException: wrong type
        if not rclpy.ok():         # the context went down under the constructor (SIGTERM / Ctrl-C)
            return 0
        rclpy.logging.get_logger(name).error(f"cannot start: {exc}")
        rclpy.try_shutdown()
        return 2
    except Exception:              # an rcl call on a context a signal shut down meanwhile: a stop
        if rclpy.ok():
            raise
        return 0
    code = 0
    try:
        if getattr(node, "autostart", False) and not node.start():   # a managed node: configure + activate
            return 2                       # its reason is logged (cannot start: …)
        code = (spin or spin_node)(node) or 0
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        if threading.current_thread() is threading.main_thread():
            # stopping: a second SIGINT (a terminal's Ctrl-C reaches the whole process group, then
            # ros2 launch sends its own) must not kill the process half-way (exit -2; ros2cli_check F4)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            node.destroy_node()
        except (Exception, KeyboardInterrupt):   # already invalid after a shutdown in a callback, or a
            pass                                 # second Ctrl-C (a terminal's to the process group, then ros2 launch's)
        try:
            rclpy.try_shutdown()
        except KeyboardInterrupt:
            pass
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
