"""``hydro launch`` drives the lifecycle of the managed nodes it starts (hydro_common.lifecycle):
they start with ``autostart:=false``; :func:`bring_up` configures them all at once (their
calibrations run side by side), then activates the consumers and, last, the plants — so every
controller and reference source is active before the first state goes out. The calls are the
standard lifecycle services (lifecycle_msgs ChangeState / GetState), as ``ros2 lifecycle set``
and a launch file's ChangeState events make them."""
from __future__ import annotations

import time

MANAGED = {("hydro_sim", "plant_node"), ("hydro_control", "controller_node"), ("hydro_control", "trajectory_node"),
           ("hydro_control", "feedforward_node"), ("hydro_vision", "pbvs_node")}


def is_managed(node: dict) -> bool:
    """A scenario node that hydro launch brings up through its lifecycle: one of the managed
    executables whose scenario does not set ``autostart`` itself."""
    return (node.get("package"), node.get("executable")) in MANAGED and "autostart" not in (node.get("parameters") or {})


class _Node:
    def __init__(self, watcher, fqn: str, plant: bool, alive):
        from lifecycle_msgs.srv import ChangeState, GetState  # deferred: ROS only to run
        self.fqn, self.plant, self.alive = fqn, plant, alive
        self.change = watcher.create_client(ChangeState, f"{fqn}/change_state")
        self.get = watcher.create_client(GetState, f"{fqn}/get_state")

    def destroy(self, watcher):
        watcher.destroy_client(self.change)
        watcher.destroy_client(self.get)


def _spin_until(watcher, predicate, timeout: float, cancelled) -> bool:
    import rclpy  # deferred: ROS only to run
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end or cancelled():
            return False
        rclpy.spin_once(watcher, timeout_sec=0.05)
    return True


def bring_up(watcher, nodes, cancelled=lambda: False, timeout: float = 300.0) -> str | None:
    """``nodes``: (fully qualified name, is a plant, alive()) of each managed node. Configure all,
    activate the non-plants, then the plants; None, or the first reason it could not (a node that
    died or refused its configure: its log says why)."""
    from lifecycle_msgs.msg import Transition  # deferred: ROS only to run
    from lifecycle_msgs.srv import ChangeState, GetState  # deferred: ROS only to run
    managed = [_Node(watcher, *n) for n in nodes]
    try:
        for n in managed:
            # a first get_state answered: the request and the reply paths are matched (a request sent
            # the instant the service is discovered can be lost, so it is asked again every 2 s)
            answered = False
            while not answered:
                if not _spin_until(watcher, n.get.service_is_ready, timeout, lambda: cancelled() or not n.alive()):
                    return None if cancelled() else f"{n.fqn}: no lifecycle service (the node exited or hung)"
                future = n.get.call_async(GetState.Request())
                answered = _spin_until(watcher, future.done, 2.0, cancelled)
                if cancelled():
                    return None
                if not answered:
                    n.get.remove_pending_request(future)
        for transition, group in ((Transition.TRANSITION_CONFIGURE, managed),
                                  (Transition.TRANSITION_ACTIVATE, [n for n in managed if not n.plant]),
                                  (Transition.TRANSITION_ACTIVATE, [n for n in managed if n.plant])):
            futures = [(n, n.change.call_async(ChangeState.Request(transition=Transition(id=transition))))
                       for n in group]
            done = lambda: all(f.done() for _, f in futures) or not all(n.alive() for n, _ in futures)  # noqa: E731
            if not _spin_until(watcher, done, timeout, cancelled):
                return None if cancelled() else f"the lifecycle transitions took longer than {timeout:g} s"
            what = "configure" if transition == Transition.TRANSITION_CONFIGURE else "activate"
            for n, f in futures:
                if not n.alive():
                    return f"{n.fqn} exited during its {what}"
                if not f.result().success:
                    return f"{n.fqn}: {what} failed"
        return None
    finally:
        for n in managed:
            n.destroy(watcher)
