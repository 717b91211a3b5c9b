"""Experiments that need more than the controllers — the PBVS runs of seed 003 (camera, vision,
planner, controller and plant): ``hydro experiment pbvs-wc1 | pbvs-wc2 | pbvs-closed-loop``, the same
module contract as :mod:`hydro_control.experiments` (``NAME``, ``DESCRIPTION``, ``run``). No rclpy."""
from __future__ import annotations

from hydro_control.experiments import available as _discover


def available() -> dict:
    """NAME → module of every experiment in this package."""
    return _discover(__name__, __path__)
