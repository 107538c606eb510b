"""Compiled MD-SLIP apex -> apex stride (numba ``@njit(cache=True, error_model="numpy")``).

One stride repeats the algorithm of the scalar map ``MDSLIP(k, c).apex_map``
(descent, stance law, liftoff search, failure checks, ascent), so failure codes and
values agree with it hopper by hopper:

* descent: closed form on flat ground; otherwise the first non-positive toe gap
  on the scalar map's grid ``linspace(0, t_end, n + 1)``, refined by a port of
  scipy's ``brentq`` (same iterations, ``xtol = rtol = 1e-15``): touchdown times are
  the scalar map's bits.  Samples whose gap is provably positive are not evaluated
  (toe above ``terrain.zmax``; or within ``g / (2 (t_end + L ydot))`` of a sample
  with gap ``g``, ``L`` the encoded slope bound);
* stance: the closed form of eqs 13-27 (corrected eq 21) with the same liftoff
  search as ``mdslip._find_liftoff``: chunks of 32 samples ``t0 + h j``,
  ``h = pi / (32 sqrt k)``, the leg checks (``r <= 0``, ``|theta| >= pi/2``) on the
  samples up to the first ``F <= 0``, then the root of the leg force.  The samples
  are scanned by recurrences (rotation for ``w t``, the Moebius step for theta);
  every decision closer than ``GUARD`` to its threshold is re-made in closed form and
  each chunk is verified against the closed form, so the decisions, hence the
  liftoff bracket, are the closed form's.  The root in the bracket: safeguarded
  Newton on the closed-form F from a cubic Hermite guess (2-3 evaluations instead of
  brentq's ~10; brentq where a chunk had to be redone in closed form);
* body clearance on rough terrain at the scalar map's 129 stance samples (skipped
  when a lower bound of the body height is above ``terrain.zmax``);
* ascent: the liftoff checks of ``hopper._ascend`` and the ballistic apex (liftoff
  state in the scalar map's own closed-form expressions).

Differences from the scalar map: the liftoff root finder (Newton instead of
brentq, both converged to rounding) and ``tan``, ``tanh``, ``atan2`` (numpy uses
SVML on AVX-512 machines, numba the C library; both within an ulp or two), so
results agree to rounding (~1e-14), not bit for bit.

Failure codes are the integers of :class:`mdslip_core.Failure`.  Kernels use
``error_model="numpy"`` (IEEE division: x/0 gives inf/nan as in numpy, no exception).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .terrain import FLAT, height

STANCE_HORIZON = 20.0  #: as ``hopper.STANCE_HORIZON``
FLIGHT_HORIZON = 50.0  #: as ``flight.FLIGHT_HORIZON``
CLEARANCE_SAMPLES = 129  #: as ``hopper._body_clearance``
CHUNK = 32  #: liftoff search samples per pass, as ``mdslip._find_liftoff``
SKIP_MARGIN = 1e-9  #: a toe/body this far above ``zmax`` cannot touch the ground
GUARD = 1e-8  #: fast-scan values this close to a threshold are recomputed in closed form
VERIFY = 1e-10  #: largest fast-scan error accepted (checked at each chunk's last sample)
NEWTON_STEP = 1e-8  #: liftoff Newton stops after a relative step below this: the error
#: left is ~ |F''/(2 F')| step^2 ~ 1e-16 t (quadratic convergence)
HALF_PI = math.pi / 2

# failure codes (mdslip_core.Failure)
NONE, APEX_BELOW_TOUCHDOWN, BODY_HIT_GROUND, LEG_HORIZONTAL = 0, 1, 2, 3
FORWARD_REVERSAL, NO_LIFTOFF, NO_FLIGHT, INVALID_CONTROL, NO_TOUCHDOWN = 4, 5, 6, 7, 8

_GAP, _FORCE, _SYM = 0, 1, 2  # what _brentq solves


# --------------------------------------------------------------------------- closed form
@njit(cache=True, error_model="numpy")
def _stance_consts(k, rd_td, th_td, thd_td, C0, C1):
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


@njit(cache=True, error_model="numpy")
def _state(t, p):
    """(r, theta, rdot, thetadot, cos wt, sin wt) at stance time t (mdslip.state)."""
    w, a0, a1, b0, b1, C0, C1, ha, hb, q, sq, u0 = p[:12]
    cw = math.cos(w * t)
    sw = math.sin(w * t)
    r = 1.0 - a0 + a0 * cw + a1 * sw + C0 * t
    rd = w * (a1 * cw - a0 * sw) + C0
    # riccati.phi_of_t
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
    phi = 2.0 * math.atan2(u0 * cc + ha * s, cc - hb * u0 * s)
    return r, phi - C1, rd, b0 * math.cos(phi) + b1, cw, sw


@njit(cache=True, error_model="numpy")
def _force_r_th(t, p):
    """Leg force F (mdslip.leg_force), r and theta at stance time t."""
    r, th, _, thd, cw, sw = _state(t, p)
    a0, a1, k = p[1], p[2], p[12]
    return math.cos(th) - r * (thd * thd) - k * (a0 * cw + a1 * sw), r, th


@njit(cache=True, error_model="numpy")
def _pair(t, p):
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


@njit(cache=True, error_model="numpy")
def _fast_state(t, p):
    """The closed form with cos/sin phi taken algebraically from the pair (no atan2, no
    cos phi): (r, r' - C0, cos phi, sin phi, theta', cos wt, sin wt, num, den)."""
    w, a0, a1, b0, b1, C0 = p[0], p[1], p[2], p[3], p[4], p[5]
    cw = math.cos(w * t)
    sw = math.sin(w * t)
    num, den = _pair(t, p)
    n2 = num * num
    d2 = den * den
    inv = 1.0 / (n2 + d2)
    cphi = (d2 - n2) * inv
    sphi = 2.0 * num * den * inv
    r = 1.0 - a0 + a0 * cw + a1 * sw + C0 * t
    return r, w * (a1 * cw - a0 * sw), cphi, sphi, b0 * cphi + b1, cw, sw, num, den


@njit(cache=True, error_model="numpy")
def _rate(r, cphi, sphi, thd, cw, sw, p):
    """dF/dt = -sin th th' - r' th'^2 - 2 r th' th'' - k (r' - C0), th'' = -B0 sin phi th'."""
    w, a0, a1, b0, C0, k, cc1, sc1 = p[0], p[1], p[2], p[3], p[5], p[12], p[13], p[14]
    rd0 = w * (a1 * cw - a0 * sw)
    return (-(sphi * cc1 - cphi * sc1) * thd - (rd0 + C0) * thd * thd
            + 2.0 * r * thd * thd * b0 * sphi - k * rd0)


@njit(cache=True, error_model="numpy")
def _force_rate(t, p):
    """Leg force F and dF/dt from :func:`_fast_state` (for root finding and checks).

    dF/dt = -sin th th' - r' th'^2 - 2 r th' th'' - k (r' - C0), th'' = -B0 sin phi th'.
    """
    r, _, cphi, sphi, thd, cw, sw, _, _ = _fast_state(t, p)
    a0, a1, k, cc1, sc1 = p[1], p[2], p[12], p[13], p[14]
    f = cphi * cc1 + sphi * sc1 - r * (thd * thd) - k * (a0 * cw + a1 * sw)
    return f, _rate(r, cphi, sphi, thd, cw, sw, p)


# --------------------------------------------------------------------------- root finding
@njit(cache=True, error_model="numpy")
def theta_at_bottom(z, ydot, k, theta_td):
    """``MDSLIP._theta_at_bottom``: theta at the time of maximum compression (eq 34, C0 =
    C1 = 0) after touchdown on flat ground at ``theta_td``; nan if the toe cannot reach."""
    s = math.sin(theta_td)
    c = math.cos(theta_td)
    if z < c:
        return math.nan
    zd = -math.sqrt(2.0 * (z - c))
    rd = -ydot * s + zd * c
    thd = -ydot * c - zd * s
    p = _stance_consts(k, rd, theta_td, thd, 0.0, 0.0)
    a0, a1 = p[1], p[2]
    t_b = (math.pi - math.acos(a0 / math.hypot(a0, a1))) / math.sqrt(k)
    return _state(t_b, p)[1]


@njit(cache=True, error_model="numpy")
def symmetric_theta_td(z, ydot, k, n_scan):
    """``MDSLIP.symmetric_theta_td``: the smallest root of theta(t_b) = 0 on the scalar
    method's grid, refined by its brentq (xtol = rtol = 1e-15); nan if none."""
    lowest = math.acos(z) + 1e-9 if z < 1.0 else 1e-4
    start = max(1e-4, lowest)
    stop = math.pi / 2 - 1e-4
    step = (stop - start) / (n_scan - 1)
    prev_x = start
    prev = theta_at_bottom(z, ydot, k, start)
    p = (z, ydot, k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(1, n_scan):
        x = stop if i == n_scan - 1 else i * step + start
        v = theta_at_bottom(z, ydot, k, x)
        if math.isfinite(prev) and math.isfinite(v) and prev * v <= 0.0:
            return _brentq(_SYM, p, FLAT, np.empty(0), prev_x, x, 1e-15, 1e-15, 100)
        prev = v
        prev_x = x
    return math.nan


@njit(cache=True, error_model="numpy")
def _eval(mode, x, p, kind, tp):
    if mode == _FORCE:
        return _force_r_th(x, p)[0]
    if mode == _SYM:
        return theta_at_bottom(p[0], p[1], p[2], x)
    z, yd, y, s, c = p[0], p[1], p[2], p[3], p[4]
    return z - 0.5 * x * x - c - height(kind, tp, y + yd * x + s)


@njit(cache=True, error_model="numpy")
def _brentq(mode, p, kind, tp, xa, xb, xtol, rtol, maxiter):
    """scipy.optimize.brentq (scipy/optimize/Zeros/brentq.c), step for step.

    Returns nan where scipy raises (no sign change); the last iterate on
    non-convergence (scipy raises RuntimeError; never seen with maxiter = 200).
    """
    xpre, xcur = xa, xb
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    fpre = _eval(mode, xpre, p, kind, tp)
    fcur = _eval(mode, xcur, p, kind, tp)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if np.signbit(fpre) == np.signbit(fcur):
        return math.nan
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and np.signbit(fpre) != np.signbit(fcur):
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
            return xcur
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
        fcur = _eval(mode, xcur, p, kind, tp)
    return xcur


@njit(cache=True, error_model="numpy")
def _linspace_at(j, stop, n):
    """Sample j of np.linspace(0.0, stop, n + 1)."""
    if j == n:
        return stop
    step = stop / n
    if step == 0.0:
        return (j / n) * stop
    return j * step + 0.0


# --------------------------------------------------------------------------- phases
@njit(cache=True, error_model="numpy")
def _descent(z, yd, y, s, c, kind, tp):
    """(t_touchdown, failure) of flight.apex_to_touchdown."""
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
        while j > 0 and not (z - 0.5 * _linspace_at(j - 1, t_end, n) ** 2 - c > bound):
            j -= 1
    rate = t_end + slope * abs(yd)
    while j <= n:
        t = _linspace_at(j, t_end, n)
        a = z - 0.5 * t * t - c
        if a > bound:
            j += 1
            continue  # the toe is above every ground point: gap > 0
        g = a - height(kind, tp, y + yd * t + s)
        if g <= 0.0:
            if j == 0:
                return 0.0, NONE
            p = (z, yd, y, s, c, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            lo = _linspace_at(j - 1, t_end, n)
            return _brentq(_GAP, p, kind, tp, lo, t, 1e-15, 1e-15, 100), NONE
        skip = 1
        if g > 1e-9 and rate > 0.0:
            m = 0.5 * g / (rate * dt)  # dt >= the grid step t_end / n
            if m > 2.0:
                skip = int(min(m, 1e9))
        j += skip
    return math.nan, NO_TOUCHDOWN


@njit(cache=True, error_model="numpy")
def _scan_exact(p, t0, h):
    """One chunk of the liftoff search in closed form: (neg, collapse, horizontal)."""
    neg = -1
    collapse = False
    horizontal = False
    for j in range(CHUNK):
        f, r, th = _force_r_th(t0 + h * (j + 1.0), p)
        if r <= 0.0:
            collapse = True
        if abs(th) >= HALF_PI:
            horizontal = True
        if f <= 0.0:
            neg = j
            break
    return neg, collapse, horizontal


@njit(cache=True, error_model="numpy")
def _scan_fast(p, t0, h, rot, mob, state):
    """The chunk of :func:`_scan_exact` by recurrences (no transcendental per sample).

    cos/sin(w t) advance by a rotation and the pair (num, den) by the Moebius matrix
    of one step (riccati: M(h)^j = M(j h) up to a positive factor, so atan2 keeps the
    closed form's branch).  A sample whose F or r is within GUARD of zero is
    re-evaluated in closed form; theta, monotone, is checked at the first and last
    sample of the prefix only; and the closed form at the last sample must agree to
    VERIFY (error growth is linear in the step count), otherwise ``ok`` is False and
    the caller redoes the chunk exactly.

    ``state`` is (cos w t0, sin w t0, num, den) at t0, carried from chunk to chunk.
    Returns (neg, collapse, horizontal, ok, F, F', F, F', state) with F, F' at the
    last two samples (previous, last) for the root's starting guess.
    """
    a0, a1, b0, b1, C0, C1 = p[1], p[2], p[3], p[4], p[5], p[6]
    k = p[12]
    cr, sr = rot
    m11, m12, m21 = mob
    cc1, sc1 = p[13], p[14]
    cw, sw, num, den = state
    base = 1.0 - a0
    neg = -1
    collapse = False
    f = r = cphi = sphi = thd = 0.0
    f_prev = r_prev = c_prev = s_prev = thd_prev = cw_prev = sw_prev = math.nan
    t = t0
    th_first = 0.0
    for j in range(CHUNK):
        f_prev, r_prev, c_prev, s_prev, thd_prev, cw_prev, sw_prev = f, r, cphi, sphi, thd, \
            cw, sw
        t = t0 + h * (j + 1.0)
        cw, sw = cw * cr - sw * sr, sw * cr + cw * sr
        num, den = m11 * num + m12 * den, m21 * num + m11 * den
        n2 = num * num
        d2 = den * den
        inv = 1.0 / (n2 + d2)
        if j == 0:
            th_first = 2.0 * math.atan2(num, den) - C1
        cphi = (d2 - n2) * inv
        sphi = 2.0 * num * den * inv
        thd = b0 * cphi + b1
        spring = a0 * cw + a1 * sw
        r = base + spring + C0 * t
        f = cphi * cc1 + sphi * sc1 - r * (thd * thd) - k * spring
        if abs(f) < GUARD or abs(r) < GUARD:
            f, r, _ = _force_r_th(t, p)
        if r <= 0.0:
            collapse = True
        if f <= 0.0:
            neg = j
            break
    th_last = 2.0 * math.atan2(num, den) - C1
    sc = 1.0 / math.sqrt(num * num + den * den)  # keep the projective pair O(1): it
    num *= sc  # grows by at most |M(h)| per step (an overflow fails the verification)
    den *= sc
    # verify against the closed form at the last sample: F, r and the pair's direction
    # (the direction, not phi mod 2 pi, fixes theta's branch)
    r_e, _, c_e, s_e, thd_e, cw_e, sw_e, n_e, d_e = _fast_state(t, p)
    f_e = c_e * cc1 + s_e * sc1 - r_e * (thd_e * thd_e) - k * (a0 * cw_e + a1 * sw_e)
    sc = 1.0 / math.sqrt(n_e * n_e + d_e * d_e)
    ok = abs(f_e - f) <= VERIFY and abs(r_e - r) <= VERIFY \
        and abs(n_e * sc - num) <= VERIFY and abs(d_e * sc - den) <= VERIFY
    # theta is monotone (autonomous scalar flow), so its samples in the prefix lie
    # between the first and the last one: |theta| >= pi/2 at some sample iff at an end
    # (ends within GUARD of pi/2: not decided here, the chunk is redone exactly)
    horizontal = max(abs(th_first), abs(th_last)) >= HALF_PI
    near = abs(abs(th_first) - HALF_PI) < GUARD or abs(abs(th_last) - HALF_PI) < GUARD
    ok = ok and not near
    df = _rate(r, cphi, sphi, thd, cw, sw, p)
    df_prev = _rate(r_prev, c_prev, s_prev, thd_prev, cw_prev, sw_prev, p) if j > 0 else math.nan
    return neg, collapse, horizontal, ok, f_prev, df_prev, f, df, (cw, sw, num, den)


@njit(cache=True, error_model="numpy")
def _hermite_guess(lo, hi, f0, f1, d0, d1):
    """Root in [lo, hi] of the cubic Hermite interpolant of (F, F') at the ends."""
    dt = hi - lo
    m0 = d0 * dt
    m1 = d1 * dt
    s = f0 / (f0 - f1)
    s = min(max(s, 0.0), 1.0)
    for _ in range(4):
        s2 = s * s
        s3 = s2 * s
        pv = ((2 * s3 - 3 * s2 + 1) * f0 + (s3 - 2 * s2 + s) * m0 + (3 * s2 - 2 * s3) * f1
              + (s3 - s2) * m1)
        dp = (6 * s2 - 6 * s) * (f0 - f1) + (3 * s2 - 4 * s + 1) * m0 + (3 * s2 - 2 * s) * m1
        s = min(max(s - pv / dp, 0.0), 1.0)
    if not math.isfinite(s):
        s = 0.5
    return lo + s * dt


@njit(cache=True, error_model="numpy")
def _newton_root(p, lo, hi, x):
    """Leg-force root in [lo, hi] (F(lo) > 0 >= F(hi)) by safeguarded Newton from x.

    The bracket shrinks with the sign of F; a step leaving it bisects.  Converged after
    a Newton step below NEWTON_STEP x: quadratic convergence leaves an error of order
    (F''/F') step^2, below rounding.
    """
    for _ in range(200):
        f, df = _force_rate(x, p)
        if f == 0.0:
            return x
        if f > 0.0:
            lo = x
        else:
            hi = x
        xn = x - f / df
        if xn >= lo and xn <= hi:  # (a step below an ulp gives xn == x == lo or hi)
            if abs(xn - x) <= NEWTON_STEP * x:
                return xn
        else:
            xn = 0.5 * (lo + hi)
            if xn <= lo or xn >= hi:
                return x  # the bracket is down to adjacent floats
        x = xn
    return x


@njit(cache=True, error_model="numpy")
def _liftoff(p, horizon):
    """(failure, t_liftoff) of mdslip._find_liftoff."""
    k, w, ha, hb, q, sq = p[12], p[0], p[7], p[8], p[9], p[10]
    h = math.pi / (32.0 * math.sqrt(k))
    rot = (math.cos(w * h), math.sin(w * h))
    x = sq * h  # one Moebius step (riccati._cs at t = h)
    if q > 0.0:
        cm, sm = math.cos(x), h * (math.sin(x) / x if x != 0.0 else 1.0)
    else:
        cm, sm = 1.0, h * (math.tanh(x) / x if x != 0.0 else 1.0)
    mob = (cm, ha * sm, -hb * sm)
    fast = math.isfinite(cm) and math.isfinite(sm) and math.isfinite(p[3]) \
        and math.isfinite(p[4]) and math.isfinite(p[11])
    t0 = 0.0
    first = True
    f_end = d_end = math.nan  # F, F' at the last sample of the previous chunk
    state = (1.0, 0.0, p[11], 1.0)  # cos w t, sin w t, num, den at t = 0
    while t0 < horizon:
        ok = False
        if fast:
            neg, collapse, horizontal, ok, f_a, d_a, f_b, d_b, state = _scan_fast(
                p, t0, h, rot, mob, state)
        if not ok:
            fast = False  # the rest of this stance in closed form
            neg, collapse, horizontal = _scan_exact(p, t0, h)
        if first and neg == 0:
            return NO_FLIGHT, math.nan
        if collapse:
            return BODY_HIT_GROUND, math.nan
        if horizontal:
            return LEG_HORIZONTAL, math.nan
        if neg >= 0:
            lo = t0 + h * float(neg) if neg > 0 else t0
            hi = t0 + h * (neg + 1.0)
            if ok:
                if neg == 0:
                    f_a, d_a = f_end, d_end
                x0 = _hermite_guess(lo, hi, f_a, f_b, d_a, d_b)
                t_lo = _newton_root(p, lo, hi, x0)
            else:  # rare: the scalar map's own root finder
                t_lo = _brentq(_FORCE, p, FLAT, np.empty(0), lo, hi, 1e-15, 1e-15, 200)
            if t_lo <= horizon:
                return NONE, t_lo
            return NO_LIFTOFF, math.nan
        if ok:
            f_end, d_end = f_b, d_b
        else:
            f_end = d_end = math.nan
        first = False
        t0 = t0 + h * float(CHUNK)
    return NO_LIFTOFF, math.nan


@njit(cache=True, error_model="numpy")
def _body_hits(p, t_lo, cmin, y_toe, z_toe, kind, tp):
    """hopper._body_clearance: body on/below the ground at one of the 129 samples.

    ``cmin = min(cos th_td, cos th_lo)``: theta is monotone (autonomous scalar flow) and
    inside (-pi/2, pi/2), so cos theta >= cmin on [0, t_lo]; with r >= 1 - A0 -
    |(A0, A1)| + min(0, C0 t_lo) (eq 19) that bounds the body height from below.
    """
    zmax = tp[1]
    a0, a1, C0 = p[1], p[2], p[5]
    r_lb = 1.0 - a0 - math.hypot(a0, a1) + min(0.0, C0 * t_lo)
    if r_lb >= 0.0 and cmin >= 1e-6 and z_toe + r_lb * cmin > zmax + SKIP_MARGIN:
        return False
    n = CLEARANCE_SAMPLES - 1
    for j in range(CLEARANCE_SAMPLES):
        t = _linspace_at(j, t_lo, n)
        r, th, _, _, _, _ = _state(t, p)
        zb = z_toe + r * math.cos(th)
        if zb > zmax + SKIP_MARGIN:
            continue
        yb = y_toe - r * math.sin(th)
        if zb <= height(kind, tp, yb):
            return True
    return False


# --------------------------------------------------------------------------- one stride
# fields of a full stride record (``row``), shared with the SLIP/TD-SLIP stride
(F_Z, F_YD, F_Y, F_TST, F_TD, F_TUP, F_RD_TD, F_THD_TD, F_YTOE, F_ZTOE, F_R, F_TH, F_RD,
 F_THD, F_LEG, F_HIP, F_DAMP, F_UNLOAD, F_POS) = range(19)
NFIELD = 19
FIELDS = ("z", "ydot", "y", "t_stance", "t_flight_down", "t_flight_up", "rdot_td",
          "thetadot_td", "y_toe", "z_toe", "r_lo", "theta_lo", "rdot_lo", "thetadot_lo",
          "leg", "hip", "damping", "unload", "positive")

_GL_X, _GL_W = (tuple(float(v) for v in a) for a in np.polynomial.legendre.leggauss(96))


@njit(cache=True, error_model="numpy")
def _mdslip_work(p, t_lo, c, rd_td, rd_lo, row):
    """``StanceLaw.work``: 96-point Gauss-Legendre of ``mdslip.stance_power`` on [0, t_lo]."""
    a0, a1, b0, C0, C1, k = p[1], p[2], p[3], p[5], p[6], p[12]
    leg = hip = damp = pos = 0.0
    for j in range(96):
        t = 0.5 * t_lo * (_GL_X[j] + 1.0)
        wj = 0.5 * t_lo * _GL_W[j]
        r, th, rd, thd, cw, sw = _state(t, p)
        thdd = -b0 * math.sin(th + C1) * thd
        rdd = -k * (a0 * cw + a1 * sw)
        dr_act_dot = (-math.sin(th) * thd - rd * thd * thd - 2 * r * thd * thdd + c * rdd) / k + C0
        dr_act = (math.cos(th) - r * thd * thd + c * rd) / k - a0 + C0 * t
        tau = 2.0 * r * rd * thd - r * math.sin(th) - b0 * r * r * math.sin(th + C1) * thd
        p_leg = k * (1.0 + dr_act - r) * dr_act_dot
        p_hip = tau * thd
        leg += wj * p_leg
        hip += wj * p_hip
        damp += wj * (c * rd * rd)
        pos += wj * (max(p_leg, 0.0) + max(p_hip, 0.0))
    preload = (c * rd_td) ** 2 / (2 * k)
    row[F_LEG] = preload + leg
    row[F_HIP] = hip
    row[F_DAMP] = damp
    row[F_UNLOAD] = (c * rd_lo) ** 2 / (2 * k)
    row[F_POS] = preload + pos


@njit(cache=True, error_model="numpy")
def _mdslip_into(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon, work, row):
    """One MD-SLIP stride from apex (z, ydot, y) into the full record ``row`` (nan where
    a phase was not reached; work terms only with ``work``); returns the failure code."""
    nan = math.nan
    for i in range(NFIELD):
        row[i] = nan
    s = math.sin(theta_td)
    co = math.cos(theta_td)
    t_d, fail = _descent(z, ydot, y, s, co, kind, tp)
    if fail != NONE:
        return fail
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
    if thd_td == 0.0 or math.sin(theta_td + C1) == 0.0:
        return INVALID_CONTROL
    p = _stance_consts(k, rd_td, theta_td, thd_td, C0, C1)
    fail, t_lo = _liftoff(p, horizon)
    if fail != NONE:
        return fail
    r, th, rd, thd, _, _ = _state(t_lo, p)  # liftoff state, the scalar map's formulas
    row[F_TST] = t_lo
    row[F_R] = r
    row[F_TH] = th
    row[F_RD] = rd
    row[F_THD] = thd
    if work:
        _mdslip_work(p, t_lo, c, rd_td, rd, row)
    sn = math.sin(th)
    cs = math.cos(th)
    yd = -rd * sn - r * cs * thd
    zdot = rd * cs - r * sn * thd
    if not (kind == FLAT and tp[3] == 0.0):
        if _body_hits(p, t_lo, min(co, cs), y_toe, z_toe, kind, tp):
            return BODY_HIT_GROUND
    return ascend(r, sn, cs, yd, zdot, y_toe, z_toe, row)


@njit(cache=True, error_model="numpy")
def ascend(r, sn, cs, yd, zdot, y_toe, z_toe, row):
    """``hopper._ascend`` from the liftoff state: failure code; next apex into ``row``."""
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


@njit(cache=True, error_model="numpy")
def stride(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon):
    """One MD-SLIP stride from apex (z, ydot, y).

    Returns ``(z, ydot, y, failure, t_stance, t_flight_down, t_flight_up)``: the next
    apex (nan on failure), the :class:`Failure` code, the stance duration (nan unless
    the stance found a liftoff) and the flight phase durations.  ``c`` (damping) does
    not enter the closed-form stance motion; it only sets the actuator effort.
    """
    row = np.empty(NFIELD)
    fail = _mdslip_into(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon, False, row)
    return row[F_Z], row[F_YD], row[F_Y], fail, row[F_TST], row[F_TD], row[F_TUP]


# --------------------------------------------------------------------------- batches
@njit(cache=True, parallel=True, error_model="numpy")
def stride_batch(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon, out, fail):
    """:func:`stride` for every hopper i (prange); ``out`` is (6, n): z, ydot, y,
    t_stance, t_flight_down, t_flight_up; ``fail`` (n,) int64."""
    for i in prange(z.size):
        r = stride(z[i], ydot[i], y[i], theta_td[i], C0[i], C1[i], k[i], c[i], kind, tp,
                   horizon)
        out[0, i] = r[0]
        out[1, i] = r[1]
        out[2, i] = r[2]
        fail[i] = r[3]
        out[3, i] = r[4]
        out[4, i] = r[5]
        out[5, i] = r[6]


@njit(cache=True, error_model="numpy")
def _run_one(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon, n_strides, rec, i):
    """Up to n_strides strides with fixed controls; stops at the first failure.

    Returns (z, ydot, y, failure, failed_stride, time): the last apex reached, the
    failure code (0 if all strides succeeded), the index of the failing stride
    (-1 if none) and the total time of the completed strides.  If ``rec`` has rows,
    row i gets every apex reached (nan after a failure).
    """
    time = 0.0
    record = rec.shape[0] > 0
    if record:
        rec[i, 0, 0] = z
        rec[i, 0, 1] = ydot
        rec[i, 0, 2] = y
    for j in range(n_strides):
        r = stride(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon)
        if r[3] != NONE:
            return z, ydot, y, r[3], j, time
        z, ydot, y = r[0], r[1], r[2]
        time += r[5] + r[4] + r[6]
        if record:
            rec[i, j + 1, 0] = z
            rec[i, j + 1, 1] = ydot
            rec[i, j + 1, 2] = y
    return z, ydot, y, NONE, -1, time


@njit(cache=True, parallel=True, error_model="numpy")
def run_batch(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon, n_strides, out, fail,
              rec):
    """:func:`_run_one` for every hopper (prange); ``out`` (4, n): z, ydot, y, time of the
    last apex reached; ``fail`` (2, n): failure code, failing stride index (-1: none)."""
    for i in prange(z.size):
        r = _run_one(z[i], ydot[i], y[i], theta_td[i], C0[i], C1[i], k[i], c[i], kind, tp,
                     horizon, n_strides, rec, i)
        out[0, i] = r[0]
        out[1, i] = r[1]
        out[2, i] = r[2]
        out[3, i] = r[5]
        fail[0, i] = r[3]
        fail[1, i] = r[4]
