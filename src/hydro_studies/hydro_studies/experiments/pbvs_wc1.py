"""hydro experiment pbvs-wc1 — seed 003 §5.3 working condition I (eq. 49): a circle for 10 s, then
at rest, as printed (the target jumps 70.7 mm at 10 s, hydro_dynamics.target_motion) and as the
text reads it (``wc1_continuous``); both planners, with and without the calibration errors."""
from __future__ import annotations

import pathlib

from .pbvs_planners import run_conditions

NAME = "pbvs-wc1"
DESCRIPTION = "seed 003 §5.3 working condition I: B-spline PBVS planner vs eq.-48 baseline"
SEED = {("wc1", "bspline"): ("≈ 30", "±500"), ("wc1", "baseline"): ("≈ 30", "> 4000"),
        ("wc1_continuous", "bspline"): ("≈ 30", "±500"), ("wc1_continuous", "baseline"): ("≈ 30", "> 4000")}


def run(out: pathlib.Path, short: bool = False) -> list[dict]:
    return run_conditions(NAME, pathlib.Path(out), ("wc1", "wc1_continuous"), 20.0, lambda m, d: 10.0, short, SEED)
