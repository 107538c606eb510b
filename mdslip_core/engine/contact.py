"""Compiled unilateral Coulomb contact check of a stance (issue 19; the Python reference
is :mod:`mdslip_core.models.contact`, which derives the conditions).

Ground force on the toe ``G = F u + (tau / r) v`` (massless leg), N and T along the
local ground normal and tangent at the toe (slope ``s`` by central difference over
+-:data:`SLOPE_STEP`); the stance is feasible iff ``|T| <= mu N`` at the
:data:`CONTACT_SAMPLES` times ``t_lo f_j`` (ends at ``EDGE``, ``1 - EDGE``), else the
stride fails with :data:`TOE_SLIP`.  With a finite mu the cone is always left before N
reaches 0, so a feasible stance never lifts off early (reference module doc).

MD-SLIP evaluates F and tau algebraically from the closed form's projective pair
(``closed_form.fast_state`` at the ends, the liftoff scan's recurrences inside: no atan2,
no cos/sin of theta), not by the reference's numpy formulas; SLIP / TD-SLIP sample the
converged stance's DOP853 dense output (from its recorded steps, or a rerun: the same
bits), the reference scipy's dense output.
``mu < 0`` (:data:`MU_OFF`) switches the check off: the paper's bilateral contact.

Units: dimensionless (paper Table 1), forces in m g.
"""
from __future__ import annotations

import math

import numpy as np

from . import ode_stance as _ode
from .closed_form import fast_state
from .dop853 import W_ROWS
from .jit import kernel
from .terrain import height

TOE_SLIP = 9  #: ``Failure.TOE_SLIP``
MU_OFF = -1.0  #: the ``mu`` of the bilateral, frictionless contact (mu=None)
CONTACT_SAMPLES = 65  #: as ``models.contact.CONTACT_SAMPLES``
EDGE = 1e-7  #: as ``models.contact.EDGE``
SLOPE_STEP = 1e-6  #: as ``models.contact.SLOPE_STEP``


@kernel
def slope_at(kind, tp, y_toe):
    """dh/dy at the toe (central difference; exactly 0 on flat ground)."""
    return (height(kind, tp, y_toe + SLOPE_STEP)
            - height(kind, tp, y_toe - SLOPE_STEP)) / (2.0 * SLOPE_STEP)


@kernel(inline="always")
def _fraction(j):
    if j == 0:
        return EDGE
    if j == CONTACT_SAMPLES - 1:
        return 1.0 - EDGE
    return j / (CONTACT_SAMPLES - 1.0)


@kernel(inline="always")
def _cone_left(f, tau, r, sn, cs, slope, mu):
    """|T| > mu N for leg force f, hip torque tau, leg length r, sin/cos theta."""
    gy = -f * sn - tau / r * cs
    gz = f * cs - tau / r * sn
    q = math.sqrt(1.0 + slope * slope)
    return abs((gy + slope * gz) / q) > mu * ((gz - slope * gy) / q)


@kernel(inline="always")
def _mdslip_left(p, r, rd0, cphi, sphi, thd, cw, sw, slope, mu):
    """The cone test from the closed form's pieces at one stance time (``fast_state``)."""
    a0, a1, b0, C0, k, cc1, sc1 = p[1], p[2], p[3], p[5], p[12], p[13], p[14]
    sn = sphi * cc1 - cphi * sc1  # theta = phi - C1
    cs = cphi * cc1 + sphi * sc1
    f = cs - r * (thd * thd) - k * (a0 * cw + a1 * sw)  # eq 33
    tau = 2.0 * r * (rd0 + C0) * thd - r * sn - b0 * r * r * sphi * thd  # eq 21
    return _cone_left(f, tau, r, sn, cs, slope, mu)


@kernel
def mdslip_slips(p, t_lo, mu, slope):
    """True if the MD-SLIP stance (closed-form constants ``p``) leaves the cone.

    The two end samples in closed form; the interior ones ``t_j = j t_lo / (n - 1)`` by the
    recurrences of the liftoff scan (``mdslip._scan_fast``: a rotation for ``w t``, the
    Moebius step for theta's projective pair, renormalised each step), so a sample costs no
    transcendental; where the step is not finite, every sample in closed form."""
    n = CONTACT_SAMPLES - 1
    for j in (0, n):
        t = t_lo * _fraction(j)
        r, rd0, cphi, sphi, thd, cw, sw, _, _ = fast_state(t, p)
        if _mdslip_left(p, r, rd0, cphi, sphi, thd, cw, sw, slope, mu):
            return True
    w, a0, a1, b0, b1, C0, q = p[0], p[1], p[2], p[3], p[4], p[5], p[9]
    h = t_lo / n
    x = p[10] * h  # one Moebius step (riccati._cs at t = h), as mdslip._liftoff
    if q > 0.0:
        cm, sm = math.cos(x), h * (math.sin(x) / x if x != 0.0 else 1.0)
    else:
        cm, sm = 1.0, h * (math.tanh(x) / x if x != 0.0 else 1.0)
    m12, m21 = p[7] * sm, -p[8] * sm
    fast = math.isfinite(cm) and math.isfinite(m12) and math.isfinite(m21) \
        and math.isfinite(p[11])
    cr, sr = math.cos(w * h), math.sin(w * h)
    cw, sw, num, den = 1.0, 0.0, p[11], 1.0  # at t = 0
    for j in range(1, n):
        t = h * j
        if fast:
            cw, sw = cw * cr - sw * sr, sw * cr + cw * sr
            num, den = cm * num + m12 * den, m21 * num + cm * den
            sc = 1.0 / math.sqrt(num * num + den * den)
            num *= sc
            den *= sc
            cphi = den * den - num * num
            sphi = 2.0 * num * den
            r = 1.0 - a0 + a0 * cw + a1 * sw + C0 * t
            rd0 = w * (a1 * cw - a0 * sw)
            thd = b0 * cphi + b1
        else:
            r, rd0, cphi, sphi, thd, cw, sw, _, _ = fast_state(t, p)
        if _mdslip_left(p, r, rd0, cphi, sphi, thd, cw, sw, slope, mu):
            return True
    return False


@kernel
def ode_samples(k, c, rd_td, theta_td, thd_td, tau0, t_f, horizon, tape, ts):
    """(r, th, r', th') at the ascending stance times ``ts`` on the converged SLIP /
    TD-SLIP stance's dense output: from its recorded steps (``tape``) or, if the stance
    was longer than the tape, from a rerun (the same steps, the same bits)."""
    xs = np.full((ts.size, 4), math.nan)
    if not _ode.sample_tape(tape, k, c, tau0, t_f, ts, xs):
        W = np.empty((W_ROWS, _ode.NWORK))
        res = np.empty(_ode.NWORK)
        _ode.integrate(k, c, 1.0, theta_td, rd_td, thd_td, tau0, t_f, horizon, _ode.RTOL,
                       _ode.ATOL, _ode.NWORK, _ode.NWORK, W, res, ts, xs,
                       np.empty((0, _ode.TAPE_ROWS, _ode.NSTATE)))
    return xs


@kernel
def ode_slips(k, c, rd_td, theta_td, thd_td, tau0, t_f, t_lo, horizon, tape, mu, slope):
    """True if the SLIP / TD-SLIP stance (ramp tau0 (1 - t/t_f), eq 10) leaves the cone."""
    ts = np.empty(CONTACT_SAMPLES)
    for j in range(CONTACT_SAMPLES):
        ts[j] = t_lo * _fraction(j)
    xs = ode_samples(k, c, rd_td, theta_td, thd_td, tau0, t_f, horizon, tape, ts)
    for j in range(CONTACT_SAMPLES):
        r, th, rd = xs[j, 0], xs[j, 1], xs[j, 2]
        tau = tau0 * (1.0 - ts[j] / t_f) if tau0 != 0.0 and ts[j] <= t_f else 0.0
        f = k * (1.0 - r) - c * rd
        if _cone_left(f, tau, r, math.sin(th), math.cos(th), slope, mu):
            return True
    return False
