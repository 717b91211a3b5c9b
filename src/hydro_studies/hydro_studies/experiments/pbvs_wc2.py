"""hydro experiment pbvs-wc2 — seed 003 §5.3 working condition II (eq. 50): the circle for 20 s with a
positioning noise |n(t)| ≤ 1 mm; both planners, with and without the calibration errors."""
from __future__ import annotations

import pathlib

from .pbvs_planners import run_conditions

NAME = "pbvs-wc2"
DESCRIPTION = "seed 003 §5.3 working condition II (noisy target): B-spline PBVS planner vs eq.-48 baseline"
SEED = {("wc2", "bspline"): ("≈ 30", "±500"), ("wc2", "baseline"): ("≈ 30", "> 200000")}


def run(out: pathlib.Path, short: bool = False) -> list[dict]:
    return run_conditions(NAME, pathlib.Path(out), ("wc2",), 20.0, lambda m, d: d, short, SEED)
