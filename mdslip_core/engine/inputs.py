"""Argument validation and broadcasting shared by the engine's Python wrappers.

Every wrapper (:mod:`.api`, :mod:`.ode`) refuses a bad value with a ValueError that names
the argument and its allowed range, never silently changing it.  A range is
``(lo, hi, lo_open, text)``; ``text`` is the allowed range in words for the message.
Units: dimensionless (paper Table 1).  Bit-identity contract: a value that passes is
handed on as the same float64 bits (no clipping, no rounding), so the kernels see the
caller's inputs exactly.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from mdslip_core import limits as L

FINITE = (-math.inf, math.inf, False, "finite")
POSITIVE = (0.0, math.inf, True, "finite and > 0")
NONNEGATIVE = (0.0, math.inf, False, "finite and >= 0")
ANGLE = (-math.pi / 2, math.pi / 2, False, f"finite and in [{-math.pi / 2}, {math.pi / 2}] rad")


def _bounded(text, lo, hi):
    return (lo, hi, False, f"{text} (valid: [{lo:g}, {hi:g}])")


# The scalar models' ranges (:mod:`mdslip_core.limits`: APEX_*_RANGE, K_RANGE, C_RANGE,
# TD_*_RANGE, control bounds), so the engine refuses what they refuse: outside them a
# compiled stride can overflow or never end (z = 1e308 with k = 1e22 hung a kernel).
APEX_Z = _bounded("finite", *L.APEX_Z_RANGE)
APEX_YDOT = _bounded("finite and in [0, inf)", *L.APEX_YDOT_RANGE)
APEX_Y = _bounded("finite", *L.APEX_Y_RANGE)
STIFFNESS = _bounded("finite and > 0", *L.K_RANGE)
DAMPING = _bounded("finite and >= 0", *L.C_RANGE)
LEG_R = _bounded("finite and > 0", *L.TD_R_RANGE)
RATE = _bounded("finite", *L.TD_RATE_RANGE)
C0_RANGE, C1_RANGE = _bounded("finite", *L.C0_RANGE), _bounded("finite", *L.C1_RANGE)
ALPHA = _bounded("finite", *L.ALPHA_RANGE)

#: ``ok`` of every result type: True where the failure code is 0 (``Failure.NONE``)
OK = property(lambda self: self.failure == 0, doc="True where ``failure == 0``.")


def check_array(name, value, rng):
    """``value`` as a float64 array with every entry in ``rng``, else ValueError (which
    names the first bad entry and, for arrays, its index)."""
    lo, hi, lo_open, text = rng
    if isinstance(value, (bool, np.bool_)) or (
            isinstance(value, np.ndarray) and value.dtype == np.bool_):
        raise ValueError(f"{name} must be real number(s) ({text}), got {value!r}")
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real number(s) ({text}), got {value!r}") from None
    bad = ~np.isfinite(a) | (a < lo) | (a > hi)
    if lo_open:
        bad |= a == lo
    if np.any(bad):
        first = float(a[bad].flat[0])
        where = f" (at index {np.argwhere(bad)[0].tolist()})" if a.ndim else ""
        raise ValueError(f"{name} must be {text}, got {first!r}{where}")
    return a


def check_real(name, value, rng, caller, batch):
    """One real number in ``rng`` as a float (fast path for floats); arrays are refused
    with a message pointing from ``caller`` to ``batch``."""
    lo, hi, lo_open, text = rng
    if type(value) is float or type(value) is np.float64:
        v = float(value)
        if math.isfinite(v) and (lo < v <= hi or (v == lo and not lo_open)):
            return v
        raise ValueError(f"{name} must be {text}, got {value!r}")
    a = check_array(name, value, rng)
    if a.ndim != 0:
        raise ValueError(f"{caller} takes scalars; {name} has shape {a.shape} "
                         f"(use {batch} for arrays)")
    return float(a)


def check_option(name, value, lo, hi, text, lo_open=False, hi_open=False, integer=False):
    """An option (tolerance, horizon, count) in ``[lo, hi]`` (ends open as asked): a float,
    or with ``integer`` an int; else ValueError."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be {text}, got {value!r}")
    if integer:
        if not isinstance(value, numbers.Integral) or not lo <= value <= hi:
            raise ValueError(f"{name} must be {text}, got {value!r}")
        return int(value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {text}, got {value!r}") from None
    ok = math.isfinite(v) and lo <= v <= hi and not (lo_open and v == lo) \
        and not (hi_open and v == hi)
    if not ok:
        raise ValueError(f"{name} must be {text}, got {value!r}")
    return v


def check_horizon(horizon):
    return check_option("horizon", horizon, 0.0, math.inf, "finite and in (0, inf)",
                        lo_open=True)


def check_count(name, value):
    """A number of strides: an integer >= 0."""
    return check_option(name, value, 0, math.inf, "an integer >= 0", integer=True)


def broadcast(ranges, values):
    """Validate ``values`` (name -> value, in order) against ``ranges`` (name -> range) and
    broadcast them: (name -> flat contiguous float64 array, broadcast shape)."""
    names = tuple(values)
    arrays = [check_array(n, values[n], ranges[n]) for n in names]
    try:
        b = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrays, strict=True))
        raise ValueError(f"input shapes do not broadcast: {shapes}") from None
    flat = {n: np.ascontiguousarray(a, dtype=np.float64).ravel()
            for n, a in zip(names, b, strict=True)}
    return flat, b[0].shape
