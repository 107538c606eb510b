"""The one input validator of mdslip_core: a value is refused with a ValueError that names
the field and its allowed range, never silently changed."""
from __future__ import annotations

import math


def interval(lo: float, hi: float, lo_open: bool = False) -> str:
    """``[lo, hi]`` with open ends where ``lo_open`` or at infinity."""
    left = "(" if lo_open or lo == -math.inf else "["
    right = ")" if hi == math.inf else "]"
    return f"{left}{lo}, {hi}{right}"


def check_finite(name: str, value, lo: float = -math.inf, hi: float = math.inf,
                 lo_open: bool = False) -> float:
    """``value`` as a float if it is a finite real in the range, else ValueError."""
    rng = interval(lo, hi, lo_open)
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a real number in {rng}, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number in {rng}, got {value!r}") from None
    if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
        raise ValueError(f"{name} must be finite and in {rng}, got {value!r}")
    return v
