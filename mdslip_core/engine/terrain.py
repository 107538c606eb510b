"""Terrains as ``(kind, float64 parameter array)`` pairs and a compiled ``height``.

:func:`encode` turns a terrain object of :mod:`mdslip_core` into a small pair that
compiled code can carry; :func:`height` evaluates it and returns **the same float64
bits** as the Python ``terrain.height(y)``: every kind repeats the numpy expression
operation by operation (numpy's float remainder, ``np.interp``'s search and slope
formula, ``searchsorted(side="right")``).  Only ``sin``/``cos`` are transcendental
here, and numpy's float64 ``sin``/``cos`` agree with the C library that numba
calls (checked bit for bit by ``test/core/test_engine.py``).

Parameter layout (all float64)::

    p[0] zmin   p[1] zmax   p[2] resolution   p[3] n_scale   p[4] slope bound
    p[5 : 5 + n_scale]  ScaledTerrain factors, outermost first
    p[5 + n_scale :]    payload of the base kind (see :func:`encode`)

``zmin``, ``zmax`` and ``resolution`` are the terrain object's attributes (the scalar
map's flight search uses them); the slope bound ``L >= |dz/dy|`` (padded) lets the
compiled descent skip grid samples whose toe gap is provably positive.

``height = f_0 * (f_1 * (... * base(y)))`` exactly as nested ``ScaledTerrain`` computes it.

Also the wrappers' terrain helpers: :func:`as_encoded` (object or pair -> pair),
:func:`flat_code` (flat ground, cached), :func:`encode_or_none`.

Units: dimensionless (paper Table 1: heights and positions in leg lengths).
Bit-identity contract: :func:`height` returns the Python ``terrain.height`` bits.
"""
from __future__ import annotations

import math
import numbers

import numpy as np
from numba import njit

FLAT, MULTISINE, MOUNDS, PL_PERIODIC, PL_HOLD, RANDOM = 0, 1, 2, 3, 4, 5
KIND_NAMES = {FLAT: "flat", MULTISINE: "multi-sine", MOUNDS: "mounds",
              PL_PERIODIC: "piecewise-linear (periodic)", PL_HOLD: "piecewise-linear (hold)",
              RANDOM: "random (uniform grid)"}
HEADER = 5  #: zmin, zmax, resolution, n_scale, slope bound


_CACHED = "_engine_code"  #: attribute holding a terrain object's encoding


# --------------------------------------------------------------------------- encoding
def encode(terrain) -> tuple[int, np.ndarray]:
    """``(kind, params)`` of a terrain (see module doc); ValueError for unknown classes.

    Classes are matched exactly (a subclass may override ``height``, so it is refused
    rather than silently evaluated as its parent).  Terrain objects do not change after
    construction, so the pair is built once per object and kept on it (a sampled terrain
    of 1.6 million knots takes ~0.2 s to encode; every stride on it asks again).  Callers
    must not write into ``params``.
    """
    store = getattr(terrain, "__dict__", {})  # objects without one are encoded each time
    if _CACHED not in store:
        store[_CACHED] = _encode(terrain)
    return store[_CACHED]


def _encode(terrain) -> tuple[int, np.ndarray]:
    """:func:`encode` without the per-object cache."""
    Flat, MultiSine, Mounds, PiecewiseLinear, CsvTerrain, RandomTerrain, ScaledTerrain = \
        _classes()
    factors = []
    t = terrain
    while type(t) is ScaledTerrain:
        factors.append(float(t.factor))
        t = t.base
    cls = type(t)
    if cls is Flat:
        kind, payload, slope = FLAT, [t.h], 0.0
    elif cls is MultiSine:
        n = t._w.size
        kind, payload = MULTISINE, [t.offset, n, *t._w, *t.amplitudes, *t.phases]
        slope = float(np.sum(np.abs(t.amplitudes * t._w)))
    elif cls is Mounds:
        n = t._c.size
        kind, payload = MOUNDS, [t.base, t.period, t._origin, n, *t._starts, *t._c, *t._w,
                                 *t._h, *t._k]
        slope = float(np.max(np.abs(t._h) * t._k))  # |d/dy h cos^2(k d)| <= |h| k
    elif cls is PiecewiseLinear:
        kind, payload = PL_PERIODIC, [0.0, t.period, t.y.size, *t.y, *t.z]
        slope = _pl_slope(t.y, t.z)
    elif cls is CsvTerrain:
        if t.outside == "periodic":
            kind, payload = PL_PERIODIC, [t.y[0], t.period, t._ky.size, *t._ky, *t._kz]
            slope = _pl_slope(t._ky, t._kz)
        else:
            kind, payload = PL_HOLD, [t.y.size, *t.y, *t.z]
            slope = _pl_slope(t.y, t.z)
    elif cls is RandomTerrain or cls is _windowed():  # the same uniform-grid height
        n = t._kz.size - 1
        kind, payload = RANDOM, [t.period, n, *t._kz]
        slope = float(np.max(np.abs(np.diff(t._kz)))) * n / t.period
    else:
        name = type(terrain).__name__ if t is terrain else \
            f"{type(t).__name__} (inside ScaledTerrain)"
        raise ValueError(f"mdslip_core.engine cannot encode terrain class {name}; supported: "
                         "Flat, MultiSine, Mounds, PiecewiseLinear, CsvTerrain, RandomTerrain, "
                         "WindowedTerrain and ScaledTerrain of those")
    for f in factors:
        slope *= abs(f)
    slope = slope * (1.0 + 1e-6) + 1e-12  # rounding of the heights and of this bound
    head = [float(terrain.zmin), float(terrain.zmax), float(terrain.resolution), len(factors),
            slope]
    params = np.array(head + factors + [float(v) for v in payload], dtype=np.float64)
    return kind, params


def _pl_slope(y, z):
    y = np.asarray(y, float)
    z = np.asarray(z, float)
    return float(np.max(np.abs(np.diff(z) / np.diff(y))))


def _classes():
    """The terrain classes, from the stable top-level API only (module paths inside
    mdslip_core may move): the paper terrains are instances of the shape classes."""
    import mdslip_core as core

    return (core.Flat, type(core.paper_terrain(2)), type(core.paper_terrain(4)),
            type(core.paper_terrain(6)), core.CsvTerrain, core.RandomTerrain,
            type(core.paper_terrain(3)))


def _windowed():
    from mdslip_core.terrain.family import WindowedTerrain

    return WindowedTerrain


def is_flat(kind: int, params: np.ndarray) -> bool:
    """True for an unscaled ``Flat`` (the scalar map's ``isinstance(terrain, Flat)``)."""
    return kind == FLAT and params[3] == 0.0


# --------------------------------------------------------------------------- kernels
@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def height(kind, params, y):
    """Ground height at ``y`` of the encoded terrain; bit-identical to ``terrain.height(y)``."""
    ns = int(params[3])
    z = _base_height(kind, params, HEADER + ns, y)
    for i in range(ns - 1, -1, -1):
        z = params[HEADER + i] * z
    return z


@njit(cache=True, error_model="numpy")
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


_FLAT_CODE = None


def flat_code():
    """The encoding of flat ground at height 0 (computed once)."""
    global _FLAT_CODE
    if _FLAT_CODE is None:
        from mdslip_core import Flat

        _FLAT_CODE = encode(Flat())
    return _FLAT_CODE


def encode_or_none(terrain):
    """The engine encoding of ``terrain`` (None, or a flat ground at 0: the cached flat
    pair), or None if the engine cannot compile it."""
    if terrain is None:
        return flat_code()
    if isinstance(terrain, tuple):
        return as_encoded(terrain)
    from mdslip_core.terrain import Flat

    if type(terrain) is Flat and terrain.h == 0.0:
        return flat_code()
    try:
        return encode(terrain)
    except ValueError:
        return None
