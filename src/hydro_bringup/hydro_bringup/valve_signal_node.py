"""valve_signal_node — open-loop valve test signals (step, sine, square, chirp) for system tests and
identification. Answers every stamped ``hydraulics/state`` with a ``valve_command`` stamped with the
same step (so it drives a lockstep plant), volts(t) = offset + amplitude·s(t − start_time).

Parameters: ``signal`` (step | sine | square | chirp), ``amplitude`` and ``offset`` (V, one value per
actuator, or a single value for all), ``frequency`` (Hz; chirp: start frequency), ``frequency_end``
(chirp), ``duration`` (chirp sweep length, s), ``start_time`` (s).
"""
from __future__ import annotations

import math
import sys

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from hydro_common.layout import HYDRAULICS, VALVE_COMMAND, LayoutError
from hydro_common.node import Health, array_message, as_float, as_floats, declare, one_of, run_node


def signal_value(kind, t, frequency, frequency_end=None, duration=1.0):
    if t < 0:
        return 0.0
    if kind == "step":
        return 1.0
    if kind == "sine":
        return math.sin(2 * math.pi * frequency * t)
    if kind == "square":
        return 1.0 if math.sin(2 * math.pi * frequency * t) >= 0 else -1.0
    if kind == "chirp":
        f1 = frequency if frequency_end is None else frequency_end
        tt = min(t, duration)
        return math.sin(2 * math.pi * (frequency * tt + 0.5 * (f1 - frequency) / duration * tt * tt))
    raise ValueError(f"unknown signal {kind!r} (step, sine, square, chirp)")


class ValveSignalNode(Node):
    def __init__(self):
        super().__init__("valve_signal")
        self.kind = declare(self, "signal", "sine", "step | sine | square | chirp (start only)",
                            check=one_of("step", "sine", "square", "chirp"))
        self.amplitude = np.array(declare(self, "amplitude", [1.0], "V, one per actuator or one for all (start only)",
                                          check=as_floats(allow_empty=False)))
        self.offset = np.array(declare(self, "offset", [0.0], "V, one per actuator or one for all (start only)",
                                       check=as_floats(allow_empty=False)))
        self.frequency = declare(self, "frequency", 0.5, "Hz; chirp: start frequency (start only)",
                                 check=as_float(0.0, strict=False))
        self.frequency_end = declare(self, "frequency_end", 5.0, "Hz, chirp end frequency (start only)",
                                     check=as_float(0.0, strict=False))
        self.sweep = declare(self, "duration", 10.0, "s, chirp sweep length (start only)", check=as_float(0.0))
        self.start_time = declare(self, "start_time", 0.0, "s, the signal starts (start only)",
                                  check=as_float(0.0, strict=False))
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.health = Health(self)
        self.pub = self.health.publisher(Float64MultiArray, "valve_command", qos)
        self.create_subscription(Float64MultiArray, "hydraulics/state", self._on_state, qos)
        self.msg = None

    def _on_state(self, state):
        try:
            (step, t), values = HYDRAULICS.read(state)
            n = values.shape[1]
        except LayoutError as exc:
            self.health.count("hydraulics/state rejected", str(exc))
            return
        for name, arr in (("amplitude", self.amplitude), ("offset", self.offset)):
            if arr.size not in (1, n):
                self.get_logger().error(f"parameter '{name}' needs 1 or {n} values, has {arr.size}",
                                        throttle_duration_sec=5.0)
                return
        s = signal_value(self.kind, t - self.start_time, self.frequency, self.frequency_end, self.sweep)
        volts = np.broadcast_to(self.offset, n) + np.broadcast_to(self.amplitude, n) * s
        self.msg = array_message(VALVE_COMMAND, volts, stamp=(step, t), msg=self.msg)
        self.pub.publish(self.msg)


def main(args=None):
    return run_node(ValveSignalNode, "valve_signal", args)


if __name__ == "__main__":
    sys.exit(main())
