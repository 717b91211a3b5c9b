"""Plots (studies, experiments, reports): matplotlib with the file-only Agg backend (no display on these
machines), imported only when a figure is written."""
from __future__ import annotations


def pyplot():
    """matplotlib.pyplot on the Agg backend, imported only when a figure is written."""
    import matplotlib                 # deferred: matplotlib (slow to import), only for a figure
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt   # deferred: after the backend is chosen
    return plt
