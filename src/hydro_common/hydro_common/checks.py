"""Checks of parameter values (no rclpy): each ``check(value)`` returns the converted value or raises
ValueError with the reason, for :func:`hydro_common.parameters.declare` and the nodes' run-time sets."""
from __future__ import annotations

import numpy as np


def as_float(lo: float | None = None, hi: float | None = None, strict: bool = True):
    """A check: a finite number, > lo (``strict``) or ≥ lo, and ≤ hi."""
    def check(value):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError("must be a number")
        x = float(value)
        if not np.isfinite(x):
            raise ValueError("must be finite")
        if lo is not None and (x <= lo if strict else x < lo):
            raise ValueError(f"must be {'>' if strict else '≥'} {lo:g}")
        if hi is not None and x > hi:
            raise ValueError(f"must be ≤ {hi:g}")
        return x
    return check


def as_int(lo: int = 0):
    def check(value):
        if isinstance(value, bool) or not isinstance(value, int) or value < lo:
            raise ValueError(f"must be an integer ≥ {lo}")
        return int(value)
    return check


def as_bool():
    """A check: true or false (not 0/1 or a string: ``paused:=1`` is refused, not read as true)."""
    def check(value):
        if not isinstance(value, bool):
            raise ValueError("must be true or false")
        return value
    return check


def one_of(*choices):
    def check(value):
        if value not in choices:
            raise ValueError(f"must be one of {', '.join(repr(c) for c in choices)}")
        return value
    return check


def as_floats(size: int | None = None, allow_empty: bool = True):
    """A check: a list of finite numbers (of ``size`` entries, or empty if ``allow_empty``)."""
    def check(value):
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
            raise ValueError("must be a list of numbers")
        if len(value) == 0 and allow_empty:
            return []
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            raise ValueError("must be a list of numbers")
        arr = [float(v) for v in value]
        if not all(np.isfinite(arr)):
            raise ValueError("every value must be finite")
        if size is not None and len(arr) != size:
            raise ValueError(f"needs {size} values, got {len(arr)}")
        return arr
    return check
