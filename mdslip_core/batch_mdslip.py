"""Closed-form MD-SLIP stance for N hoppers at once (eqs 13-27, liftoff eq 33).

Uses the vectorised :func:`mdslip.coefficients` / :func:`mdslip.state` /
:func:`mdslip.leg_force` and replays the scalar liftoff search of
``mdslip._find_liftoff`` on arrays: the same sample grid ``t_j = j pi/(32 w)``
(in chunks of 32), the same leg checks up to the first non-compressive sample, then
the bracketed root of the leg force refined by :func:`batch_roots.illinois`.
"""
from __future__ import annotations

import math

import numpy as np

from .batch_roots import illinois
from .hopper import STANCE_HORIZON
from .mdslip import _GL_W, _GL_X, StanceLaw, coefficients, leg_force, state
from .model import Failure, PolarState

CHUNK = 32  #: samples per pass, as in the scalar search


def stance(k, c, rd, th, thd, C0, C1, want_work=False):
    """Stance of every hopper from touchdown (r = 1, th, rd, thd).

    Returns ``(failure, t_lo, (r, th, rd, thd) at liftoff, work dict or None)``.
    """
    n = th.size
    fail = np.zeros(n, int)
    with np.errstate(invalid="ignore"):
        bad = (thd == 0.0) | (np.sin(th + C1) == 0.0)
    fail[bad] = Failure.INVALID_CONTROL
    coef = np.array(coefficients(rd, th, thd, k, C0, C1))  # (4, n)
    lo, hi = np.full(n, np.nan), np.full(n, np.nan)
    _bracket_liftoff(k, th, coef, C0, C1, fail, lo, hi)
    idx = np.flatnonzero(np.isfinite(hi))
    t_lo = np.full(n, np.nan)
    if idx.size:
        def force(t, i):
            j = idx[i]
            return leg_force(t, th[j], coef[:, j], k, C0[j], C1[j])

        t_lo[idx] = illinois(force, lo[idx], hi[idx], force(lo[idx], np.arange(idx.size)),
                             force(hi[idx], np.arange(idx.size)))
    lo_state = state(t_lo, th, coef, k, C0, C1)
    work = _work(k, c, rd, th, thd, coef, C0, C1, t_lo, lo_state[2]) if want_work else None
    return fail, t_lo, lo_state, work


def _bracket_liftoff(k, th, coef, C0, C1, fail, lo, hi, horizon=STANCE_HORIZON):
    """Fill failure codes and the liftoff brackets ``[lo, hi]`` (in place)."""
    h = math.pi / (32.0 * math.sqrt(k))
    cols = np.arange(CHUNK)
    act = np.flatnonzero(fail == 0)
    t0, first = 0.0, True
    while t0 < horizon and act.size:
        t = t0 + h * np.arange(1, CHUNK + 1)
        cf = coef[:, act, None]
        th0, c0, c1 = th[act, None], C0[act, None], C1[act, None]
        r, tht, _, _ = state(t, th0, cf, k, c0, c1)
        f = leg_force(t, th0, cf, k, c0, c1)
        if first:
            nf = f[:, 0] <= 0.0
            fail[act[nf]] = Failure.NO_FLIGHT
            act, f, r, tht = act[~nf], f[~nf], r[~nf], tht[~nf]
        neg = f <= 0.0
        has = neg.any(axis=1)
        j = np.where(has, np.argmax(neg, axis=1), CHUNK - 1)
        upto = cols <= j[:, None]  # samples up to the first non-compressive one
        collapse = np.any((r <= 0.0) & upto, axis=1)
        horizontal = ~collapse & np.any((np.abs(tht) >= math.pi / 2) & upto, axis=1)
        fail[act[collapse]] = Failure.BODY_HIT_GROUND
        fail[act[horizontal]] = Failure.LEG_HORIZONTAL
        ok = has & ~collapse & ~horizontal
        jo = j[ok]
        lo[act[ok]] = np.where(jo > 0, t[np.maximum(jo - 1, 0)], t0)
        hi[act[ok]] = t[jo]
        act = act[~has & ~collapse & ~horizontal]
        first = False
        t0 = float(t[-1])
    fail[act] = Failure.NO_LIFTOFF


def _work(k, c, rd_td, th, thd, coef, C0, C1, t_lo, rd_lo):
    """Stance work terms by 96-point Gauss-Legendre, with the scalar law's power formulas."""
    law = StanceLaw.__new__(StanceLaw)  # array-valued law: reuse StanceLaw.power / __call__

    def col(v):
        return np.asarray(v, float)[:, None]

    law.k, law.c, law.C0, law.C1 = k, c, col(C0), col(C1)
    law.coef = tuple(col(x) for x in coef)
    law.A0, law.A1, law.B0, law.B1 = law.coef
    law.touchdown = PolarState(1.0, col(th), col(rd_td), col(thd))
    tt = np.where(np.isfinite(t_lo), t_lo, 0.0)[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        p_leg, p_hip, p_damp = law.power(0.5 * tt * (_GL_X + 1.0))
    w = 0.5 * tt * _GL_W
    preload = (c * rd_td) ** 2 / (2 * k)
    nan = np.where(np.isfinite(t_lo), 0.0, np.nan)
    return {"leg": preload + (w * p_leg).sum(1) + nan, "hip": (w * p_hip).sum(1) + nan,
            "damping": (w * p_damp).sum(1) + nan, "unload": (c * rd_lo) ** 2 / (2 * k),
            "positive": preload + (w * (np.maximum(p_leg, 0) + np.maximum(p_hip, 0))).sum(1)
            + nan}
