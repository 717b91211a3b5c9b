"""``hydro view`` live (``ros2 run hydro_bringup view_node``): the web view of a running machine.

Parameters: ``robot`` (config/robots name; '' = found from ``robot_description`` or the names in
the first ``joint_states``), ``host`` (default 127.0.0.1), ``port`` (8080; 0 = any free one),
``window`` (s of history in the charts, default 5), ``rate`` (page updates per second, default 30).

It never slows the control loop down: it is its own process, its readers are best-effort with a
history of one (a reliable writer does not wait for them, and nothing queues for the view), and no
executor serves them — once per page update it takes the newest ``joint_states``,
``hydraulics/state``, ``reference`` and ``valve_command`` that arrived (so it samples the run at
the screen rate; in between, messages are overwritten unread).
"""
from __future__ import annotations

import re
import sys
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from hydro_common.errors import ModelError
from hydro_common.layout import HYDRAULICS, REFERENCE, VALVE_COMMAND, LayoutError
from hydro_common.node import PolledSubscription, as_float, as_int, declare, run_node, spin_node

from .scene import robot_for_joints, scene_for
from .timeline import LiveTimeline
from .view import View


class ViewNode(Node):
    def __init__(self):
        super().__init__("hydro_view")
        self.robot = declare(self, "robot", "", "config/robots name ('' = from robot_description or joint names)")
        self.host = declare(self, "host", "127.0.0.1", "address the page is served on")
        self.port = declare(self, "port", 8080, "TCP port of the page (0 = any free one)", check=as_int(0))
        self.window = declare(self, "window", 5.0, "seconds of history in the charts", check=as_float(0.1))
        self.rate = declare(self, "rate", 30.0, "page updates per second", check=as_float(1.0, 120.0))
        latest = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.subs = {
            "joint_states": PolledSubscription(self, JointState, "joint_states", latest),
            "hydraulics": PolledSubscription(self, Float64MultiArray, "hydraulics/state", latest),
            "reference": PolledSubscription(self, Float64MultiArray, "reference", latest),
            "valve_command": PolledSubscription(self, Float64MultiArray, "valve_command", latest),
            "robot_description": PolledSubscription(self, String, "robot_description", latched),
        }
        self.view = None
        self.timeline = None
        self.values = {}
        self.urdf_robot = None

    def newest(self, key):
        msgs, _ = self.subs[key].take(newest_only=True)
        return msgs[-1] if msgs else None

    def start_view(self, robot: str) -> None:
        scene = scene_for(robot)
        self.view = View(scene, host=self.host, port=self.port, window=self.window, title=f"live · {robot}")
        self.timeline = LiveTimeline(scene.joint_names, scene.actuator_names,
                                     capacity=int(2 * self.window * self.rate) + 2)
        print(f"hydro view: http://{self.host}:{self.view.port}/  (live, {robot}; Ctrl-C to stop)", flush=True)

    def poll(self) -> None:
        """One page update: take the newest messages and draw them."""
        desc = self.newest("robot_description")
        if desc is not None and self.urdf_robot is None:
            m = re.search(r"<robot\s+name\s*=\s*\"([^\"]+)\"", desc.data)
            self.urdf_robot = m.group(1) if m else None
        js = self.newest("joint_states")
        if self.view is None:
            robot = self.robot or self.urdf_robot
            if not robot and js is not None:
                robot = robot_for_joints(list(js.name))
            if not robot:
                return
            self.start_view(robot)
        scene = self.view.scene
        for key, layout, field in (("hydraulics", HYDRAULICS, None), ("reference", REFERENCE, "q_d"),
                                   ("valve_command", VALVE_COMMAND, "u")):
            msg = self.newest(key)
            if msg is None:
                continue
            try:
                size = len(scene.joint_names) if key == "reference" else len(scene.actuator_names)
                _, values = layout.read(msg, size)
            except LayoutError as exc:
                self.get_logger().warning(f"{key} ignored: {exc}", throttle_duration_sec=1.0)
                continue
            if key == "hydraulics":
                self.values.update(p_a=values[0], p_b=values[1], spool=values[2], length=values[3])
            else:
                self.values[field] = values[0] if key == "reference" else values
        if js is None or len(js.position) != len(scene.joint_names):
            return
        t = js.header.stamp.sec + js.header.stamp.nanosec * 1e-9
        self.timeline.append(t, q=np.array(js.position, dtype=float), **self.values)
        snap = self.timeline.snapshot()
        self.view.show(snap, len(snap) - 1)

    def loop(self, executor) -> int:
        period = 1.0 / self.rate
        try:
            while True:
                start = time.monotonic()
                executor.spin_once(timeout_sec=0.0)
                self.poll()
                time.sleep(max(0.0, period - (time.monotonic() - start)))
        finally:
            for sub in self.subs.values():
                sub.destroy()
            if self.view is not None:
                self.view.close()


def main(args=None) -> int:
    def spin(node):
        try:
            return spin_node(node, loop=node.loop)
        except ModelError as exc:
            node.get_logger().error(f"cannot show the robot: {exc}")
            return 2
    return run_node(ViewNode, "hydro_view", args, spin=spin)


if __name__ == "__main__":
    sys.exit(main())
