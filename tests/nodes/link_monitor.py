"""Test-only (tests/test_two_hosts.py): on the plant's host, record the arrival time (CLOCK_MONOTONIC,
the same clock in every network namespace) of every valve_command and, per hydraulics/state, the
largest |spool|; on SIGINT write them as JSON to the path given.

A command's arrival is the middleware's reception time (its message info), not the time its callback
ran: a callback lags a loaded machine (by > 100 ms beside a second pytest worker, so commands received
before a link cut were counted inside it); the wall-clock reception time is mapped to CLOCK_MONOTONIC
by the offset between the two clocks read in the callback."""
import json
import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import HYDRAULICS
from hydro_common.node import spin_node


def main():
    out = sys.argv[1]
    rclpy.init(args=sys.argv[2:])
    node = Node("link_monitor")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    commands, states = [], []
    def on_command(_msg, info):
        offset = time.time() - time.monotonic()
        commands.append(info["received_timestamp"] * 1e-9 - offset)

    node.create_subscription(Float64MultiArray, "valve_command", on_command, qos)

    raw_states = []

    def on_state(raw):               # serialized: the arrival time costs µs, decoded at the end (a
        raw_states.append((time.monotonic(), raw))   # decoding callback lagged a loaded CI machine by > 0.5 s)
        if len(raw_states) == 200:   # the test cuts the link only once it sees this
            print("states arriving", flush=True)

    node.create_subscription(Float64MultiArray, "hydraulics/state", on_state, qos, raw=True)
    print("monitoring", flush=True)
    try:
        # until SIGINT (rclpy's handler shuts the context down); single: the EventsExecutor passes
        # no message info to a callback
        spin_node(node, kind="single")
    except KeyboardInterrupt:
        pass
    finally:
        from rclpy.serialization import deserialize_message
        for arrived, raw in raw_states:
            (step, _), values = HYDRAULICS.read(deserialize_message(raw, Float64MultiArray))
            states.append((arrived, step, float(np.abs(HYDRAULICS.rows_by_name(values)["spool"]).max())))
        with open(out, "w") as f:
            json.dump({"commands": commands, "states": states}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
