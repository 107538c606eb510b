"""Compiled flight phases shared by every model: descent to touchdown, ascent to apex.

Holds what the stance kernels of :mod:`.mdslip` (MD-SLIP) and :mod:`.hopper` (SLIP,
TD-SLIP through :mod:`.ode_stance`) have in common:

* the failure codes (the integers of :class:`mdslip_core.Failure`), the horizons and the
  fields of the full stride record (:data:`FIELDS`, ``F_*`` indices);
* :func:`descent` (``flight.apex_to_touchdown``) and :func:`touchdown_into` (the
  touchdown state of eqs 7-8: toe position, ``r'_td``, ``th'_td``);
* :func:`ascend` (``hopper._ascend``: liftoff checks and the ballistic apex, eq 9);
* :func:`brent_iter`, the iteration of scipy's ``brentq`` (``scipy/optimize/Zeros/
  brentq.c``) in reverse-communication form, so each root finder of the engine (toe gap,
  leg force, symmetric angle, ODE events) runs the same iteration on its own function.

Units: dimensionless (paper Table 1: lengths in leg lengths ``l0``, time in
``sqrt(l0 / g)``, gravity 1).

Bit-identity contract: the descent evaluates the scalar map's toe gap on its own grid
``linspace(0, t_end, n + 1)`` and refines it with the same brentq iterations
(``xtol = rtol = 1e-15``), with heights from :func:`.terrain.height` (the Python
``terrain.height`` bits), so touchdown times are the scalar map's bits.  Samples are
skipped only where the gap is provably positive (toe above ``terrain.zmax``; or within
``g / (2 (t_end + L ydot))`` of a sample with gap ``g``, ``L`` the encoded slope bound).
Kernels use ``error_model="numpy"`` (IEEE division: x/0 gives inf/nan, no exception).
"""
from __future__ import annotations

import math

import numpy as np

from mdslip_core.limits import FLIGHT_HORIZON, STANCE_HORIZON, TAU0_MAX  # noqa: F401  (re-exported)

from .jit import kernel
from .terrain import FLAT, height

CLEARANCE_SAMPLES = 129  #: as ``hopper._body_clearance``
SKIP_MARGIN = 1e-9  #: a toe/body this far above ``zmax`` cannot touch the ground
HALF_PI = math.pi / 2

# failure codes (mdslip_core.Failure)
NONE, APEX_BELOW_TOUCHDOWN, BODY_HIT_GROUND, LEG_HORIZONTAL = 0, 1, 2, 3
FORWARD_REVERSAL, NO_LIFTOFF, NO_FLIGHT, INVALID_CONTROL, NO_TOUCHDOWN = 4, 5, 6, 7, 8

# fields of a full stride record (``row``), shared by every model
(F_Z, F_YD, F_Y, F_TST, F_TD, F_TUP, F_RD_TD, F_THD_TD, F_YTOE, F_ZTOE, F_R, F_TH, F_RD,
 F_THD, F_LEG, F_HIP, F_DAMP, F_UNLOAD, F_POS) = range(19)
NFIELD = 19
FIELDS = ("z", "ydot", "y", "t_stance", "t_flight_down", "t_flight_up", "rdot_td",
          "thetadot_td", "y_toe", "z_toe", "r_lo", "theta_lo", "rdot_lo", "thetadot_lo",
          "leg", "hip", "damping", "unload", "positive")


# --------------------------------------------------------------------------- brentq
@kernel
def brent_start(xa, xb, fa, fb, signbit):
    """brentq's entry checks: (done, root, state).  ``done`` with ``root`` a bracket end
    where f is 0, or nan where f has no sign change (scipy raises); otherwise ``state``
    starts :func:`brent_iter`.  ``signbit``: sign test by the sign bit (as brentq.c) or
    by ``f < 0`` (they differ for nan only)."""
    state = (xa, xb, 0.0, fa, fb, 0.0, 0.0, 0.0)
    if fa == 0.0:
        return True, xa, state
    if fb == 0.0:
        return True, xb, state
    if _same_sign(fa, fb, signbit):
        return True, math.nan, state
    return False, math.nan, state


@kernel
def _same_sign(a, b, signbit):
    if signbit:
        return np.signbit(a) == np.signbit(b)
    return (a < 0.0) == (b < 0.0)


@kernel
def brent_iter(state, xtol, rtol, signbit):
    """One iteration of brentq.c, step for step, on ``state`` = (xpre, xcur, xblk, fpre,
    fcur, fblk, spre, scur) with ``fcur`` the value at ``xcur``.

    Returns ``(done, state)``: ``done``: ``state[1]`` is the root; otherwise the caller
    sets ``fcur = f(state[1])`` and iterates again.
    """
    xpre, xcur, xblk, fpre, fcur, fblk, spre, scur = state
    if fpre != 0.0 and fcur != 0.0 and not _same_sign(fpre, fcur, signbit):
        xblk = xpre
        fblk = fpre
        spre = scur = xcur - xpre
    if abs(fblk) < abs(fcur):
        xpre = xcur
        xcur = xblk
        xblk = xpre
        fpre = fcur
        fcur = fblk
        fblk = fpre
    delta = (xtol + rtol * abs(xcur)) / 2
    sbis = (xblk - xcur) / 2
    if fcur == 0.0 or abs(sbis) < delta:
        return True, (xpre, xcur, xblk, fpre, fcur, fblk, spre, scur)
    if abs(spre) > delta and abs(fcur) < abs(fpre):
        if xpre == xblk:
            stry = -fcur * (xcur - xpre) / (fcur - fpre)  # interpolate
        else:
            dpre = (fpre - fcur) / (xpre - xcur)  # extrapolate
            dblk = (fblk - fcur) / (xblk - xcur)
            stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
            spre = scur
            scur = stry
        else:
            spre = sbis
            scur = sbis
    else:
        spre = sbis
        scur = sbis
    xpre = xcur
    fpre = fcur
    if abs(scur) > delta:
        xcur += scur
    else:
        xcur += delta if sbis > 0 else -delta
    return False, (xpre, xcur, xblk, fpre, fcur, fblk, spre, scur)


@kernel
def brent_set(state, fcur):
    """``state`` with ``fcur`` (the function at ``state[1]``) set."""
    return (state[0], state[1], state[2], state[3], fcur, state[5], state[6], state[7])


# --------------------------------------------------------------------------- descent
@kernel
def linspace_at(j, stop, n):
    """Sample j of np.linspace(0.0, stop, n + 1)."""
    if j == n:
        return stop
    step = stop / n
    if step == 0.0:
        return (j / n) * stop
    return j * step + 0.0


@kernel
def _gap(t, z, yd, y, s, c, kind, tp):
    """Toe height above the ground at flight time t after the apex."""
    return z - 0.5 * t * t - c - height(kind, tp, y + yd * t + s)


@kernel
def _gap_root(lo, hi, z, yd, y, s, c, kind, tp):
    """scipy brentq (xtol = rtol = 1e-15, maxiter 100) of the toe gap on [lo, hi]."""
    done, x, st = brent_start(lo, hi, _gap(lo, z, yd, y, s, c, kind, tp),
                              _gap(hi, z, yd, y, s, c, kind, tp), True)
    if done:
        return x
    for _ in range(100):
        done, st = brent_iter(st, 1e-15, 1e-15, True)
        if done:
            break
        st = brent_set(st, _gap(st[1], z, yd, y, s, c, kind, tp))
    return st[1]


@kernel
def descent(z, yd, y, s, c, kind, tp):
    """(t_touchdown, failure) of flight.apex_to_touchdown (``s, c`` = sin, cos theta_td)."""
    g0 = z - 0.5 * 0.0 * 0.0 - c - height(kind, tp, y + yd * 0.0 + s)
    if g0 < 0.0:
        return math.nan, APEX_BELOW_TOUCHDOWN
    if kind == FLAT and tp[3] == 0.0:
        return math.sqrt(2.0 * g0), NONE
    zmin, zmax, res, slope = tp[0], tp[1], tp[2], tp[4]
    if math.isfinite(zmin):
        t_end = math.sqrt(2.0 * max(z - c - zmin, 0.0)) + 1e-9
    else:
        t_end = FLIGHT_HORIZON
    dt = min(0.01, res / (4.0 * max(abs(yd), 1e-9)))
    n = max(int(math.ceil(t_end / dt)), 1)
    bound = zmax + SKIP_MARGIN
    # samples are skipped only where the gap is provably positive: (a) the toe is above
    # zmax (start at the first sample below it; a is decreasing), or (b) after a sample
    # with gap g, the gap stays > g/2 for g / (2 (t_end + slope ydot)) in time, since
    # |d(z - t^2/2)/dt| <= t_end and |d height/dt| <= slope ydot
    j = 0
    if math.isfinite(bound) and z - c > bound:
        j = min(max(int(math.sqrt(2.0 * (z - c - bound)) / (t_end / n)) - 1, 0), n)
        while j > 0 and not (z - 0.5 * linspace_at(j - 1, t_end, n) ** 2 - c > bound):
            j -= 1
    rate = t_end + slope * abs(yd)
    while j <= n:
        t = linspace_at(j, t_end, n)
        a = z - 0.5 * t * t - c
        if a > bound:
            j += 1
            continue  # the toe is above every ground point: gap > 0
        g = a - height(kind, tp, y + yd * t + s)
        if g <= 0.0:
            if j == 0:
                return 0.0, NONE
            lo = linspace_at(j - 1, t_end, n)
            return _gap_root(lo, t, z, yd, y, s, c, kind, tp), NONE
        skip = 1
        if g > 1e-9 and rate > 0.0:
            m = 0.5 * g / (rate * dt)  # dt >= the grid step t_end / n
            if m > 2.0:
                skip = int(min(m, 1e9))
        j += skip
    return math.nan, NO_TOUCHDOWN


@kernel
def touchdown_into(z, ydot, y, theta_td, kind, tp, row):
    """Clear ``row`` (nan), run the descent and record the touchdown (eqs 7-8).

    Returns ``(failure, rdot_td, thetadot_td, y_toe, z_toe)``.
    """
    for i in range(NFIELD):
        row[i] = math.nan
    s = math.sin(theta_td)
    co = math.cos(theta_td)
    t_d, fail = descent(z, ydot, y, s, co, kind, tp)
    if fail != NONE:
        return fail, math.nan, math.nan, math.nan, math.nan
    y_toe = y + ydot * t_d + s
    z_toe = z - 0.5 * t_d * t_d - co
    zd = -t_d
    rd_td = -ydot * s + zd * co
    thd_td = -ydot * co - zd * s
    row[F_TD] = t_d
    row[F_RD_TD] = rd_td
    row[F_THD_TD] = thd_td
    row[F_YTOE] = y_toe
    row[F_ZTOE] = z_toe
    return NONE, rd_td, thd_td, y_toe, z_toe


# --------------------------------------------------------------------------- ascent
@kernel
def liftoff_velocity(r, th, rd, thd):
    """(sin th, cos th, y', z') of the liftoff state (``model.polar_to_cartesian``)."""
    sn = math.sin(th)
    cs = math.cos(th)
    return sn, cs, -rd * sn - r * cs * thd, rd * cs - r * sn * thd


@kernel
def ascend(r, th, rd, thd, y_toe, z_toe, row):
    """``hopper._ascend`` from the liftoff state: failure code; next apex into ``row``."""
    sn, cs, yd, zdot = liftoff_velocity(r, th, rd, thd)
    if yd < 0.0:
        return FORWARD_REVERSAL
    if zdot <= 0.0:
        return NO_FLIGHT
    z_lo = z_toe + r * cs
    y_lo = y_toe + -r * sn
    row[F_Z] = z_lo + 0.5 * zdot * zdot
    row[F_YD] = yd
    row[F_Y] = y_lo + yd * zdot
    row[F_TUP] = zdot
    return NONE
