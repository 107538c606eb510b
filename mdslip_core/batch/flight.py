"""Vectorised ballistic descent apex -> toe strike (the batch twin of :mod:`flight`).

Same contact rule and grid as :func:`mdslip_core.models.flight.apex_to_touchdown`: the toe
at ``(y + ydot t + sin th, z - t^2/2 - cos th)`` strikes at the first sample ``t_j`` of
``linspace(0, t_end, n + 1)`` with a non-positive gap, refined on ``[t_{j-1}, t_j]``.
Samples whose toe is still above ``terrain.zmax`` cannot be in contact, so the scan
starts just before the toe falls through ``zmax`` (same first sample, fewer terrain
evaluations).
"""
from __future__ import annotations

import numpy as np

from mdslip_core.batch.roots import illinois
from mdslip_core.models.flight import FLIGHT_HORIZON
from mdslip_core.state import Failure
from mdslip_core.terrain import Flat, Terrain

SCAN_CHUNK = 16  #: grid samples per hopper evaluated per pass (terrain calls dominate)


def touchdown(z, ydot, y, theta_td, terrain: Terrain):
    """Descent of every hopper: ``(t, failure)`` arrays (t nan where failed)."""
    s, c = np.sin(theta_td), np.cos(theta_td)
    g0 = z - c - terrain.height(y + s)
    fail = np.where(g0 < 0.0, int(Failure.APEX_BELOW_TOUCHDOWN), 0)
    t = np.full(z.shape, np.nan)
    ok = fail == 0
    if isinstance(terrain, Flat):
        t[ok] = np.sqrt(2.0 * g0[ok])
        return t, fail
    idx = np.flatnonzero(ok)
    t_hit, found = _first_root(z[idx], ydot[idx], y[idx], s[idx], c[idx], terrain)
    t[idx[found]] = t_hit[found]
    fail[idx[~found]] = int(Failure.NO_TOUCHDOWN)
    return t, fail


def _first_root(z, ydot, y, s, c, terrain: Terrain):
    """First toe-gap root per hopper on the scalar map's grid; ``(t, found)``."""
    n_h = z.size
    if np.isfinite(terrain.zmin):
        t_end = np.sqrt(2.0 * np.maximum(z - c - terrain.zmin, 0.0)) + 1e-9
    else:
        t_end = np.full(n_h, FLIGHT_HORIZON)
    dt = np.minimum(0.01, terrain.resolution / (4.0 * np.maximum(np.abs(ydot), 1e-9)))
    n = np.maximum(np.ceil(t_end / dt), 1).astype(np.int64)
    step = t_end / n

    def grid(j, i):  # sample j of hopper(s) i, exactly as np.linspace(0, t_end, n + 1)
        shape = i.shape + (1,) * (j.ndim - i.ndim)
        return np.where(j == n[i].reshape(shape), t_end[i].reshape(shape),
                        j * step[i].reshape(shape))

    def gap(t, i):
        return z[i] - 0.5 * t * t - c[i] - terrain.height(y[i] + ydot[i] * t + s[i])

    if np.isfinite(terrain.zmax):  # no contact while the toe is above zmax
        t_start = np.sqrt(2.0 * np.maximum(z - c - terrain.zmax, 0.0))
        j0 = np.maximum(np.floor(t_start / step).astype(np.int64) - 1, 0)
    else:
        j0 = np.zeros(n_h, np.int64)
    t_hit = np.full(n_h, np.nan)
    found = np.zeros(n_h, bool)
    lo, hi = np.empty(n_h), np.empty(n_h)
    act = np.arange(n_h)
    cols = np.arange(SCAN_CHUNK)
    while act.size:
        j = j0[act, None] + cols
        valid = j <= n[act, None]
        jc = np.minimum(j, n[act, None])
        t = grid(jc, act)
        g = (z[act, None] - 0.5 * t * t - c[act, None]
             - terrain.height(y[act, None] + ydot[act, None] * t + s[act, None]))
        hit = (g <= 0.0) & valid
        has = hit.any(axis=1)
        first = np.argmax(hit, axis=1)
        h_idx = act[has]
        jf = jc[has, first[has]]
        at0 = jf == 0
        t_hit[h_idx[at0]] = 0.0
        found[h_idx] = True
        rest = h_idx[~at0]
        lo[rest] = grid(jf[~at0] - 1, rest)
        hi[rest] = grid(jf[~at0], rest)
        j0[act] += SCAN_CHUNK
        act = act[~has & (j0[act] <= n[act])]
    ref = np.flatnonzero(found & np.isnan(t_hit))
    if ref.size:
        t_hit[ref] = illinois(lambda x, i: gap(x, ref[i]), lo[ref], hi[ref],
                              gap(lo[ref], ref), gap(hi[ref], ref))
    return t_hit, found
