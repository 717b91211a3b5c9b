"""Experiments that need more than the controllers — the PBVS runs of seed 003 (camera, vision,
planner, controller and plant): ``hydro experiment pbvs-wc1 | pbvs-wc2 | pbvs-closed-loop``, the same
module contract as :mod:`hydro_control.experiments` (``NAME``, ``DESCRIPTION``, ``run``). No rclpy."""
from __future__ import annotations

import importlib
import pkgutil


def available() -> dict:
    """NAME → module of every experiment in this package."""
    found = {}
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "NAME") and hasattr(module, "run"):
            found[module.NAME] = module
    return found
