"""Load disturbances a plant can be given by name (the plant node's ``disturbance`` parameter, the
experiments' RunSpec): ``make_disturbance(name, plant)`` → a callable ``d(plant)`` that sets the
plant's external load for the step starting at ``plant.t`` (called before every step). No rclpy.

* ``milling`` — the thesis' ch. 6 end-milling force along the ``surface`` machining path, on the
  platform (hydro_dynamics.milling.MillingLoad: equivalent axial leg forces).
"""
from __future__ import annotations

from hydro_common.errors import ModelError
from hydro_dynamics.milling import MillingLoad

DISTURBANCES = ("milling",)


def make_disturbance(name: str | None, plant):
    """The disturbance ``name`` for ``plant`` (None or '' → None)."""
    if not name:
        return None
    if name == "milling":
        if not hasattr(plant, "platform"):
            raise ModelError("disturbance 'milling' acts on the parallel platform (a PlatformPlant); "
                             f"got {type(plant).__name__}")
        return MillingLoad(plant.platform)
    raise ModelError(f"unknown disturbance {name!r} (one of {', '.join(DISTURBANCES)})")
