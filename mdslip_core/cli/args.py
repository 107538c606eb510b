"""Shared argparse pieces of the ``mdslip`` subcommands: the help formatter and range-checked
argument types (a bad value is a one-line usage error naming the range)."""
from __future__ import annotations

import argparse
import math


class Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Help with defaults shown and descriptions kept as written."""


def bounded(kind, lo, hi=math.inf):
    """Argument type: ``kind(text)`` in [lo, hi] (finite for floats)."""
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {kind.__name__}, got {text!r}") from None
        if not (lo <= v <= hi) or (kind is float and not math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"must be in [{lo}, {hi}], got {text}")
        return v
    return parse
