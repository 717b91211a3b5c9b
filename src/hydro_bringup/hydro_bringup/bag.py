"""``hydro bag record | info | play`` — rosbag2 bags (MCAP by default, sqlite3) with ``rosbags``."""
from __future__ import annotations

import re
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock

from .messages import import_type

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def _time(duration) -> QosTime:
    sec, nsec = divmod(int(duration.nanoseconds), 1_000_000_000)
    return QosTime(sec, nsec)


def adapt_qos(offered) -> QoSProfile:
    """The subscription QoS that matches every publisher's offer, as rosbag2's recorder adapts it:
    reliable only if all are, transient local only if all are (a latched topic such as
    robot_description — published once at start — is then recorded even if it went out before
    the recorder matched)."""
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def bag_qos(offered) -> list[Qos]:
    """rclpy QoS profiles as the bag's ``offered_qos_profiles`` (so a player can offer them again)."""
    return [Qos(QosHistory(int(p.history)), int(p.depth), QosReliability(int(p.reliability)),
                QosDurability(int(p.durability)), _time(p.deadline), _time(p.lifespan),
                QosLiveliness(int(p.liveliness)), _time(p.liveliness_lease_duration),
                bool(p.avoid_ros_namespace_conventions)) for p in offered]


def playback_qos(conn) -> QoSProfile:
    """A player's QoS for a recorded topic: latched (transient local) and reliable when every
    recorded offer was, as ``ros2 bag play`` does; otherwise reliable, volatile, depth 1000."""
    offered = list(getattr(conn.ext, "offered_qos_profiles", []) or [])
    latched = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    best_effort = any(q.reliability == QosReliability.BEST_EFFORT for q in offered)
    return QoSProfile(depth=1000,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def cmd_record(args) -> int:
    out = Path(args.output)
    if out.exists():
        print(f"error: output folder {out} exists (rosbag2 does not overwrite)", file=sys.stderr)
        return 2
    if not args.all and not args.topics:
        print("error: give topics or -a", file=sys.stderr)
        return 2
    storage = StoragePlugin.SQLITE3 if args.storage == "sqlite3" else StoragePlugin.MCAP
    # Ctrl-C and SIGTERM end the recording, then what had arrived by then is still written (rclpy's
    # own handler would shut the context down at once and lose the messages still queued: the
    # last 0.1 s of a 1 kHz topic once, in CI), within DRAIN_BUDGET; a second Ctrl-C stops at once
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("hydro_bag_record", start_parameter_services=False)
    stop = []

    def on_signal(*_):
        if stop:
            raise KeyboardInterrupt
        stop.append(time.time_ns())          # the clock of the readers' received_timestamp
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    wanted = {node.resolve_topic_name(t) for t in args.topics}
    try:
        excluded = [re.compile(x) for x in getattr(args, "exclude_regex", None) or []]
    except re.error as exc:
        print(f"error: --exclude-regex: {exc}", file=sys.stderr)
        return 2
    counts = {}
    subs, matched = {}, set()
    with Writer(out, version=9, storage_plugin=storage) as writer:
        connections = {}

        def subscribe(name, type_str):
            if type_str not in TYPESTORE.types:
                node.get_logger().warning(f"not recording {name}: type {type_str} unknown to the typestore")
                connections[name] = None
                return
            offered = [info.qos_profile for info in node.get_publishers_info_by_topic(name)]
            conn = writer.add_connection(name, type_str, typestore=TYPESTORE, offered_qos_profiles=bag_qos(offered))
            connections[name] = conn
            counts[name] = 0

            def on_raw(data, conn=conn, name=name):
                writer.write(conn, time.time_ns(), bytes(data))
                counts[name] += 1

            subs[name] = node.create_subscription(import_type(type_str), name, on_raw, adapt_qos(offered), raw=True)
            print(f"recording {name} [{type_str}]", flush=True)

        last_scan = 0.0
        try:
            while rclpy.ok() and not stop:
                if time.monotonic() - last_scan > 0.2:
                    last_scan = time.monotonic()
                    for name, types in node.get_topic_names_and_types():
                        if name in connections or not types or node.count_publishers(name) == 0:
                            continue           # (a topic with only subscribers has nothing to record)
                        if args.all and (name in ("/rosout", "/parameter_events")
                                         or any(x.search(name) for x in excluded)):
                            connections[name] = None
                            continue
                        if args.all or name in wanted:
                            subscribe(name, types[0])
                    for name, sub in subs.items():
                        if name not in matched and sub.get_publisher_count() > 0:
                            matched.add(name)
                            print(f"matched {name}", flush=True)     # hydro launch waits for this
                rclpy.spin_once(node, timeout_sec=0.02)
            for name, data in drain(subs, stop[0] if stop else None):
                writer.write(connections[name], time.time_ns(), data)
                counts[name] += 1
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
    node.destroy_node()
    rclpy.try_shutdown()
    print(f"wrote {out}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())), flush=True)
    return 0


DRAIN_BUDGET = 0.3      # s after Ctrl-C for the messages that had arrived (the bag is closed within 0.5 s)


def drain(subs: dict, stop_ns: int | None, budget: float = DRAIN_BUDGET):
    """(topic, serialized message) of each message that had reached a reader by ``stop_ns`` (ns,
    the system clock of the readers' received_timestamp; None: all waiting) but was not taken yet,
    oldest first per topic — taken straight from the readers (µs each; one executor turn per message
    cost ~0.5 ms) until the first one received later, for at most ``budget`` s. It used to spin until
    the topics were silent for 0.3 s, which a running plant never is: 13.9 s for a 6 s recording."""
    end = time.monotonic() + budget
    for name, sub in subs.items():
        while time.monotonic() < end:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                break
            data, info = taken
            received = info.get("received_timestamp", 0) if isinstance(info, dict) else 0
            if stop_ns is not None and received > stop_ns:
                break                           # arrived after the Ctrl-C: this topic's backlog is written
            yield name, bytes(data)


def cmd_info(args) -> int:
    try:
        reader = Reader(Path(args.bag))
    except Exception as exc:      # rosbags raises its own errors for missing/invalid bags
        print(f"error: {args.bag}: {exc}", file=sys.stderr)
        return 1
    with reader:
        start, end = reader.start_time, reader.end_time
        files = sorted(p for p in Path(args.bag).iterdir() if p.suffix in (".mcap", ".db3"))
        storage = "mcap" if any(p.suffix == ".mcap" for p in files) else "sqlite3"
        print(f"Files:             {', '.join(p.name for p in files)}")
        print(f"Storage id:        {storage}")
        print(f"Duration:          {(end - start) / 1e9 if reader.message_count else 0.0:.3f}s")
        print(f"Start:             {start / 1e9:.6f}")
        print(f"End:               {end / 1e9:.6f}")
        print(f"Messages:          {reader.message_count}")
        print("Topic information:")
        for conn in reader.connections:
            print(f"  Topic: {conn.topic} | Type: {conn.msgtype} | Count: {conn.msgcount} | "
                  f"Serialization Format: {conn.ext.serialization_format}")
    return 0


CLOCK_TOPIC, CLOCK_TYPE = "/clock", "rosgraph_msgs/msg/Clock"


def recorded_clock(connections):
    """The bag's recorded ``/clock`` connection (a lockstep plant's simulation time), or None."""
    return next((c for c in connections if c.topic == CLOCK_TOPIC and c.msgtype == CLOCK_TYPE), None)


def cmd_play(args) -> int:
    """Replay a bag at its recorded (receive-time) spacing, scaled by --rate. The clock, one only:

    * the bag has a recorded ``/clock`` (a lockstep run: the plant's simulation time, which every
      recorded header is stamped in): it is replayed as the clock, with --clock or without (with it,
      also when --topics leaves it out), and the player publishes none of its own;
    * else ``--clock [HZ]`` publishes the player's time (the bag's receive times, advancing at --rate)
      at HZ (40 Hz if not given), ``--clock-topics-all`` / ``--clock-topics T…`` before each replayed
      message (of those topics), as ``ros2 bag play`` does.

    ``ros2 bag play --clock`` (rosbag2 jazzy, since #1646) instead leaves the recorded ``/clock`` out and
    publishes the receive times: for a lockstep bag that is the recording's wall time (1.8e9 s) against
    headers in simulation time (0–T s); hydro keeps the simulation time and says so in one line."""
    if not args.rate > 0:
        print("error: --rate must be positive", file=sys.stderr)
        return 2
    try:
        reader = Reader(Path(args.bag))
        reader.open()
    except Exception as exc:
        print(f"error: {args.bag}: {exc}", file=sys.stderr)
        return 1
    wanted = set(args.topics or [])
    conns = [c for c in reader.connections if not wanted or c.topic in wanted]
    clock_on = {c.topic for c in conns} if args.clock_topics_all else set(args.clock_topics or [])
    bag_clock = recorded_clock(reader.connections)
    if (args.clock or clock_on) and bag_clock is not None:
        if bag_clock not in conns:
            conns.append(bag_clock)
        print(f"hydro bag play: the bag has its recorded {CLOCK_TOPIC} (simulation time): replaying it as the "
              "one clock, the player publishes none (ros2 bag play --clock would drop it and publish the "
              "recording's receive times, wall time)", flush=True)
        clock_hz, clock_on = 0.0, set()
    else:
        clock_hz = args.clock or 0.0
    rclpy.init()
    node = Node("hydro_bag_play", start_parameter_services=False)
    pubs = {c.id: node.create_publisher(import_type(c.msgtype), c.topic, playback_qos(c)) for c in conns}
    clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, 10) if clock_hz or clock_on else None

    def publish_clock(ns: int):
        c = Clock()
        c.clock.sec, c.clock.nanosec = divmod(int(ns), 1_000_000_000)
        clock_pub.publish(c)

    end = time.monotonic() + args.wait_matching
    while time.monotonic() < end and not all(p.get_subscription_count() for p in pubs.values()):
        rclpy.spin_once(node, timeout_sec=0.05)
    if args.wait_matching > 0 and all(p.get_subscription_count() for p in pubs.values()):
        settle = time.monotonic() + 0.5          # matching is per endpoint: let the readers' side finish
        while time.monotonic() < settle:
            rclpy.spin_once(node, timeout_sec=0.05)
    count = 0
    period = 1.0 / clock_hz if clock_hz else None
    try:
        while True:
            t0_bag, t0_wall, tick = None, time.monotonic(), None
            for conn, stamp, data in reader.messages(connections=conns):
                if t0_bag is None:
                    t0_bag = stamp
                    if period is not None:
                        publish_clock(t0_bag)                    # the starting time, then every period
                        tick = t0_wall + period
                due = t0_wall + (stamp - t0_bag) / 1e9 / args.rate
                while True:
                    now = time.monotonic()
                    if tick is not None and tick <= now < due:
                        publish_clock(t0_bag + (now - t0_wall) * args.rate * 1e9)
                        tick = max(tick + period, now)
                        continue
                    if now >= due:
                        break
                    rclpy.spin_once(node, timeout_sec=max(0.0, min(due - now, 0.05,
                                                                   tick - now if tick is not None else 0.05)))
                if conn.topic in clock_on:
                    publish_clock(stamp)
                pubs[conn.id].publish(data)
                count += 1
            if not args.loop:
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    if rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.2)      # let the last messages leave
    reader.close()
    node.destroy_node()
    rclpy.try_shutdown()
    print(f"played {count} messages", flush=True)
    return 0
