"""The one input validator of mdslip_core: a value is refused with a ValueError that names
the field and its allowed range, never silently changed."""
from __future__ import annotations

import dataclasses
import math
import warnings
from contextlib import contextmanager

import numpy as np


def interval(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> str:
    """``[lo, hi]`` with open ends where ``lo_open`` / ``hi_open`` or at infinity."""
    left = "(" if lo_open or lo == -math.inf else "["
    right = ")" if hi_open or hi == math.inf else "]"
    return f"{left}{lo}, {hi}{right}"


def check_finite(name: str, value, lo: float = -math.inf, hi: float = math.inf,
                 lo_open: bool = False, hi_open: bool = False) -> float:
    """``value`` as a float if it is a finite real in the range, else ValueError."""
    rng = interval(lo, hi, lo_open, hi_open)
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a real number in {rng}, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number in {rng}, got {value!r}") from None
    if (not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo)
            or (hi_open and v == hi)):
        raise ValueError(f"{name} must be finite and in {rng}, got {value!r}")
    return v


def check_array(name: str, value, lo: float = -math.inf, hi: float = math.inf,
                lo_open: bool = False, hi_open: bool = False) -> np.ndarray:
    """``value`` as a float array if every element is a finite real in the range."""
    rng = interval(lo, hi, lo_open, hi_open)
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real numbers in {rng}, got {value!r}") from None
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(a) | (a < lo) | (a > hi)
        if lo_open:
            bad |= a == lo
        if hi_open:
            bad |= a == hi
    if np.any(bad):
        first = a[bad].ravel()[0].item()
        raise ValueError(f"{name} must be in {rng} (finite), got {first!r}")
    return a


def all_finite(*values) -> bool:
    """True if every number in ``values`` (floats, arrays, dicts, tuples, None skipped)
    is finite."""
    for v in values:
        if v is None:
            continue
        if isinstance(v, float):  # the common case, without a numpy round trip
            if not math.isfinite(v):
                return False
        elif isinstance(v, dict):
            if not all_finite(*v.values()):
                return False
        elif dataclasses.is_dataclass(v) and not isinstance(v, type):
            if not all_finite(*(getattr(v, f.name) for f in dataclasses.fields(v))):
                return False
        elif isinstance(v, (tuple, list)) and not hasattr(v, "dtype"):
            if not all_finite(*v):
                return False
        else:
            try:
                a = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                continue
            if not np.all(np.isfinite(a)):
                return False
    return True


@contextmanager
def quiet():
    """No floating-point RuntimeWarning leaves a public entry that returns normally:
    overflow / invalid results are caught by the entry's finiteness checks instead."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield
