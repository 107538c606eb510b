"""SLIP / TD-SLIP stance kernels: the TD-SLIP ramp end ``t_f`` and the per-hopper stance.

:func:`stance_into` is ``TDSLIP(k, c).stance(td, alpha)`` (alpha = 0: ``SLIP(k, c).stance``)
on the integration of :mod:`.ode_stance` (see its module doc for the method, the two
deliberate changes against the scalar model and the bit-identity contract);
:func:`stance_batch` / :func:`stance_serial` run it for every hopper.  TD-SLIP's ramp end
solves ``g(t_f) = T_lo(t_f) - t_f = 0`` (eq 10) by Newton with g' from the variational
equation (:func:`_newton_tf`), falling back to the scalar model's secant
(:func:`_secant_tf`).

Units: dimensionless (paper Table 1).
"""
from __future__ import annotations

import math

import numpy as np
from numba import prange

from .dop853 import W_ROWS, pymax
from .flight import (
    FORWARD_REVERSAL,
    INVALID_CONTROL,
    NO_FLIGHT,
    NO_LIFTOFF,
    NONE,
    TAU0_MAX,
    liftoff_velocity,
)
from .jit import kernel
from .ode_stance import (
    NOUT,
    O_DAMP,
    O_HIP,
    O_POS,
    O_R,
    O_RD,
    O_STEPS,
    O_T,
    O_TAU0,
    O_TF,
    O_TH,
    O_THD,
    O_UNLOAD,
    TAPE_ROWS,
    integrate,
)
from .stance_rhs import NMAX, NSTATE, NWORK

TF_TOL = 1e-12  #: |T_lo(t_f) - t_f| accepted (as ``TDSLIP._consistent_tf``)
MAX_ITER = 60  #: Newton rounds (``TDSLIP.max_iter`` secant rounds)
CHEAP_RTOL, CHEAP_ATOL = 1e-7, 1e-8  #: tolerances of the first Newton rounds
PROMOTE_G = 1e-4  #: |g| below which Newton leaves the cheap rounds (next t_f to ~1e-8)


@kernel
def _t_lo(k, c, r0, th0, rd0, thd0, tau0, x, horizon, rtol, atol, n, m, W, res, tape):
    """One stance with ramp end ``x``: (T_lo(x), dT_lo/dt_f, steps), event state in res.

    T_lo is nan unless the stance lifts off; dT_lo/dt_f (nan unless ``m > n``) from the
    liftoff condition F(x(T)) = 0, F = k (1 - r) - c r':  dT/dt_f = -(dF/dx s)/(dF/dx f)
    = -(k s_r + c s_r') / (k r' + c r''), with the sensitivity s at T (stance_rhs doc).
    """
    f, tl, st = integrate(k, c, r0, th0, rd0, thd0, tau0, x, horizon, rtol, atol, n, m, W,
                          res, np.empty(0), np.empty((0, 4)), tape)
    if f != NONE:
        return math.nan, math.nan, st
    dT = math.nan
    if m > n:
        r, th, rd, thd = res[0], res[1], res[2], res[3]
        rdd = r * thd * thd + k * (1.0 - r) - math.cos(th) - c * rd
        dT = -(k * res[n] + c * res[n + 2]) / (k * rd + c * rdd)
    return tl, dT, st


@kernel
def _newton_tf(k, c, r0, th0, rd0, thd0, tau0, horizon, rtol, atol, n, tf_tol, max_iter,
               W, res, tape):
    """TD-SLIP's ramp end: the root of g(t_f) = T_lo(t_f) - t_f (eq 10) by Newton.

    Returns (failure, t_f, t_lo, steps, rounds); the converged run's liftoff state is in
    ``res[:n]`` and its steps on ``tape``.  Start: the passive liftoff time (pi/sqrt(k)
    if there is none; x <- 0.9 x if g is not finite there, as the scalar secant).  Each
    round integrates the stance once, at one of three accuracies:

    0. rtol, atol at least CHEAP_RTOL, CHEAP_ATOL (c > 0; with c = 0 the leg force starts
       at 0, whether the leg lifts at once depends on the first step, so the scalar
       model's rtol, atol), the 4 states and the sensitivity s = dx/dt_f
       (g' = dT_lo/dt_f - 1, :func:`_t_lo`) until |g| < PROMOTE_G; the passive start
       at the same accuracy;
    1. the full rtol, atol on the 4 states (Newton step with the last g');
    2. the final law's run (n components, the scalar model's steps): accepted when
       |g| < tf_tol, else another Newton step with the last g'.

    A non-finite g after the first round, t_f <= 0 or ``max_iter`` rounds: NO_LIFTOFF
    (then :func:`_consistent_tf` runs the scalar model's secant).
    """
    no_tape = np.empty((0, TAPE_ROWS, NSTATE))
    if c > 0.0:
        rtol0 = pymax(rtol, CHEAP_RTOL)
        atol0 = pymax(atol, CHEAP_ATOL)
        n0 = NSTATE
    else:  # F(0) = 0: whether the leg lifts at once depends on the first step: full rtol
        rtol0 = rtol
        atol0 = atol
        n0 = n
    f, x, steps = integrate(k, c, r0, th0, rd0, thd0, 0.0, math.inf, horizon, rtol0, atol0,
                            n0, n0, W, res, np.empty(0), np.empty((0, 4)), no_tape)
    if f != NONE:
        x = math.pi / math.sqrt(k)
    if not x > 0.0:  # the passive leg lifts at once: no ramp with t_f = 0
        return NO_LIFTOFF, math.nan, math.nan, steps, 0
    level = 0
    slope = -1.0
    for it in range(max_iter):
        if level == 0:
            tl, dT, st = _t_lo(k, c, r0, th0, rd0, thd0, tau0, x, horizon, rtol0, atol0,
                               NSTATE, 2 * NSTATE, W, res, no_tape)
        elif level == 1:
            tl, dT, st = _t_lo(k, c, r0, th0, rd0, thd0, tau0, x, horizon, rtol, atol,
                               NSTATE, NSTATE, W, res, no_tape)
        else:
            tl, dT, st = _t_lo(k, c, r0, th0, rd0, thd0, tau0, x, horizon, rtol, atol, n,
                               n, W, res, tape)
        steps += st
        g = tl - x
        if not math.isfinite(g):
            if it == 0:
                x = 0.9 * x
                continue
            return NO_LIFTOFF, math.nan, math.nan, steps, it + 1
        if level == 2 and abs(g) < tf_tol:
            return NONE, x, tl, steps, it + 1
        if math.isfinite(dT):
            slope = dT - 1.0
        x = x - g / slope
        if level == 0 and abs(g) < PROMOTE_G:
            level = 1 if n > NSTATE else 2
        elif level == 1:
            level = 2
        if not x > 0.0:
            return NO_LIFTOFF, math.nan, math.nan, steps, it + 1
    return NO_LIFTOFF, math.nan, math.nan, steps, max_iter


@kernel
def _secant_tf(k, c, r0, th0, rd0, thd0, tau0, horizon, rtol, atol, n, tf_tol, max_iter,
               W, res, tape):
    """``TDSLIP._consistent_tf``'s secant, as :func:`_newton_tf` returns: start at the
    passive liftoff time (pi/sqrt(k) if none), ``x1 = x0 + g0`` (0.9 x0 if g0 is not
    finite), every round at the scalar model's accuracy."""
    no_tape = np.empty((0, TAPE_ROWS, NSTATE))
    x0, _, steps = _t_lo(k, c, r0, th0, rd0, thd0, 0.0, math.inf, horizon, rtol, atol, n,
                         n, W, res, no_tape)
    if not math.isfinite(x0):
        x0 = math.pi / math.sqrt(k)
    tl, _, st = _t_lo(k, c, r0, th0, rd0, thd0, tau0, x0, horizon, rtol, atol, n, n, W,
                      res, no_tape)
    steps += st
    g0 = tl - x0
    x1 = x0 + g0 if math.isfinite(g0) else 0.9 * x0
    for it in range(max_iter):
        if x1 <= 0.0:  # no ramp with t_f <= 0 (TDSLIP._consistent_tf)
            return NO_LIFTOFF, math.nan, math.nan, steps, it
        tl, _, st = _t_lo(k, c, r0, th0, rd0, thd0, tau0, x1, horizon, rtol, atol, n, n, W,
                          res, tape)
        steps += st
        g1 = tl - x1
        if not math.isfinite(g1):
            return NO_LIFTOFF, math.nan, math.nan, steps, it + 1
        if abs(g1) < tf_tol:
            return NONE, x1, tl, steps, it + 1
        nxt = x1 - g1 * (x1 - x0) / (g1 - g0) if g1 != g0 else x1 + g1
        x0 = x1
        g0 = g1
        x1 = nxt
    return NO_LIFTOFF, math.nan, math.nan, steps, max_iter


@kernel
def _consistent_tf(k, c, r0, th0, rd0, thd0, tau0, horizon, rtol, atol, n, tf_tol,
                   max_iter, W, res, tape):
    """t_f by :func:`_newton_tf`; where Newton fails, by the scalar model's secant
    (:func:`_secant_tf`), so a NO_LIFTOFF is the scalar model's (the steps and rounds
    of both are counted)."""
    fail, t_f, t_lo, steps, rounds = _newton_tf(k, c, r0, th0, rd0, thd0, tau0, horizon,
                                                rtol, atol, n, tf_tol, max_iter, W, res,
                                                tape)
    if fail == NONE:
        return fail, t_f, t_lo, steps, rounds
    fail, t_f, t_lo, st, r2 = _secant_tf(k, c, r0, th0, rd0, thd0, tau0, horizon, rtol,
                                         atol, n, tf_tol, max_iter, W, res, tape)
    return fail, t_f, t_lo, steps + st, rounds + r2


@kernel
def stance_into(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol, max_iter,
                out, codes, tape):
    """One hopper: ``TDSLIP(k, c).stance(td, alpha)`` (alpha = 0: ``SLIP(k, c).stance``).

    Fills ``out[:NOUT]`` (liftoff state, t_lo, work terms, tau0, t_f, integrator steps)
    and ``codes[:3]`` (stance failure, apex-map failure on flat ground, Newton rounds);
    ``tape`` (size 0: none) gets the steps of the stance returned (:func:`integrate`).
    The per-hopper kernel of both the scalar and the batch entry points.
    """
    for i in range(NOUT):
        out[i] = math.nan
    out[O_STEPS] = 0.0
    codes[2] = 0
    W = np.empty((W_ROWS, NMAX))
    res = np.full(NMAX, math.nan)
    best = np.full(NWORK, math.nan)
    steps = 0
    fail = NO_LIFTOFF
    t_lo = math.nan
    tau0 = 0.0
    t_f = math.inf
    if alpha != 0.0 and not abs(alpha) <= TAU0_MAX * abs(thd0):  # |tau0| > TAU0_MAX
        fail = INVALID_CONTROL
    elif alpha == 0.0:  # passive: one stance (torque None); c = 0: the work terms are 0
        m = NSTATE if c == 0.0 else n
        fail, t_lo, steps = integrate(k, c, r0, th0, rd0, thd0, 0.0, math.inf, horizon,
                                      rtol, atol, n, m, W, res, np.empty(0),
                                      np.empty((0, 4)), tape)
        for i in range(n):
            best[i] = res[i] if i < m else 0.0
        if fail != NONE:
            t_lo = math.nan
    else:
        tau0 = alpha / thd0
        fail, t_f, t_lo, steps, rounds = _consistent_tf(
            k, c, r0, th0, rd0, thd0, tau0, horizon, rtol, atol, n, tf_tol, max_iter, W,
            res, tape)
        codes[2] = rounds
        for i in range(n):
            best[i] = res[i]
    out[O_STEPS] = float(steps)
    out[O_TAU0] = tau0
    out[O_TF] = t_f if tau0 != 0.0 else math.nan
    codes[0] = fail
    codes[1] = fail
    if fail == NONE:
        r, th, rd, thd = best[0], best[1], best[2], best[3]
        out[O_R] = r
        out[O_TH] = th
        out[O_RD] = rd
        out[O_THD] = thd
        out[O_T] = t_lo
        if n > NSTATE:
            out[O_HIP] = best[4]
            out[O_DAMP] = best[5]
            out[O_POS] = best[6]
        out[O_UNLOAD] = (c * rd) ** 2 / (2.0 * k)
        _, _, yd, zd = liftoff_velocity(r, th, rd, thd)  # as hopper._ascend
        if yd < 0.0:
            codes[1] = FORWARD_REVERSAL
        elif zd <= 0.0:
            codes[1] = NO_FLIGHT
    return fail


@kernel(parallel=True)
def stance_batch(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol, max_iter,
                 out, codes):
    """:func:`stance_into` for every hopper (prange); per-hopper parameter arrays."""
    for j in prange(th0.size):
        stance_into(k[j], c[j], r0[j], th0[j], rd0[j], thd0[j], alpha[j], horizon, rtol,
                    atol, n, tf_tol, max_iter, out[j], codes[j],
                    np.empty((0, TAPE_ROWS, NSTATE)))


@kernel
def stance_serial(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol,
                  max_iter, out, codes):
    """:func:`stance_into` for every hopper, one thread (the scalar entry: one hopper)."""
    for j in range(th0.size):
        stance_into(k[j], c[j], r0[j], th0[j], rd0[j], thd0[j], alpha[j], horizon, rtol,
                    atol, n, tf_tol, max_iter, out[j], codes[j],
                    np.empty((0, TAPE_ROWS, NSTATE)))

