"""Terrain objects as the compiled engine's ``(kind, float64 params)`` pairs.

:func:`encode` packs a terrain into the layout of :mod:`mdslip_core.engine.terrain`
(header ``zmin, zmax, resolution, n_scale, slope bound``, the ``ScaledTerrain`` factors,
then the payload of the base kind), which the engine's ``height`` evaluates to the
Python ``terrain.height`` bits.  A class says which kind it is with its own
``_engine_kind`` attribute; classes are matched exactly (``type(t).__dict__``): a
subclass may override ``height``, so it is refused rather than evaluated as its parent.
Terrain objects reach this module through :meth:`Terrain.engine_code`, so the engine
never imports a terrain class.

Units: dimensionless (heights and positions in leg lengths r0).
"""
from __future__ import annotations

import numpy as np

from mdslip_core.engine.terrain import (
    FLAT,
    MOUNDS,
    MULTISINE,
    PL_HOLD,
    PL_PERIODIC,
    RANDOM,
    cannot_encode,
)

_CACHED = "_engine_code"  #: attribute holding a terrain object's encoding


def encode(terrain) -> tuple[int, np.ndarray]:
    """``(kind, params)`` of a terrain; ValueError for classes the engine cannot run.

    Terrain objects do not change after construction, so the pair is built once per
    object and kept on it (a sampled terrain of 1.6 million knots takes ~0.2 s to
    encode; every stride on it asks again).  Callers must not write into ``params``.
    """
    store = getattr(terrain, "__dict__", {})  # objects without one are encoded each time
    if _CACHED not in store:
        store[_CACHED] = _encode(terrain)
    return store[_CACHED]


def _kind(t) -> str | None:
    return type(t).__dict__.get("_engine_kind")


def _encode(terrain) -> tuple[int, np.ndarray]:
    """:func:`encode` without the per-object cache."""
    factors = []
    t = terrain
    while _kind(t) == "scaled":
        factors.append(float(t.factor))
        t = t.base
    tag = _kind(t)
    if tag == "flat":
        kind, payload, slope = FLAT, [t.h], 0.0
    elif tag == "multisine":
        n = t._w.size
        kind, payload = MULTISINE, [t.offset, n, *t._w, *t.amplitudes, *t.phases]
        slope = float(np.sum(np.abs(t.amplitudes * t._w)))
    elif tag == "mounds":
        n = t._c.size
        kind, payload = MOUNDS, [t.base, t.period, t._origin, n, *t._starts, *t._c, *t._w,
                                 *t._h, *t._k]
        slope = float(np.max(np.abs(t._h) * t._k))  # |d/dy h cos^2(k d)| <= |h| k
    elif tag == "piecewise":
        kind, payload = PL_PERIODIC, [0.0, t.period, t.y.size, *t.y, *t.z]
        slope = _pl_slope(t.y, t.z)
    elif tag == "csv":
        if t.outside == "periodic":
            kind, payload = PL_PERIODIC, [t.y[0], t.period, t._ky.size, *t._ky, *t._kz]
            slope = _pl_slope(t._ky, t._kz)
        else:
            kind, payload = PL_HOLD, [t.y.size, *t.y, *t.z]
            slope = _pl_slope(t.y, t.z)
    elif tag == "grid":  # RandomTerrain, WindowedTerrain: the same uniform-grid height
        n = t._kz.size - 1
        kind, payload = RANDOM, [t.period, n, *t._kz]
        slope = float(np.max(np.abs(np.diff(t._kz)))) * n / t.period
    else:
        raise cannot_encode(terrain if t is terrain else t, inside=t is not terrain)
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
