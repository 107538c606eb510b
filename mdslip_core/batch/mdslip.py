"""Closed-form MD-SLIP stance for N hoppers at once (eqs 13-27, liftoff eq 33).

Replays the scalar liftoff search of ``mdslip._find_liftoff`` on arrays: the same
samples ``t = t0 + h (1..32)``, ``h = pi/(32 w)``, the same leg checks up to the first
non-compressive sample, then the bracketed root of the leg force (the expression
of :func:`mdslip.leg_force`) refined by a cubic Hermite guess and safeguarded Newton.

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

from mdslip_core.batch.roots import hermite_root
from mdslip_core.models.mdslip import _GL_W, _GL_X, coefficients, stance_power, state
from mdslip_core.models.riccati import _cs
from mdslip_core.state import Failure

CHUNK = 32  #: samples per pass, as in the scalar search
NEWTON_TOL, NEWTON_ITER = 1e-7, 60  #: last Newton step accepted; error after it ~ (w/2) 1e-14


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
    idx, lo, hi, f_lo, f_hi, d_lo, d_hi, c_lo, s_lo = _bracket_liftoff(
        k, th, coef, C0, C1, fail, horizon)
    t_lo = np.full(n, np.nan)
    if idx.size:
        local = _LocalForce(k, coef[:, idx], C0[idx], C1[idx], lo, hi - lo, c_lo, s_lo)
        x = lo + hermite_root(hi - lo, f_lo, f_hi, d_lo, d_hi) * (hi - lo)
        g = np.flatnonzero(local.good)
        x[g] = _newton(lambda t, i: local(t, g[i]), x[g], lo[g], hi[g])
        b = np.flatnonzero(~local.good)
        if b.size:
            j = idx[b]
            x[b] = _newton(lambda t, i: _force_rate(t, th[j[i]], coef[:, j[i]], k, C0[j[i]],
                                                    C1[j[i]]), x[b], lo[b], hi[b])
        t_lo[idx] = x
        late = idx[t_lo[idx] > horizon]  # the scalar search clips at the horizon
        fail[late], t_lo[late] = Failure.NO_LIFTOFF, np.nan
    lo_state = np.full((4, n), np.nan)
    if idx.size:
        good = local.good & (fail[idx] == 0)
        lo_state[:, idx[good]] = local.state(t_lo[idx[good]], np.flatnonzero(good))
        rest = idx[~good]
        lo_state[:, rest] = state(t_lo[rest], th[rest], coef[:, rest], k, C0[rest], C1[rest])
    work = _work(k, c, rd, th, coef, C0, C1, t_lo, lo_state[2]) if want_work else None
    return fail, t_lo, lo_state, work


def _bracket_liftoff(k, th, coef, C0, C1, fail, horizon):
    """Fill failure codes (in place); return the liftoff brackets of the rest.

    Returns ``(idx, lo, hi, F(lo), F(hi), F'(lo), F'(hi), cos phi(lo), sin phi(lo))``
    for the hoppers ``idx`` that lift off.  Arrays in the scan are (sample, hopper).
    """
    w = math.sqrt(k)
    h = math.pi / (32.0 * w)
    act = np.flatnonzero(fail == 0)
    flow = _Flow(coef[2, act], coef[3, act], th[act] + C1[act], h)
    par = np.array([coef[0, act], coef[1, act], coef[2, act], coef[3, act], C0[act],
                    np.cos(C1[act]), np.sin(C1[act])])
    f_prev = np.zeros(act.size)  # F(0) = 0 (eq 14); F'(0) is never needed (NO_FLIGHT)
    d_prev = np.zeros(act.size)
    c_prev, s_prev = np.cos(th[act] + C1[act]), np.sin(th[act] + C1[act])  # phi at t = 0
    out = [[] for _ in range(9)]
    t0, first = 0.0, True
    while t0 < horizon and act.size:
        t = t0 + h * np.arange(1, CHUNK + 1)
        (f, r, cphi, sphi, thd_t), jneg, collapse, horizontal = _samples(flow, par, t, k, w,
                                                                          C1[act])
        nf = (jneg == 0) if first else np.zeros(act.size, bool)
        fail[act[nf]] = Failure.NO_FLIGHT
        has = jneg < CHUNK
        j = np.where(has, jneg, CHUNK - 1)
        collapse &= ~nf
        horizontal &= ~nf & ~collapse
        fail[act[collapse]] = Failure.BODY_HIT_GROUND
        fail[act[horizontal]] = Failure.LEG_HORIZONTAL
        ok = np.flatnonzero(has & ~nf & ~collapse & ~horizontal)
        jo = j[ok]
        prev = np.maximum(jo - 1, 0)

        cw, sw = np.cos(w * t), np.sin(w * t)

        def rate(row, col, cw=cw, sw=sw, cphi=cphi, sphi=sphi, r=r, thd_t=thd_t, par=par):
            return _rate(k, w, cw[row], sw[row], cphi[row, col], sphi[row, col], r[row, col],
                         thd_t[row, col], par[:, col])  # dF/dt at sample (row, col)

        out[0].append(act[ok])
        out[1].append(np.where(jo > 0, t[prev], t0))
        out[2].append(t[jo])
        out[3].append(np.where(jo > 0, f[prev, ok], f_prev[ok]))
        out[4].append(f[jo, ok])
        out[5].append(np.where(jo > 0, rate(prev, ok), d_prev[ok]))
        out[6].append(rate(jo, ok))
        out[7].append(np.where(jo > 0, cphi[prev, ok], c_prev[ok]))
        out[8].append(np.where(jo > 0, sphi[prev, ok], s_prev[ok]))
        keep = np.flatnonzero(~has & ~collapse & ~horizontal)
        if keep.size:
            d_prev = rate(np.full(keep.size, CHUNK - 1), keep)
        act, f_prev, par = act[keep], f[-1, keep], par[:, keep]
        c_prev, s_prev = cphi[-1, keep], sphi[-1, keep]
        flow.keep(keep)
        first = False
        t0 = float(t[-1])
    fail[act] = Failure.NO_LIFTOFF
    if not out[0]:
        return (np.zeros(0, int),) + (np.zeros(0),) * 8
    return tuple(np.concatenate(v) for v in out)


def _rate(k, w, cw, sw, cphi, sphi, r, thd, par):
    """dF/dt = -sin th th' - r' th'^2 - 2 r th' th'' - k (r' - C0), th'' = -B0 sin(phi) th'.

    ``cw``, ``sw`` are cos(w t), sin(w t) at the sample times.
    """
    a0, a1, b0, _, c0, cc1, sc1 = par
    sin_th = sphi * cc1 - cphi * sc1
    rd = w * (a1 * cw - a0 * sw) + c0
    thdd = -b0 * sphi * thd
    return -sin_th * thd - rd * thd * thd - 2.0 * r * thd * thdd - k * (rd - c0)


def _force_rate(t, th_td, coef, k, C0, C1):
    """Leg force F (the expression of :func:`mdslip.leg_force`) and dF/dt at time t."""
    a0, a1, b0, _ = coef
    r, th, rd, thd = state(t, th_td, coef, k, C0, C1)
    w = math.sqrt(k)
    f = np.cos(th) - r * thd**2 - k * (a0 * np.cos(w * t) + a1 * np.sin(w * t))
    thdd = -b0 * np.sin(th + C1) * thd
    return f, -np.sin(th) * thd - rd * thd * thd - 2.0 * r * thd * thdd - k * (rd - C0)


def _newton(force_rate, x, lo, hi):
    """Safeguarded Newton for the leg-force root in each bracket [lo, hi], from x.

    ``force_rate(t, i)`` gives (F, dF/dt) of hoppers i.  Stops once the step is below
    ``NEWTON_TOL`` (quadratic convergence: the error after it is ~(w/2) tol^2 ~ 1e-13);
    a step leaving the bracket, which shrinks with the sign of F, becomes bisection.
    """
    x, lo, hi = x.copy(), lo.copy(), hi.copy()
    act = np.arange(x.size)
    for _ in range(NEWTON_ITER):
        if act.size == 0:
            break
        xa = x[act]
        f, df = force_rate(xa, act)
        pos = f > 0.0
        lo[act] = np.where(pos, xa, lo[act])
        hi[act] = np.where(pos, hi[act], xa)
        with np.errstate(invalid="ignore", divide="ignore"):
            xn = xa - f / df
        out = ~((xn >= lo[act]) & (xn <= hi[act]))
        xn = np.where(out, 0.5 * (lo[act] + hi[act]), xn)
        x[act] = xn
        act = act[~((f == 0.0) | (~out & (np.abs(xn - xa) <= NEWTON_TOL)))]
    return x


def _series(z):
    """(cos sqrt(-z), sin sqrt(-z)/sqrt(-z)) as power series in z, |z| <= 0.1 (error 1e-18).

    Entire in z: both signs (trigonometric and hyperbolic) with one formula.
    """
    c = 1.0 + z * (1 / 2 + z * (1 / 24 + z * (1 / 720 + z * (1 / 40320 + z * (
        1 / 3628800 + z * (1 / 479001600))))))
    s = 1.0 + z * (1 / 6 + z * (1 / 120 + z * (1 / 5040 + z * (1 / 362880 + z * (
        1 / 39916800 + z * (1 / 6227020800))))))
    return c, s


class _LocalForce:
    """Leg force F and dF/dt inside a bracket, continued from its left sample t_a.

    The scan gives cos phi, sin phi at t_a; the Riccati flow over d = t - t_a is the
    Moebius matrix [[C, a S/2], [-b S/2, C]] with C = cos(s d), S = sin(s d)/s,
    s^2 = ab/4 (see :mod:`riccati`), and cos/sin(w t) follow by angle addition, all as
    short power series (no transcendental function).  ``good`` marks the hoppers where
    the series converge fast (|s^2| d^2 <= 0.1) and the scan state is well conditioned;
    the others use the closed form.
    """

    def __init__(self, k, coef, C0, C1, t_a, width, cphi, sphi):
        a0, a1, b0, b1 = coef
        self.k, self.w = k, math.sqrt(k)
        self.a0, self.a1, self.b0, self.b1, self.C0 = a0, a1, b0, b1, C0
        self.C1, self.cc1, self.sc1 = C1, np.cos(C1), np.sin(C1)
        self.ha, self.hb = 0.5 * (b1 + b0), 0.5 * (b1 - b0)  # a/2, b/2
        self.q = self.ha * self.hb  # s^2 = ab/4
        self.t_a = t_a
        self.cw, self.sw = np.cos(self.w * t_a), np.sin(self.w * t_a)
        half = cphi >= 0.0  # tan(phi/2) = sin/(1 + cos) = (1 - cos)/sin, the better one
        self.num = np.where(half, sphi, 1.0 - cphi)
        self.den = np.where(half, 1.0 + cphi, sphi)
        with np.errstate(invalid="ignore"):
            self.good = ((np.abs(self.q) * width**2 <= 0.1) & (np.abs(b0) <= 50.0)
                         & (np.abs(C1) <= 1.0) & np.isfinite(self.q))  # |phi| < pi

    def _at(self, t, i):
        """cos phi, sin phi, cos wt, sin wt at time t for hoppers i."""
        d = t - self.t_a[i]
        c, s = _series(-self.q[i] * d * d)
        s *= d
        num, den = self.num[i], self.den[i]
        x = c * num + self.ha[i] * s * den
        y = c * den - self.hb[i] * s * num
        n2, d2 = x * x, y * y
        inv = 1.0 / (n2 + d2)
        wd = self.w * d
        cd, sd = _series(-wd * wd)
        sd *= wd
        return ((d2 - n2) * inv, 2.0 * x * y * inv, self.cw[i] * cd - self.sw[i] * sd,
                self.sw[i] * cd + self.cw[i] * sd)

    def __call__(self, t, i):
        """(F, dF/dt) at time t for hoppers i."""
        cphi, sphi, cw, sw = self._at(t, i)
        a0, a1, b0, C0 = self.a0[i], self.a1[i], self.b0[i], self.C0[i]
        cc1, sc1 = self.cc1[i], self.sc1[i]
        spring = a0 * cw + a1 * sw
        r = 1.0 - a0 + spring + C0 * t
        rd = self.w * (a1 * cw - a0 * sw) + C0
        thd = b0 * cphi + self.b1[i]
        f = cphi * cc1 + sphi * sc1 - r * thd * thd - self.k * spring
        sin_th = sphi * cc1 - cphi * sc1
        thdd = -b0 * sphi * thd
        return f, -sin_th * thd - rd * thd * thd - 2.0 * r * thd * thdd - self.k * (rd - C0)

    def state(self, t, i):
        """(r, theta, r', theta') at time t for hoppers i (eqs 19, 17, 20)."""
        cphi, sphi, cw, sw = self._at(t, i)
        a0, a1, C0 = self.a0[i], self.a1[i], self.C0[i]
        r = 1.0 - a0 + a0 * cw + a1 * sw + C0 * t
        rd = self.w * (a1 * cw - a0 * sw) + C0
        return r, np.arctan2(sphi, cphi) - self.C1[i], rd, self.b0[i] * cphi + self.b1[i]


def _samples(flow, par, t, k, w, C1):
    """Scan the chunk's samples: ``(F, r, cos phi, sin phi, th')`` rows and the checks.

    Also returns, per hopper, the first row with ``F <= 0`` (``CHUNK`` if none) and
    whether ``r <= 0`` (collapse) or ``cos th <= 0`` (leg horizontal, i.e. |th| >= pi/2)
    occurs at a row up to it, the prefix the scalar search checks.  Row by row on (n,)
    arrays, in place (cache-resident); stops early once every hopper has its first
    ``F <= 0`` row.  F and r are the expressions of :func:`mdslip.leg_force` and
    :func:`mdslip.state`.
    """
    a0, a1, b0, b1, c0, cc1, sc1 = par
    n = a0.size
    rows = np.empty((7, t.size, n))
    f, r, cphi, sphi, thd, num, den = rows
    ch, m12, m21 = flow.m
    x, y = flow.num.copy(), flow.den.copy()
    base = 1.0 - a0
    u, v, q, spring, cos_th = (np.empty(n) for _ in range(5))
    jneg = np.full(n, t.size)
    collapse = np.zeros(n, bool)
    # r >= 1 - A0 - hypot(A0, A1) + min(0, C0 t) (eq 19): skip the r <= 0 test if positive
    may_collapse = bool(np.any(base - np.hypot(a0, a1) + np.minimum(0.0, c0 * t[-1]) <= 0.0))
    mul, add, sub = np.multiply, np.add, np.subtract
    for j, (cw, sw, tj) in enumerate(zip(np.cos(w * t), np.sin(w * t), t, strict=True)):
        mul(ch, x, out=u)  # (x, y) <- M_h (x, y): the Moebius step
        u += mul(m12, y, out=v)
        mul(m21, x, out=v)
        y *= ch
        y += v
        x, u = u, x
        num[j], den[j] = x, y
        mul(x, x, out=v)  # cos phi = (y^2 - x^2)/(x^2 + y^2), sin phi = 2xy/(x^2 + y^2)
        mul(y, y, out=q)
        sub(q, v, out=cphi[j])
        q += v
        np.divide(1.0, q, out=q)
        cphi[j] *= q
        mul(x, y, out=sphi[j])
        sphi[j] *= q
        sphi[j] *= 2.0
        mul(cphi[j], cc1, out=cos_th)  # theta = phi - C1
        cos_th += mul(sphi[j], sc1, out=v)
        mul(b0, cphi[j], out=thd[j])  # eq 20
        thd[j] += b1
        mul(a0, cw, out=spring)  # r - (1 - A0 + C0 t), eq 19
        spring += mul(a1, sw, out=v)
        add(base, spring, out=r[j])
        r[j] += mul(c0, tj, out=v)
        mul(thd[j], thd[j], out=v)  # F = cos th - r th'^2 - k (A0 cos wt + A1 sin wt)
        v *= r[j]
        sub(cos_th, v, out=f[j])
        f[j] -= mul(spring, k, out=v)
        open_ = jneg == t.size  # this row is in the checked prefix
        if may_collapse:
            collapse |= open_ & (r[j] <= 0.0)
        jneg[open_ & (f[j] <= 0.0)] = j
        if j % 4 == 3:
            scale = np.hypot(x, y)  # keep the projective pair finite (real B2 grows it)
            x /= scale
            y /= scale
            if not np.any(jneg == t.size):
                break  # every hopper has its bracket; no later row is read
    flow.num, flow.den = x, y
    flow.renormalise()
    # theta is monotone (autonomous scalar flow): |theta| over the prefix is largest at
    # its first or last row, so the leg-horizontal check needs theta only there, on the
    # scalar map's branch theta = 2 atan2(num, den) - C1 (riccati.phi_of_t; a fast flow
    # can reach |theta| > 3 pi/2 by the first sample, so cos theta alone is not enough)
    last = np.minimum(jneg, j)
    cols = np.arange(n)
    th_first = 2.0 * np.arctan2(num[0], den[0]) - C1
    th_last = 2.0 * np.arctan2(num[last, cols], den[last, cols]) - C1
    horizontal = (np.abs(th_first) >= math.pi / 2) | (np.abs(th_last) >= math.pi / 2)
    return rows[:5], jneg, collapse, horizontal


class _Flow:
    """phi' = b0 cos phi + b1 sampled every ``h``: projective Moebius recurrence."""

    def __init__(self, b0, b1, phi0, h):
        a, b = b1 + b0, b1 - b0
        with np.errstate(invalid="ignore", over="ignore"):
            ch, sh = _cs(0.25 * a * b, np.full(a.shape, h))
        self.m = np.array([ch, 0.5 * a * sh, -0.5 * b * sh])  # [[ch, m12], [m21, ch]]
        self.num, self.den = np.tan(0.5 * phi0), np.ones(a.shape)

    def renormalise(self):
        """Rescale the projective pair (its growth is unbounded when B2 is real)."""
        scale = np.hypot(self.num, self.den)
        self.num, self.den = self.num / scale, self.den / scale

    def keep(self, mask):
        self.m = self.m[:, mask]
        self.num, self.den = self.num[mask], self.den[mask]


def _work(k, c, rd_td, th, coef, C0, C1, t_lo, rd_lo):
    """Stance work terms by 96-point Gauss-Legendre on :func:`mdslip.stance_power`."""

    def col(v):
        return np.asarray(v, float)[:, None]

    tt = np.where(np.isfinite(t_lo), t_lo, 0.0)[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        p_leg, p_hip, p_damp = stance_power(0.5 * tt * (_GL_X + 1.0), col(th),
                                            tuple(col(x) for x in coef), k, c, col(C0), col(C1))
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
