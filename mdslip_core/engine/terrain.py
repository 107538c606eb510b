"""Terrains as ``(kind, float64 parameter array)`` pairs and a compiled ``height``.

A terrain object of :mod:`mdslip_core` is carried into compiled code as a small
pair; :func:`height` evaluates it and returns **the same float64
bits** as the Python ``terrain.height(y)``: every kind repeats the numpy expression
operation by operation (numpy's float remainder, ``np.interp``'s search and slope
formula, ``searchsorted(side="right")``).  Only ``sin``/``cos`` are transcendental
here, and numpy's float64 ``sin``/``cos`` agree with the C library that numba
calls (checked bit for bit by ``test/core/test_engine.py``).

Parameter layout (all float64)::

    p[0] zmin   p[1] zmax   p[2] resolution   p[3] n_scale   p[4] slope bound
    p[5 : 5 + n_scale]  ScaledTerrain factors, outermost first
    p[5 + n_scale :]    payload of the base kind (see :mod:`mdslip_core.terrain.encode`)

``zmin``, ``zmax`` and ``resolution`` are the terrain object's attributes (the scalar
map's flight search uses them); the slope bound ``L >= |dz/dy|`` (padded) lets the
compiled descent skip grid samples whose toe gap is provably positive.

``height = f_0 * (f_1 * (... * base(y)))`` exactly as nested ``ScaledTerrain`` computes it.

Terrain objects are packed by :mod:`mdslip_core.terrain.encode` (the layer above): the
engine reaches it through the object's own ``engine_code()`` and never imports a terrain
class.  Wrappers' helpers: :func:`encode` (object -> pair), :func:`as_encoded` (object
or pair -> pair), :func:`flat_code` (flat ground), :func:`encode_or_none`.

Units: dimensionless (paper Table 1: heights and positions in leg lengths).
Bit-identity contract: :func:`height` returns the Python ``terrain.height`` bits.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from .jit import kernel

FLAT, MULTISINE, MOUNDS, PL_PERIODIC, PL_HOLD, RANDOM = 0, 1, 2, 3, 4, 5
KIND_NAMES = {FLAT: "flat", MULTISINE: "multi-sine", MOUNDS: "mounds",
              PL_PERIODIC: "piecewise-linear (periodic)", PL_HOLD: "piecewise-linear (hold)",
              RANDOM: "random (uniform grid)"}
HEADER = 5  #: zmin, zmax, resolution, n_scale, slope bound




def cannot_encode(terrain, inside: bool = False) -> ValueError:
    """The error for a terrain the engine has no kind for (``inside``: the base of a
    ``ScaledTerrain``)."""
    name = f"{type(terrain).__name__} (inside ScaledTerrain)" if inside else \
        type(terrain).__name__
    return ValueError(f"mdslip_core.engine cannot encode terrain class {name}; supported: "
                      "Flat, MultiSine, Mounds, PiecewiseLinear, CsvTerrain, RandomTerrain, "
                      "WindowedTerrain and ScaledTerrain of those")


def encode(terrain) -> tuple[int, np.ndarray]:
    """``(kind, params)`` of a terrain object (see module doc): its ``engine_code()``
    (:mod:`mdslip_core.terrain.encode`, cached on the object); ValueError for objects
    the engine cannot run.  Callers must not write into ``params``."""
    code = getattr(terrain, "engine_code", None)
    if code is None:
        raise cannot_encode(terrain)
    return code()


# --------------------------------------------------------------------------- kernels
@kernel
def _pymod(a, b):
    """numpy's float remainder ``np.mod(a, b)`` (npy_divmod: fmod, then Python's sign rule)."""
    mod = np.fmod(a, b)  # exact, so any correct fmod gives these bits
    if b == 0.0:
        return mod
    if mod != 0.0:
        if (b < 0.0) != (mod < 0.0):
            mod += b
    else:
        mod = math.copysign(0.0, b)
    return mod


@kernel
def _interp(x, p, o, n):
    """``np.interp(x, xp, fp)`` with ``xp = p[o:o+n]``, ``fp = p[o+n:o+2n]`` (numpy's rules)."""
    if x != x:
        return x
    if x < p[o]:
        return p[o + n]
    if x >= p[o + n - 1]:  # right value, or fp[-1] at x == xp[-1]: the same number
        return p[o + 2 * n - 1]
    lo, hi = 0, n - 1  # invariant xp[lo] <= x < xp[hi]
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if x >= p[o + mid]:
            lo = mid
        else:
            hi = mid
    j = lo
    xj = p[o + j]
    yj = p[o + n + j]
    if xj == x:
        return yj
    xj1 = p[o + j + 1]
    yj1 = p[o + n + j + 1]
    slope = (yj1 - yj) / (xj1 - xj)
    res = slope * (x - xj) + yj
    if res != res:
        res = slope * (x - xj1) + yj1
        if res != res and yj == yj1:
            res = yj
    return res


@kernel
def _base_height(kind, p, o, y):
    if kind == FLAT:
        return p[o]
    if kind == MULTISINE:
        z = p[o]
        n = int(p[o + 1])
        b = o + 2
        for i in range(n):
            z += math.sin(y * p[b + i] + p[b + 2 * n + i]) * p[b + n + i]
        return z
    if kind == MOUNDS:
        base, period, origin = p[o], p[o + 1], p[o + 2]
        n = int(p[o + 3])
        s0 = o + 4  # starts, then c, w, h, k (n each)
        u = _pymod(y - origin, period)
        # searchsorted(starts, u, side="right") - 1, clipped at 0
        lo, hi = 0, n
        while lo < hi:
            mid = (lo + hi) >> 1
            if u < p[s0 + mid]:
                hi = mid
            else:
                lo = mid + 1
        j = lo - 1
        if j < 0:
            j = 0
        d = u - p[s0 + n + j]
        if abs(d) < p[s0 + 2 * n + j]:
            cc = math.cos(p[s0 + 4 * n + j] * d)
            return base + p[s0 + 3 * n + j] * (cc * cc)
        return base
    if kind == PL_PERIODIC:
        y0, period = p[o], p[o + 1]
        n = int(p[o + 2])
        return _interp(_pymod(y - y0, period), p, o + 3, n)
    if kind == PL_HOLD:
        n = int(p[o])
        return _interp(y, p, o + 1, n)
    if kind == RANDOM:
        period = p[o]
        n = int(p[o + 1])
        u = _pymod(y, period) * (n / period)
        i = int(u)
        if i > n - 1:
            i = n - 1
        u -= i
        z0 = p[o + 2 + i]
        return z0 + u * (p[o + 3 + i] - z0)
    return math.nan


@kernel
def height(kind, params, y):
    """Ground height at ``y`` of the encoded terrain; bit-identical to ``terrain.height(y)``."""
    ns = int(params[3])
    z = _base_height(kind, params, HEADER + ns, y)
    for i in range(ns - 1, -1, -1):
        z = params[HEADER + i] * z
    return z


@kernel
def heights(kind, params, ys):
    """:func:`height` on a 1-D array."""
    out = np.empty(ys.size)
    for i in range(ys.size):
        out[i] = height(kind, params, ys[i])
    return out


# --------------------------------------------------------------------------- wrappers
def as_encoded(terrain):
    """A terrain object, or an already encoded ``(kind, params)`` pair, as that pair."""
    if isinstance(terrain, tuple):
        if len(terrain) == 2 and type(terrain[0]) is int and type(terrain[1]) is np.ndarray \
                and terrain[1].dtype == np.float64 and terrain[1].ndim == 1 \
                and terrain[1].flags.c_contiguous and 0 <= terrain[0] <= 5 \
                and terrain[1].size >= 6:
            return terrain  # as returned by encode()
        if len(terrain) != 2:
            raise ValueError("an encoded terrain is a (kind, params) pair")
        kind, params = terrain
        if isinstance(kind, bool) or not isinstance(kind, numbers.Integral) \
                or int(kind) not in range(6):
            raise ValueError(f"terrain kind must be an integer 0..5, got {kind!r}")
        params = np.ascontiguousarray(params, dtype=np.float64)
        if params.ndim != 1 or params.size < 6:
            raise ValueError("terrain params must be a 1-D float array (see engine.terrain)")
        return int(kind), params
    return encode(terrain)


#: flat ground at height 0: ``encode(Flat())`` (zmin = zmax = 0, resolution inf, no
#: scale, slope bound 0 padded to 1e-12, height 0; pinned by test_engine.py)
_FLAT_CODE = (FLAT, np.array([0.0, 0.0, math.inf, 0.0, 1e-12, 0.0]))


def flat_code():
    """The encoding of flat ground at height 0 (one shared pair)."""
    return _FLAT_CODE


def encode_or_none(terrain):
    """The engine encoding of ``terrain`` (None: the flat pair), or None if the engine
    cannot compile it."""
    if terrain is None:
        return flat_code()
    if isinstance(terrain, tuple):
        return as_encoded(terrain)
    try:
        return encode(terrain)
    except ValueError:
        return None
