"""Validators of command-line values: ``type=`` callables for argparse.

Each returns the parsed value or raises :class:`argparse.ArgumentTypeError` saying what was
expected, so a bad value ends as one ``error:`` line and exit status 2 (the parser's
:meth:`~app.cli.OneLineParser.error`) before any work starts. NaN, infinities (unless
allowed), text and out-of-range numbers are refused here, not deep inside a kernel.
"""

from __future__ import annotations

import argparse
import math

from app.core.settings_fields import MAX_PIXELS_PER_SIDE


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def float_in(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False,
             unit: str = ""):
    """A float in [lo, hi] (``lo_open``/``hi_open``: that end excluded); NaN always refused.

    ``hi = math.inf`` with ``hi_open=False`` accepts ``inf`` itself (e.g. ``--accel inf``).
    """
    left, right = "(" if lo_open else "[", ")" if hi_open else "]"
    span = f"{left}{lo:g}, {hi:g}{right}" + (f" {unit}" if unit else "")

    def parse(text: str) -> float:
        value = _float(text)
        low_ok = value > lo if lo_open else value >= lo
        high_ok = value < hi if hi_open else value <= hi
        if math.isnan(value) or not (low_ok and high_ok):
            raise argparse.ArgumentTypeError(f"expected a number in {span}, got {text!r}")
        return value

    parse.__name__ = f"number in {span}"  # argparse names the type in some messages
    return parse


def finite_float(text: str) -> float:
    """Any finite float (rotations, offsets)."""
    value = _float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite float > 0 (exposures, budgets)."""
    return float_in(0.0, math.inf, lo_open=True, hi_open=True)(text)


def int_in(lo: int, hi: int):
    """A whole number in lo..hi (both included)."""

    def parse(text: str) -> int:
        value = _int(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected a whole number in {lo}..{hi}, got {text!r}")
        return value

    parse.__name__ = f"whole number in {lo}..{hi}"
    return parse


#: largest image side a render takes (pixels): the settings schema's; the memory estimate bounds the area
MAX_PIXELS_SIDE = MAX_PIXELS_PER_SIDE
#: largest seed numpy's generators take from the CLI (a 63-bit int)
MAX_SEED = (1 << 63) - 1

positive_int = int_in(1, 1 << 31)
pixels = int_in(1, MAX_PIXELS_SIDE)
seed = int_in(0, MAX_SEED)
