"""Validated number types for the command line: an argparse error names the flag, the value and the range.

``type=number(0.0, 3600.0, lo_open=True)`` turns ``--duration nan`` into ``argument --duration: nan is not a
finite number in (0, 3600]``, before anything runs.
"""

import argparse
import math

__all__ = ["number", "integer"]


def _span(lo, hi, lo_open):
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"


def number(lo, hi, lo_open=False):
    """An argparse type: a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""

    def parse(text):
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a number") from None
        ok = math.isfinite(x) and (x > lo if lo_open else x >= lo) and x <= hi
        if not ok:
            raise argparse.ArgumentTypeError(f"{text[:40]} is not a finite number in {_span(lo, hi, lo_open)}")
        return x

    parse.__name__ = "number"
    return parse


def integer(lo, hi):
    """An argparse type: a whole number in ``[lo, hi]``."""

    def parse(text):
        try:
            x = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a whole number") from None
        if not lo <= x <= hi:
            raise argparse.ArgumentTypeError(f"{x} is outside {lo}..{hi}")
        return x

    parse.__name__ = "integer"
    return parse
