"""feedforward_node — thin rclpy adapter around :class:`hydro_dynamics.feedforward.Feedforward`.

Subscribes ``reference`` (stamped Float64MultiArray, rows q_d, q̇_d, q̈_d[, q⃛_d] × joints), publishes
``feedforward`` (rows τ_ff, F_ff × joints) stamped with the reference's (step, time), so a controller
combines the feedforward of the step it computes (docs/topics.md). Parameters: ``robot``, ``reference_topic``,
``feedforward_topic``, ``method`` (nerm | lagrange). Malformed references are rejected with a
logged reason and nothing is published for them; so is a reference whose result is not finite
(e.g. q̇ = 1e200 overflows the inverse dynamics). Rejections are counted on ``/diagnostics``. A managed node (hydro_common.lifecycle): configure
loads the model, only an active node answers references.
"""
from __future__ import annotations

import sys

from std_msgs.msg import Float64MultiArray

from hydro_common.layout import FEEDFORWARD, REFERENCE, LayoutError
from hydro_common.lifecycle import ManagedNode
from hydro_common.node import Health, array_message, declare, one_of, output_qos, run_node
from hydro_dynamics.feedforward import load_feedforward


class FeedforwardNode(ManagedNode):
    NAME = "feedforward"

    def configure(self):
        robot_name = declare(self, "robot", "hdhsm7", "config/robots name or YAML path (start only)")
        method = declare(self, "method", "nerm", "nerm | lagrange (start only)", check=one_of("nerm", "lagrange"))
        ref_topic = declare(self, "reference_topic", "reference", "input topic (start only)")
        ff_topic = declare(self, "feedforward_topic", "feedforward", "output topic (start only)")
        self.feedforward = load_feedforward(robot_name, method)
        self.nq = self.feedforward.nq
        self._msg = None
        self.health = Health(self)
        self.publisher = self.health.publisher(Float64MultiArray, ff_topic, output_qos())
        self.subscription = self.create_subscription(Float64MultiArray, ref_topic, self._on_reference, 100)
        self.rejected = 0
        self.get_logger().info(f"robot {robot_name} ({self.nq} joints, {method}): "
                               f"{ref_topic} -> {ff_topic}")

    def _on_reference(self, msg: Float64MultiArray):
        if not self.active:
            return
        try:
            stamp, reference = REFERENCE.read(msg, self.nq)
            result = self.feedforward.compute(reference)
        except (LayoutError, ValueError) as exc:
            self.rejected += 1
            self.health.count("reference rejected", str(exc))
            return
        self._msg = array_message(FEEDFORWARD, result, stamp=stamp, msg=self._msg)
        if not self.publisher.publish(self._msg):       # e.g. q̇ = 1e200: RNEA overflows to inf/NaN
            self.rejected += 1


def main(args=None):
    return run_node(FeedforwardNode, "feedforward", args)


if __name__ == "__main__":
    sys.exit(main())
