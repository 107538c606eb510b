"""Compiled closed form of the MD-SLIP stance (eqs 13-27, corrected eq 21) and its roots.

Holds the stance constants (:func:`stance_consts`, the packed tuple ``p``), the state at
stance time t (:func:`state`: the radial motion of eqs 13-19, the Riccati flow of theta
of eqs 20-27 as ``riccati.phi_of_t``), the leg force (eq 33) and its time derivative,
the leg-force root by brentq (:func:`force_root`), and the symmetric touchdown angle
(eqs 34-36: :func:`theta_at_bottom`, :func:`symmetric_theta_td`, the compiled
``MDSLIP.symmetric_theta_td``).

Units: dimensionless (paper Table 1; gravity 1, leg length 1, ``k`` the dimensionless
stiffness, ``C0`` the leg-length rate, ``C1`` the angle offset of the hip law).

Bit-identity contract: :func:`state` evaluates the scalar model's own closed-form
expressions (``mdslip.state``, ``riccati.phi_of_t``) in the same order; values differ
from numpy's only through ``tan``, ``tanh``, ``atan2`` (numpy may use SVML, numba the C
library: within an ulp or two), so stance values agree with the scalar map to rounding.
:func:`symmetric_theta_td` uses the scalar method's grid and brentq iterations.
"""
from __future__ import annotations

import math

from .flight import brent_iter, brent_set, brent_start
from .jit import kernel


# --------------------------------------------------------------------------- closed form
@kernel
def stance_consts(k, rd_td, th_td, thd_td, C0, C1):
    """(w, A0, A1, B0, B1, C0, C1, a/2, b/2, s^2, |s|, u0, k, cos C1, sin C1)."""
    w = math.sqrt(k)
    a0 = (math.cos(th_td) - thd_td * thd_td) / k
    a1 = (rd_td - C0) / w
    b0 = (2.0 * rd_td * thd_td - math.sin(th_td)) / (math.sin(th_td + C1) * thd_td)
    b1 = thd_td - b0 * math.cos(th_td + C1)
    a = b1 + b0
    b = b1 - b0
    q = 0.25 * a * b
    return (w, a0, a1, b0, b1, C0, C1, 0.5 * a, 0.5 * b, q, math.sqrt(abs(q)),
            math.tan(0.5 * (th_td + C1)), k, math.cos(C1), math.sin(C1))


@kernel
def state(t, p):
    """(r, theta, rdot, thetadot, cos wt, sin wt) at stance time t (mdslip.state)."""
    w, a0, a1, b0, b1, C0, C1 = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    cw = math.cos(w * t)
    sw = math.sin(w * t)
    r = 1.0 - a0 + a0 * cw + a1 * sw + C0 * t
    rd = w * (a1 * cw - a0 * sw) + C0
    num, den = pair(t, p)  # riccati.phi_of_t
    phi = 2.0 * math.atan2(num, den)
    return r, phi - C1, rd, b0 * math.cos(phi) + b1, cw, sw


@kernel
def force_r_th(t, p):
    """Leg force F (mdslip.leg_force), r and theta at stance time t."""
    r, th, _, thd, cw, sw = state(t, p)
    a0, a1, k = p[1], p[2], p[12]
    return math.cos(th) - r * (thd * thd) - k * (a0 * cw + a1 * sw), r, th


@kernel
def pair(t, p):
    """The projective pair (num, den) of riccati.phi_of_t at t (phi = 2 atan2(num, den))."""
    q, sq, u0, ha, hb = p[9], p[10], p[11], p[7], p[8]
    x = sq * t
    if q > 0.0:
        ratio = math.sin(x) / x
        cc = math.cos(x)
    else:
        ratio = math.tanh(x) / x
        cc = 1.0
    if x == 0.0:
        ratio = 1.0
    s = t * ratio
    return u0 * cc + ha * s, cc - hb * u0 * s


@kernel
def fast_state(t, p):
    """The closed form with cos/sin phi taken algebraically from the pair (no atan2, no
    cos phi): (r, r' - C0, cos phi, sin phi, theta', cos wt, sin wt, num, den)."""
    w, a0, a1, b0, b1, C0 = p[0], p[1], p[2], p[3], p[4], p[5]
    cw = math.cos(w * t)
    sw = math.sin(w * t)
    num, den = pair(t, p)
    n2 = num * num
    d2 = den * den
    inv = 1.0 / (n2 + d2)
    cphi = (d2 - n2) * inv
    sphi = 2.0 * num * den * inv
    r = 1.0 - a0 + a0 * cw + a1 * sw + C0 * t
    return r, w * (a1 * cw - a0 * sw), cphi, sphi, b0 * cphi + b1, cw, sw, num, den


@kernel
def rate(r, cphi, sphi, thd, cw, sw, p):
    """dF/dt = -sin th th' - r' th'^2 - 2 r th' th'' - k (r' - C0), th'' = -B0 sin phi th'."""
    w, a0, a1, b0, C0, k, cc1, sc1 = p[0], p[1], p[2], p[3], p[5], p[12], p[13], p[14]
    rd0 = w * (a1 * cw - a0 * sw)
    return (-(sphi * cc1 - cphi * sc1) * thd - (rd0 + C0) * thd * thd
            + 2.0 * r * thd * thd * b0 * sphi - k * rd0)


@kernel
def force_rate(t, p):
    """Leg force F and dF/dt from :func:`fast_state` (for root finding and checks).

    dF/dt = -sin th th' - r' th'^2 - 2 r th' th'' - k (r' - C0), th'' = -B0 sin phi th'.
    """
    r, _, cphi, sphi, thd, cw, sw, _, _ = fast_state(t, p)
    a0, a1, k, cc1, sc1 = p[1], p[2], p[12], p[13], p[14]
    f = cphi * cc1 + sphi * sc1 - r * (thd * thd) - k * (a0 * cw + a1 * sw)
    return f, rate(r, cphi, sphi, thd, cw, sw, p)


# --------------------------------------------------------------------------- roots
@kernel
def force_root(p, lo, hi):
    """scipy brentq (xtol = rtol = 1e-15, maxiter 200) of the leg force on [lo, hi]:
    the scalar map's own liftoff root finder (``mdslip._find_liftoff``)."""
    done, x, st = brent_start(lo, hi, force_r_th(lo, p)[0], force_r_th(hi, p)[0], True)
    if done:
        return x
    for _ in range(200):
        done, st = brent_iter(st, 1e-15, 1e-15, True)
        if done:
            break
        st = brent_set(st, force_r_th(st[1], p)[0])
    return st[1]


@kernel
def theta_at_bottom(z, ydot, k, theta_td):
    """Theta at the time of maximum compression (eq 34, C0 =
    C1 = 0) after touchdown on flat ground at ``theta_td``; nan if the toe cannot reach."""
    s = math.sin(theta_td)
    c = math.cos(theta_td)
    if z < c:
        return math.nan
    zd = -math.sqrt(2.0 * (z - c))
    rd = -ydot * s + zd * c
    thd = -ydot * c - zd * s
    p = stance_consts(k, rd, theta_td, thd, 0.0, 0.0)
    a0, a1 = p[1], p[2]
    t_b = (math.pi - math.acos(a0 / math.hypot(a0, a1))) / math.sqrt(k)
    return state(t_b, p)[1]


@kernel
def _sym_root(z, ydot, k, lo, hi):
    """scipy brentq (xtol = rtol = 1e-15, maxiter 100) of theta_at_bottom on [lo, hi]."""
    done, x, st = brent_start(lo, hi, theta_at_bottom(z, ydot, k, lo),
                              theta_at_bottom(z, ydot, k, hi), True)
    if done:
        return x
    for _ in range(100):
        done, st = brent_iter(st, 1e-15, 1e-15, True)
        if done:
            break
        st = brent_set(st, theta_at_bottom(z, ydot, k, st[1]))
    return st[1]


@kernel
def symmetric_theta_td(z, ydot, k, n_scan):
    """``MDSLIP.symmetric_theta_td``: the smallest root of theta(t_b) = 0 on the scalar
    method's grid, refined by its brentq (xtol = rtol = 1e-15); nan if none."""
    lowest = math.acos(z) + 1e-9 if z < 1.0 else 1e-4
    start = max(1e-4, lowest)
    stop = math.pi / 2 - 1e-4
    step = (stop - start) / (n_scan - 1)
    prev_x = start
    prev = theta_at_bottom(z, ydot, k, start)
    for i in range(1, n_scan):
        x = stop if i == n_scan - 1 else i * step + start
        v = theta_at_bottom(z, ydot, k, x)
        if math.isfinite(prev) and math.isfinite(v) and prev * v <= 0.0:
            return _sym_root(z, ydot, k, prev_x, x)
        prev = v
        prev_x = x
    return math.nan
