"""Subscriptions a node's own loop reads (rclpy): :class:`Inbox` (a callback that only keeps the
serialized message) and :class:`PolledSubscription` (no executor at all) — bounded memory under a
flood (make soak)."""
from __future__ import annotations

from collections import deque

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.serialization import deserialize_message
from rclpy.type_support import check_is_valid_msg_type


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
