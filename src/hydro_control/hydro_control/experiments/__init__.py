"""Experiments of the seeds' control chapters (``hydro experiment NAME [--out DIR] [--short]``).

Each module here defines ``NAME`` (the command-line name), ``DESCRIPTION`` and
``run(out: pathlib.Path, short: bool) -> list[dict]``, which writes ``out/metrics.json`` (one object
per run: controller, trajectory, iae, rms, max_error, rho, saturation_fraction, wall_time), a
markdown table with the seed's numbers beside ours and PNG plots, and returns the runs. No rclpy.
"""
from __future__ import annotations

import importlib
import pathlib
import pkgutil
import sys
import time

import numpy as np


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


def write_series(path, log: dict) -> None:
    """A run's time series (the arrays of a hydro_control.runner.RunLog, or any dict of arrays with
    a ``t``) as CSV beside an experiment's metrics.json: t, then <name>_<column> per array."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t = np.asarray(log["t"], dtype=float)
    header, cols = ["t"], [t[:, None]]
    for name, values in log.items():
        a = np.asarray(values)
        if name == "t" or a.dtype.kind not in "fiub" or a.shape[:1] != t.shape:
            continue
        a = a.reshape(len(t), -1).astype(float)
        header += [name] if a.shape[1] == 1 else [f"{name}_{i + 1}" for i in range(a.shape[1])]
        cols.append(a)
    np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(header), comments="", fmt="%.9g")
