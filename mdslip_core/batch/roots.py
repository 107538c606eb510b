"""Vectorised root finding for the batch engine (one root per hopper)."""
from __future__ import annotations

import numpy as np

EPS = np.finfo(float).eps


def illinois(fun, a, b, fa, fb, xtol=1e-15, ftol=0.0, maxiter=200):
    """Roots of ``fun`` on brackets ``[a, b]`` (arrays, ``fa > 0 >= fb`` or the reverse).

    ``fun(x, idx)`` evaluates hopper(s) ``idx`` at ``x`` (1-D arrays).  Illinois-modified
    regula falsi with a bisection fallback whenever an estimate leaves the bracket;
    stops per hopper when the bracket, or the last step, is below ``xtol + 4 eps |x|``
    or ``|f| <= ftol`` (set ``ftol`` to the rounding level of ``f``: regula falsi
    crawls once ``f`` is noise).  The default tolerance is that of the scalar maps'
    ``brentq(xtol=1e-15, rtol=1e-15)``.
    """
    a, b = np.array(a, float), np.array(b, float)
    fa, fb = np.array(fa, float), np.array(fb, float)
    x = np.where(fa == 0.0, a, b)
    side = np.zeros(a.shape, int)  # which end was kept last: -1 a, +1 b
    act = np.flatnonzero((fa != 0.0) & (fb != 0.0))
    for _ in range(maxiter):
        if act.size == 0:
            break
        aa, bb, fA, fB = a[act], b[act], fa[act], fb[act]
        with np.errstate(invalid="ignore", divide="ignore"):
            xm = bb - fB * (bb - aa) / (fB - fA)
        lo, hi = np.minimum(aa, bb), np.maximum(aa, bb)
        xm = np.where((xm > lo) & (xm < hi), xm, 0.5 * (aa + bb))
        fm = fun(xm, act)
        step = np.abs(xm - x[act])
        x[act] = xm
        same_b = np.sign(fm) == np.sign(fB)
        # replace b: keep a; halve fa if a was kept twice in a row
        kb = act[same_b]
        b[kb], fb[kb] = xm[same_b], fm[same_b]
        fa[kb] = np.where(side[kb] == -1, 0.5 * fa[kb], fa[kb])
        side[kb] = -1
        ka = act[~same_b]
        a[ka], fa[ka] = xm[~same_b], fm[~same_b]
        fb[ka] = np.where(side[ka] == 1, 0.5 * fb[ka], fb[ka])
        side[ka] = 1
        tol = xtol + 4.0 * EPS * np.abs(xm)
        width = np.abs(b[act] - a[act])
        done = (np.abs(fm) <= ftol) | (np.minimum(width, step) <= tol) | ~np.isfinite(fm)
        act = act[~done]
    return x


def hermite_root(dt, f0, f1, d0, d1, iters=4):
    """Root, as a fraction s in [0, 1] of the bracket, of the cubic Hermite interpolant
    with values f0, f1 and slopes d0, d1 at the bracket ends (width dt): a Newton start."""
    m0, m1 = d0 * dt, d1 * dt
    s = np.clip(f0 / (f0 - f1), 0.0, 1.0)
    for _ in range(iters):
        s2, s3 = s * s, s * s * s
        p = (2 * s3 - 3 * s2 + 1) * f0 + (s3 - 2 * s2 + s) * m0 + (3 * s2 - 2 * s3) * f1 \
            + (s3 - s2) * m1
        dp = (6 * s2 - 6 * s) * (f0 - f1) + (3 * s2 - 4 * s + 1) * m0 + (3 * s2 - 2 * s) * m1
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.clip(s - p / dp, 0.0, 1.0)
    return np.where(np.isfinite(s), s, 0.5)
