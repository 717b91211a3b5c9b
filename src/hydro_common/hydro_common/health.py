"""What every node reports about bad data (rclpy): :class:`Health` — rejected inputs and non-finite
outputs counted per kind, logged at most once per second per kind with the count, and published at
1 Hz as ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` — and :class:`CheckedPublisher`, a
publisher that never sends a non-finite number (docs/topics.md)."""
from __future__ import annotations

import array
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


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
        try:
            self.publisher.publish(msg)
        except Exception:
            if self.health.node.context.ok():
                raise
            return False           # the context went down under the publish (Ctrl-C / SIGTERM): a clean stop
        self.published += 1
        return True

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    @property
    def topic_name(self) -> str:
        return self.publisher.topic_name

    def wait_for_all_acked(self, timeout) -> bool:
        return self.publisher.wait_for_all_acked(timeout)


def log_at(logger, level: str, text: str) -> None:
    """``logger.<level>(text)`` from one call site per severity: rclpy's logger remembers the
    severity of each call site and raises ValueError ('Logger severity cannot be changed between
    calls') when one site logs at another — ``getattr(logger, level)(text)`` did, and a controller
    died of it when a supervisor trip (error) and a wait for inputs (warning) went through the same
    line of Health.condition."""
    if level == "debug":
        logger.debug(text)
    elif level == "info":
        logger.info(text)
    elif level in ("warning", "warn"):
        logger.warning(text)
    elif level == "error":
        logger.error(text)
    else:
        logger.fatal(text)


OK, WARN, ERROR = (int.from_bytes(level, "little") if isinstance(level, bytes) else int(level)
                   for level in (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR))
LEVELS = {"debug": OK, "info": OK, "warning": WARN, "warn": WARN, "error": ERROR, "fatal": ERROR}


class Health:
    """Counters of a node's rejected inputs and dropped outputs, a throttled log and ``/diagnostics``.

    ``count(kind, reason, level)`` counts one event of ``kind`` (e.g. ``'valve_command rejected'``) and
    logs ``<kind> (<n> in the last <s> s): <reason>`` at most once per ``interval`` s per kind; the
    1 Hz ``/diagnostics`` message carries every kind's total, the level of the events of the last
    2 s (``warning`` → WARN, ``error`` → ERROR; ``info`` raises none) and OK otherwise, plus the
    node's own ``values()`` (e.g. overruns). ``condition(kind, reason, level)`` sets a standing
    condition (a node waiting for its input, valves held neutral, a supervisor trip): logged once,
    counted, and its level and reason on ``/diagnostics`` until ``condition(kind, None)`` clears it."""

    def __init__(self, node, interval: float = 1.0, values=None):
        self.node, self.interval = node, float(interval)
        self.totals: dict[str, int] = {}
        self._pending: dict[str, int] = {}
        self._last_log: dict[str, float] = {}
        self._last_event = -1e9
        self._recent: dict[int, float] = {}          # diagnostic level → the newest event of that level
        self.conditions: dict[str, tuple[int, str]] = {}    # kind → (level, reason) while it holds
        self._values = [values] if values is not None else []
        self.publishers: list[CheckedPublisher] = []
        self._diag = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        node.create_timer(1.0, self.publish_diagnostics)

    def count(self, kind: str, reason: str, level: str = "warning", always: bool = False, log: bool = True) -> None:
        """Count one event; ``level``: the log severity and the /diagnostics level it raises for 2 s
        (``warning``: WARN, ``error``/``fatal``: ERROR, ``info``/``debug``: none); ``always``: log this
        one too (a rare, user-made request such as a rejected joint_trajectory, whose reason the user
        is waiting for); ``log`` False: count it only (a condition logged once when it began)."""
        now = time.monotonic()
        self.totals[kind] = self.totals.get(kind, 0) + 1
        self._pending[kind] = self._pending.get(kind, 0) + 1
        if LEVELS.get(level, WARN) > OK:
            self._last_event = now
            self._recent[LEVELS.get(level, WARN)] = now
        if not log:
            self._pending.pop(kind, None)
            return
        if always or now - self._last_log.get(kind, -1e9) >= self.interval:
            n, since = self._pending.pop(kind), now - self._last_log.get(kind, now)
            what = f"{kind}: {reason}" if n == 1 else f"{kind} ({n} in the last {since:.1f} s): {reason}"
            log_at(self.node.get_logger(), level, what)
            self._last_log[kind] = now

    def condition(self, kind: str, reason: str | None, level: str = "warning", cleared: str | None = None) -> None:
        """Set (``reason``) or clear (None) the standing condition ``kind``: set, it is logged once at
        ``level`` and counted, and /diagnostics shows that level and the reason for as long as it
        holds (a changed reason replaces the shown one without a new line); cleared, ``cleared`` (if
        given) is logged at info. Its total counts how often it began."""
        held = kind in self.conditions
        if reason is None:
            if held:
                del self.conditions[kind]
                self._recent[WARN] = time.monotonic()       # seen at WARN at least once after it ends
                if cleared:
                    self.node.get_logger().info(cleared)
            return
        self.conditions[kind] = (LEVELS.get(level, WARN), reason)
        if not held:
            self.count(kind, reason, level, log=False)
            log_at(self.node.get_logger(), level, reason)

    def level(self) -> tuple[int, str]:
        """(the /diagnostics level now, its message): the highest standing condition, else the
        highest level of the events of the last 2 s, else OK."""
        now = time.monotonic()
        if self.conditions:
            level = max(lv for lv, _ in self.conditions.values())
            return level, "; ".join(reason for lv, reason in self.conditions.values() if lv == level)
        recent = [lv for lv, when in self._recent.items() if now - when < 2.0]
        if recent:
            return max(recent), "rejecting data"
        return OK, "ok"

    def publisher(self, msg_type, topic: str, qos, allow_nan: bool = False) -> CheckedPublisher:
        """A publisher that drops non-finite messages; ``allow_nan``: NaN passes (a layout's
        ``nan_rows``: not measured), ±inf does not."""
        return CheckedPublisher(self, msg_type, topic, qos, allow_nan)

    def add_values(self, values) -> None:
        """One more source of ``/diagnostics`` values (a callable returning a dict)."""
        self._values.append(values)

    def publish_diagnostics(self) -> None:
        status = DiagnosticStatus()
        status.name = self.node.get_fully_qualified_name()
        status.hardware_id = "hydro"
        level, status.message = self.level()
        status.level = bytes([level])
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
