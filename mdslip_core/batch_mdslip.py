"""Closed-form MD-SLIP stance for N hoppers at once (eqs 13-27, liftoff eq 33).

Replays the scalar liftoff search of ``mdslip._find_liftoff`` on arrays: the same
samples ``t = t0 + h (1..32)``, ``h = pi/(32 w)``, the same leg checks up to the first
non-compressive sample, then the bracketed root of :func:`mdslip.leg_force` refined
by :func:`batch_roots.illinois`.

Fast sampling: on a uniform grid the angular flow of :mod:`riccati` is a fixed
Moebius map per step, so the projective pair ``(num, den)`` with
``u = tan(phi/2) = num/den`` advances by one 2x2 product per sample and
``cos phi = (den^2 - num^2)/(den^2 + num^2)``, ``sin phi = 2 num den/(den^2 + num^2)``:
no transcendental function per hopper and sample.  Because theta(t) solves an
autonomous scalar ODE it is monotone, so ``|theta| >= pi/2`` at a sample is
``cos theta <= 0`` there.
"""
from __future__ import annotations

import math

import numpy as np

from .batch_roots import illinois
from .mdslip import _GL_W, _GL_X, StanceLaw, coefficients, leg_force, state
from .model import Failure, PolarState
from .riccati import _cs

CHUNK = 32  #: samples per pass, as in the scalar search
FORCE_TOL = 1e-14  #: leg-force residual accepted as zero, per unit stiffness (rounding level)


def stance(k, c, rd, th, thd, C0, C1, horizon, want_work=False):
    """Stance of every hopper from touchdown (r = 1, th, rd, thd).

    Returns ``(failure, t_lo, (r, th, rd, thd) at liftoff, work dict or None)``.
    """
    n = th.size
    fail = np.zeros(n, int)
    with np.errstate(invalid="ignore"):
        bad = (thd == 0.0) | (np.sin(th + C1) == 0.0)
    fail[bad] = Failure.INVALID_CONTROL
    with np.errstate(invalid="ignore", divide="ignore"):
        coef = np.array(coefficients(rd, th, thd, k, C0, C1))  # (4, n)
    br = _bracket_liftoff(k, th, coef, C0, C1, fail, horizon)
    t_lo = np.full(n, np.nan)
    idx, lo, hi, f_lo, f_hi = br
    if idx.size:
        def force(t, i):
            j = idx[i]
            return leg_force(t, th[j], coef[:, j], k, C0[j], C1[j])

        t_lo[idx] = illinois(force, lo, hi, f_lo, f_hi, ftol=FORCE_TOL * k)
        late = idx[t_lo[idx] > horizon]  # the scalar search clips at the horizon
        fail[late], t_lo[late] = Failure.NO_LIFTOFF, np.nan
    lo_state = state(t_lo, th, coef, k, C0, C1)
    work = _work(k, c, rd, th, thd, coef, C0, C1, t_lo, lo_state[2]) if want_work else None
    return fail, t_lo, lo_state, work


def _bracket_liftoff(k, th, coef, C0, C1, fail, horizon):
    """Fill failure codes (in place); return the liftoff brackets of the rest.

    Returns ``(idx, lo, hi, F(lo), F(hi))`` for the hoppers ``idx`` that lift off.
    Arrays in the scan are (sample, hopper).
    """
    w = math.sqrt(k)
    h = math.pi / (32.0 * w)
    act = np.flatnonzero(fail == 0)
    flow = _Flow(coef[2, act], coef[3, act], th[act] + C1[act], h)
    par = np.array([coef[0, act], coef[1, act], coef[2, act], coef[3, act], C0[act],
                    np.cos(C1[act]), np.sin(C1[act])])
    f_prev = np.zeros(act.size)  # F(0) = 0 (eq 14)
    out = [[] for _ in range(5)]
    rows = np.arange(CHUNK)[:, None]
    t0, first = 0.0, True
    while t0 < horizon and act.size:
        t = t0 + h * np.arange(1, CHUNK + 1)
        a0, a1, b0, b1, c0, cc1, sc1 = par
        cphi, sphi = flow.advance(CHUNK)
        cw, sw = np.cos(w * t)[:, None], np.sin(w * t)[:, None]
        cos_th = cphi * cc1 + sphi * sc1
        thd_t = b0 * cphi + b1
        r = 1.0 - a0 + a0 * cw + a1 * sw + c0 * t[:, None]
        f = cos_th - r * thd_t**2 - k * (a0 * cw + a1 * sw)
        nf = (f[0] <= 0.0) if first else np.zeros(act.size, bool)
        fail[act[nf]] = Failure.NO_FLIGHT
        neg = f <= 0.0
        has = neg.any(axis=0)
        j = np.where(has, np.argmax(neg, axis=0), CHUNK - 1)
        upto = rows <= j  # samples up to the first non-compressive one
        collapse = ~nf & np.any((r <= 0.0) & upto, axis=0)
        horizontal = ~nf & ~collapse & np.any((cos_th <= 0.0) & upto, axis=0)
        fail[act[collapse]] = Failure.BODY_HIT_GROUND
        fail[act[horizontal]] = Failure.LEG_HORIZONTAL
        ok = np.flatnonzero(has & ~nf & ~collapse & ~horizontal)
        jo = j[ok]
        prev = np.maximum(jo - 1, 0)
        out[0].append(act[ok])
        out[1].append(np.where(jo > 0, t[prev], t0))
        out[2].append(t[jo])
        out[3].append(np.where(jo > 0, f[prev, ok], f_prev[ok]))
        out[4].append(f[jo, ok])
        keep = ~has & ~collapse & ~horizontal
        act, f_prev, par = act[keep], f[-1, keep], par[:, keep]
        flow.keep(keep)
        first = False
        t0 = float(t[-1])
    fail[act] = Failure.NO_LIFTOFF
    if not out[0]:
        return (np.zeros(0, int),) + (np.zeros(0),) * 4
    return tuple(np.concatenate(v) for v in out)


class _Flow:
    """phi' = b0 cos phi + b1 sampled every ``h``: projective Moebius recurrence."""

    def __init__(self, b0, b1, phi0, h):
        a, b = b1 + b0, b1 - b0
        with np.errstate(invalid="ignore", over="ignore"):
            ch, sh = _cs(0.25 * a * b, np.full(a.shape, h))
        self.m = np.array([ch, 0.5 * a * sh, -0.5 * b * sh])  # [[ch, m12], [m21, ch]]
        self.num, self.den = np.tan(0.5 * phi0), np.ones(a.shape)

    def advance(self, m):
        """cos phi and sin phi at the next ``m`` samples, shape (m, n)."""
        ch, m12, m21 = self.m
        num, den = np.empty((m, ch.size)), np.empty((m, ch.size))
        x, y = self.num, self.den
        for j in range(m):
            x, y = ch * x + m12 * y, m21 * x + ch * y
            num[j], den[j] = x, y
        scale = np.hypot(x, y)  # renormalise the carried pair (no overflow)
        self.num, self.den = x / scale, y / scale
        n2, d2 = num * num, den * den
        q = 1.0 / (n2 + d2)
        return (d2 - n2) * q, 2.0 * num * den * q

    def keep(self, mask):
        self.m = self.m[:, mask]
        self.num, self.den = self.num[mask], self.den[mask]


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


def clearance_bound(k, rd, th, thd, C0, C1, t_lo, th_lo):
    """Lower bound of the body height above the toe over [0, t_lo] (for the terrain check).

    r(t) >= 1 - A0 - hypot(A0, A1) + min(0, C0 t_lo) (eq 19) and, theta being monotone
    in (-pi/2, pi/2), cos theta >= min(cos th_td, cos th_lo).
    """
    a0, a1, _, _ = coefficients(rd, th, thd, k, C0, C1)
    r_lb = 1.0 - a0 - np.hypot(a0, a1) + np.minimum(0.0, C0 * t_lo)
    cmin = np.minimum(np.cos(th), np.cos(th_lo))
    return np.where(r_lb >= 0.0, r_lb * cmin, r_lb)
