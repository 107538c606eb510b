"""Compiled MD-SLIP apex -> apex stride: liftoff search, body clearance, work, stride.

One stride repeats the algorithm of the Python scalar map
``MDSLIP(k, c).apex_map_reference`` (descent, stance law, liftoff search, failure checks,
ascent), so failure codes and values agree with it hopper by hopper:

* descent and ascent: :mod:`.flight` (touchdown times are the scalar map's bits);
* stance: the closed form of eqs 13-27 (corrected eq 21; :mod:`.closed_form`) with the
  same liftoff search as ``mdslip._find_liftoff``: chunks of 32 samples ``t0 + h j``,
  ``h = pi / (32 sqrt k)``, the leg checks (``r <= 0``, ``|theta| >= pi/2``) on the
  samples up to the first ``F <= 0`` (leg force, eq 33), then the root of the leg force.
  The samples are scanned by recurrences (rotation for ``w t``, the Moebius step for
  theta); every decision closer than ``GUARD`` to its threshold is re-made in closed form
  and each chunk is verified against the closed form, so the decisions, hence the
  liftoff bracket, are the closed form's.  The root in the bracket: safeguarded Newton on
  the closed-form F from a cubic Hermite guess (2-3 evaluations instead of brentq's ~10;
  brentq where a chunk had to be redone in closed form);
* body clearance on rough terrain at the scalar map's 129 stance samples (skipped when a
  lower bound of the body height is above ``terrain.zmax``);
* work terms (``StanceLaw.work``) by 96-point Gauss-Legendre when asked for.

Units: dimensionless (paper Table 1).

Bit-identity contract: terrain heights and touchdown times are the scalar map's bits;
the stance values agree to rounding (~1e-14), not bit for bit: the liftoff root finder
(Newton instead of brentq, both converged to rounding) and ``tan``, ``tanh``, ``atan2``
(numpy uses SVML on AVX-512 machines, numba the C library; within an ulp or two) differ.
The batches and runs of :mod:`.hopper` call the same per-hopper kernel, so every hopper
gets the same bits from :func:`stride`, a batch or a run.

Failure codes are the integers of :class:`mdslip_core.Failure`.
"""
from __future__ import annotations

import math

import numpy as np

from .closed_form import (
    fast_state,
    force_r_th,
    force_rate,
    force_root,
    rate,
    stance_consts,
    state,
)
from .contact import MU_OFF, TOE_SLIP, mdslip_slips, slope_at
from .flight import (
    BODY_HIT_GROUND,
    CLEARANCE_SAMPLES,
    F_DAMP,
    F_HIP,
    F_LEG,
    F_POS,
    F_R,
    F_RD,
    F_TD,
    F_TH,
    F_THD,
    F_TST,
    F_TUP,
    F_UNLOAD,
    F_Y,
    F_YD,
    F_Z,
    HALF_PI,
    INVALID_CONTROL,
    LEG_HORIZONTAL,
    NFIELD,
    NO_FLIGHT,
    NO_LIFTOFF,
    NONE,
    SKIP_MARGIN,
    ascend,
    linspace_at,
    touchdown_into,
)
from .jit import kernel
from .terrain import FLAT, height

CHUNK = 32  #: liftoff search samples per pass, as ``mdslip._find_liftoff``
GUARD = 1e-8  #: fast-scan values this close to a threshold are recomputed in closed form
VERIFY = 1e-10  #: largest fast-scan error accepted (checked at each chunk's last sample)
NEWTON_STEP = 1e-8  #: liftoff Newton stops after a relative step below this: the error
#: left is ~ |F''/(2 F')| step^2 ~ 1e-16 t (quadratic convergence)


# --------------------------------------------------------------------------- liftoff
@kernel
def _scan_exact(p, t0, h):
    """One chunk of the liftoff search in closed form: (neg, collapse, horizontal)."""
    neg = -1
    collapse = False
    horizontal = False
    for j in range(CHUNK):
        f, r, th = force_r_th(t0 + h * (j + 1.0), p)
        if r <= 0.0:
            collapse = True
        if abs(th) >= HALF_PI:
            horizontal = True
        if f <= 0.0:
            neg = j
            break
    return neg, collapse, horizontal


@kernel
def _scan_fast(p, t0, h, rot, mob, carry):
    """The chunk of :func:`_scan_exact` by recurrences (no transcendental per sample).

    cos/sin(w t) advance by a rotation and the pair (num, den) by the Moebius matrix
    of one step (riccati: M(h)^j = M(j h) up to a positive factor, so atan2 keeps the
    closed form's branch).  A sample whose F or r is within GUARD of zero is
    re-evaluated in closed form; theta, monotone, is checked at the first and last
    sample of the prefix only; and the closed form at the last sample must agree to
    VERIFY (error growth is linear in the step count), otherwise ``ok`` is False and
    the caller redoes the chunk exactly.

    ``carry`` is (cos w t0, sin w t0, num, den) at t0, carried from chunk to chunk.
    Returns (neg, collapse, horizontal, ok, F, F', F, F', carry) with F, F' at the
    last two samples (previous, last) for the root's starting guess.
    """
    a0, a1, b0, b1, C0, C1 = p[1], p[2], p[3], p[4], p[5], p[6]
    k = p[12]
    cr, sr = rot
    m11, m12, m21 = mob
    cc1, sc1 = p[13], p[14]
    cw, sw, num, den = carry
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
            f, r, _ = force_r_th(t, p)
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
    r_e, _, c_e, s_e, thd_e, cw_e, sw_e, n_e, d_e = fast_state(t, p)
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
    df = rate(r, cphi, sphi, thd, cw, sw, p)
    df_prev = rate(r_prev, c_prev, s_prev, thd_prev, cw_prev, sw_prev, p) if j > 0 else math.nan
    return neg, collapse, horizontal, ok, f_prev, df_prev, f, df, (cw, sw, num, den)


@kernel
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


@kernel
def _newton_root(p, lo, hi, x):
    """Leg-force root in [lo, hi] (F(lo) > 0 >= F(hi)) by safeguarded Newton from x.

    The bracket shrinks with the sign of F; a step leaving it bisects.  Converged after
    a Newton step below NEWTON_STEP x: quadratic convergence leaves an error of order
    (F''/F') step^2, below rounding.
    """
    for _ in range(200):
        f, df = force_rate(x, p)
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


@kernel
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
    carry = (1.0, 0.0, p[11], 1.0)  # cos w t, sin w t, num, den at t = 0
    while t0 < horizon:
        ok = False
        if fast:
            neg, collapse, horizontal, ok, f_a, d_a, f_b, d_b, carry = _scan_fast(
                p, t0, h, rot, mob, carry)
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
                t_lo = force_root(p, lo, hi)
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


@kernel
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
        t = linspace_at(j, t_lo, n)
        r, th, _, _, _, _ = state(t, p)
        zb = z_toe + r * math.cos(th)
        if zb > zmax + SKIP_MARGIN:
            continue
        yb = y_toe - r * math.sin(th)
        if zb <= height(kind, tp, yb):
            return True
    return False


_GL_X, _GL_W = (tuple(float(v) for v in a) for a in np.polynomial.legendre.leggauss(96))


@kernel
def _mdslip_work(p, t_lo, c, rd_td, rd_lo, row):
    """``StanceLaw.work``: 96-point Gauss-Legendre of ``mdslip.stance_power`` on [0, t_lo]."""
    a0, a1, b0, C0, C1, k = p[1], p[2], p[3], p[5], p[6], p[12]
    leg = hip = damp = pos = 0.0
    for j in range(96):
        t = 0.5 * t_lo * (_GL_X[j] + 1.0)
        wj = 0.5 * t_lo * _GL_W[j]
        r, th, rd, thd, cw, sw = state(t, p)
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


# --------------------------------------------------------------------------- one stride
@kernel
def mdslip_into(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon, mu, work, row):
    """One MD-SLIP stride from apex (z, ydot, y) into the full record ``row`` (nan where
    a phase was not reached; work terms only with ``work``; ``mu >= 0``: the contact
    check of :mod:`.contact`); returns the failure code."""
    fail, rd_td, thd_td, y_toe, z_toe = touchdown_into(z, ydot, y, theta_td, kind, tp, row)
    if fail != NONE:
        return fail
    if thd_td == 0.0 or math.sin(theta_td + C1) == 0.0:
        return INVALID_CONTROL
    p = stance_consts(k, rd_td, theta_td, thd_td, C0, C1)
    fail, t_lo = _liftoff(p, horizon)
    if fail != NONE:
        return fail
    r, th, rd, thd, _, _ = state(t_lo, p)  # liftoff state, the scalar map's formulas
    row[F_TST] = t_lo
    row[F_R] = r
    row[F_TH] = th
    row[F_RD] = rd
    row[F_THD] = thd
    if work:
        _mdslip_work(p, t_lo, c, rd_td, rd, row)
    if mu >= 0.0 and mdslip_slips(p, t_lo, mu, slope_at(kind, tp, y_toe)):
        return TOE_SLIP
    if not (kind == FLAT and tp[3] == 0.0):
        cmin = min(math.cos(theta_td), math.cos(th))
        if _body_hits(p, t_lo, cmin, y_toe, z_toe, kind, tp):
            return BODY_HIT_GROUND
    return ascend(r, th, rd, thd, y_toe, z_toe, row)


@kernel
def stride(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon):
    """One MD-SLIP stride from apex (z, ydot, y).

    Returns ``(z, ydot, y, failure, t_stance, t_flight_down, t_flight_up)``: the next
    apex (nan on failure), the :class:`Failure` code, the stance duration (nan unless
    the stance found a liftoff) and the flight phase durations.  ``c`` (damping) does
    not enter the closed-form stance motion; it only sets the actuator effort.
    """
    row = np.empty(NFIELD)
    fail = mdslip_into(z, ydot, y, theta_td, C0, C1, k, c, kind, tp, horizon, MU_OFF, False,
                       row)
    return row[F_Z], row[F_YD], row[F_Y], fail, row[F_TST], row[F_TD], row[F_TUP]
