"""Experiments of the seeds' control chapters (``hydro experiment NAME [--out DIR] [--short]``).

Each module here defines ``NAME`` (the command-line name), ``DESCRIPTION`` and
``run(out: pathlib.Path, short: bool) -> list[dict]``, which writes ``out/metrics.json`` (one object
per run: controller, trajectory, iae, rms, max_error, rho, saturation_fraction, wall_time), a
markdown table with the seed's numbers beside ours and PNG plots, and returns the runs. No rclpy.
"""
from __future__ import annotations

import importlib
import pkgutil
import sys


def available(package: str = __name__, path=None) -> dict:
    """NAME → module of every experiment in ``package`` (default this one; hydro_studies.experiments
    holds the ones that need vision too)."""
    found = {}
    for info in pkgutil.iter_modules(__path__ if path is None else path):
        module = importlib.import_module(f"{package}.{info.name}")
        if hasattr(module, "NAME") and hasattr(module, "run"):
            found[module.NAME] = module
    return found


def progress(i: int, n: int, label: str, started: float | None = None) -> None:
    """Progress on stderr: run i of n, ``label`` the run, the ETA from ``started`` (perf_counter) —
    a bar on a terminal, one line per run otherwise (a log, CI)."""
    import time
    eta = ""
    if started is not None and i > 0:
        left = (time.perf_counter() - started) / i * (n - i)
        eta = f" ETA {int(left // 60)}:{int(left % 60):02d}"
    if sys.stderr.isatty():
        bar = "#" * int(30 * i / n)
        sys.stderr.write(f"\r[{bar:30s}] {i}/{n}{eta} {label[:50]:50s}")
        if i == n:
            sys.stderr.write("\n")
    elif i < n:
        sys.stderr.write(f"run {i + 1}/{n}{eta}: {label}\n")
    sys.stderr.flush()
