"""Test-only (tests/test_two_hosts.py): on the plant's host, record the arrival time (CLOCK_MONOTONIC,
the same clock in every network namespace) of every valve_command and, per hydraulics/state, the
largest |spool|; on SIGINT write them as JSON to the path given."""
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
    node.create_subscription(Float64MultiArray, "valve_command", lambda m: commands.append(time.monotonic()), qos)

    raw_states = []

    def on_state(raw):               # serialized: the arrival time costs µs, decoded at the end (a
        raw_states.append((time.monotonic(), raw))   # decoding callback lagged a loaded CI machine by > 0.5 s)
        if len(raw_states) == 200:   # the test cuts the link only once it sees this
            print("states arriving", flush=True)

    node.create_subscription(Float64MultiArray, "hydraulics/state", on_state, qos, raw=True)
    print("monitoring", flush=True)
    try:
        spin_node(node)                  # until SIGINT (rclpy's handler shuts the context down)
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
