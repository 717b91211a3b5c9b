"""argparse types of command-line numbers with a unit (no rclpy; for ``hydro``, ``hydro-size``,
``hydro-study``): :func:`quantity` reads a number and refuses a magnitude outside its plausible range
with one line that says the unit and the range (``argument --timeout: -5 s is implausible: give a
number in (0, 3600] s``), where a bare ``float`` took anything (``--timeout -5`` waited for ever)."""
from __future__ import annotations

import argparse
import math


#: the "units" of plain numbers, which the messages do not repeat after the value
DIMENSIONLESS = {"number", "count", "fraction", "times"}


def _bounds(lo, hi, open_lo: bool) -> str:
    left = "(" if open_lo or lo is None else "["
    return f"{left}{'-∞' if lo is None else f'{lo:g}'}, {'∞' if hi is None else f'{hi:g}'}]"


def quantity(unit: str, lo: float | None = None, hi: float | None = None, *, open_lo: bool = False,
             integer: bool = False):
    """An argparse ``type``: a finite number (an integer with ``integer``) in [lo, hi] (``open_lo``:
    (lo, hi]) of ``unit`` (``s``, ``Hz``, ``count``, …); its ``unit`` attribute names the unit."""
    kind = "an integer" if integer else "a number"
    shown = "" if unit in DIMENSIONLESS else f" {unit}"

    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {kind}" + (f" ({unit})" if shown else "")) from None
        if (not math.isfinite(value) or (lo is not None and (value <= lo if open_lo else value < lo))
                or (hi is not None and value > hi)):
            raise argparse.ArgumentTypeError(f"{text}{shown} is implausible: give {kind} in "
                                             f"{_bounds(lo, hi, open_lo)}{shown}")
        return value
    parse.unit = unit
    parse.__name__ = f"quantity_{unit}"
    return parse
