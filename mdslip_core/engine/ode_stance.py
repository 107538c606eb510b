"""Compiled SLIP / TD-SLIP stance: events, integration, the TD-SLIP ramp end, kernels.

What runs, per hopper, is the scalar model ``TDSLIP(k, c).stance`` (``models/slip.py``:
``integrate_stance`` under ``TDSLIP._consistent_tf``) ported operation by operation, on
the ODE of :mod:`.stance_rhs` (eqs 5-6, 10) stepped by :mod:`.dop853`, with one
deliberate change (the step end at t_f below):

* the integrator is scipy's ``DOP853`` (same initial step, error norm, step control and
  ``TOO_SMALL_STEP`` rule); the one change: with a torque ramp, no step crosses its end
  ``t_f`` (a step that would is cut there, as at the horizon).  tau' jumps at t_f ~ t_lo;
  scipy's steps straddle that kink and lose up to ~5e-9 in theta' there, the kernel
  ~4e-12 (both against a tight reference; see ``test/core/test_engine_ode.py``);
* events as ``solve_ivp``: after each step the three terminal events of the scalar
  model -- leg force (liftoff, eq 33: ``F = k (1 - r) - c r'``), ``cos th`` (leg
  horizontal), ``r`` (collapse) -- are tested for a downward sign change (``g >= 0``,
  ``g_new <= 0``); each active one is solved on the DOP853 7th-order dense output by
  scipy's ``brentq`` (:func:`.flight.brent_iter`, ``xtol = rtol = 4 eps``); the earliest
  root wins (ties: liftoff, horizontal, collapse), and the event state is the dense
  output there;
* the work terms are integrated as three extra components, exactly as the scalar model
  does (they enter the error norm); ``unload = (c r'_lo)^2 / (2k)``, ``leg = 0``;
  ``n = NSTATE`` integrates the 4 states only;
* TD-SLIP's ramp end ``t_f = T_lo(t_f)`` is ``TDSLIP._consistent_tf``'s secant (start at
  the passive liftoff time, or pi/sqrt(k) if there is none; ``x1 = x0 + g0``; stop at
  ``|g| < tf_tol = 1e-12``; at most 60 rounds; a non-finite ``g`` or ``t_f <= 0``
  gives ``NO_LIFTOFF``), the final outcome being that of the converged round.

Units: dimensionless (paper Table 1).

Bit-identity contract: passive stances take the scalar model's steps (the stage sums
differ from numpy's ``dot`` only in summation order), so they agree with it to ~1e-14;
TD-SLIP agrees to the scalar model's kink error (above).  The scalar entry, the
``prange`` batch and its serial twin call the same per-hopper kernel
:func:`stance_into`; each hopper gets the same bits either way.

Failure codes are the integers of :class:`mdslip_core.Failure`: ``codes[0]`` is that of
the scalar ``model.stance(td)``; ``codes[1]`` adds the liftoff checks of
``model.apex_map`` (``FORWARD_REVERSAL`` if y' < 0, ``NO_FLIGHT`` if z' <= 0).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .dop853 import (
    EXPONENT,
    MAX_FACTOR,
    MIN_FACTOR,
    NS,
    SAFETY,
    W_F,
    W_ROWS,
    W_Y,
    W_YN,
    dense,
    dense_prepare,
    error_norm,
    initial_step,
    pymax,
    pymin,
    rk_step,
)
from .flight import (
    BODY_HIT_GROUND,
    FORWARD_REVERSAL,
    INVALID_CONTROL,
    LEG_HORIZONTAL,
    NO_FLIGHT,
    NO_LIFTOFF,
    NONE,
    STANCE_HORIZON,
    TAU0_MAX,
    brent_iter,
    brent_set,
    brent_start,
    liftoff_velocity,
)
from .stance_rhs import NSTATE, NWORK, rhs

RTOL, ATOL = 1e-12, 1e-13  #: as ``slip.RTOL, slip.ATOL``
TF_TOL = 1e-12  #: |T_lo(t_f) - t_f| accepted by the secant (as ``TDSLIP._consistent_tf``)
MAX_ITER = 60  #: secant rounds (``TDSLIP.max_iter``)
EPS = float(np.finfo(float).eps)
# per-hopper float outputs
(O_R, O_TH, O_RD, O_THD, O_T, O_HIP, O_DAMP, O_POS, O_UNLOAD, O_TAU0, O_TF, O_STEPS) = range(12)
NOUT = 12
# per-hopper int outputs: stance failure, apex-map failure, secant rounds
NCODE = 3
_ = (STANCE_HORIZON, NWORK)  # importable from here


# --------------------------------------------------------------------------- events
@njit(cache=True, error_model="numpy")
def _event(ev, tt, t_old, h, k, c, W):
    """Event ``ev`` (0 liftoff, 1 horizontal, 2 collapse) on the dense output at tt."""
    x = (tt - t_old) / h
    if ev == 0:
        return k * (1.0 - dense(W, 0, x)) - c * dense(W, 2, x)
    if ev == 1:
        return math.cos(dense(W, 1, x))
    return dense(W, 0, x)


@njit(cache=True, error_model="numpy")
def _event_root(ev, xa, xb, t_old, h, k, c, W):
    """scipy brentq (xtol = rtol = 4 eps, maxiter 100) of event ``ev`` on the dense
    output; nan where scipy raises (no sign change on the interpolant)."""
    done, x, st = brent_start(xa, xb, _event(ev, xa, t_old, h, k, c, W),
                              _event(ev, xb, t_old, h, k, c, W), False)
    if done:
        return x
    for _ in range(100):
        done, st = brent_iter(st, 4.0 * EPS, 4.0 * EPS, False)
        if done:
            break
        st = brent_set(st, _event(ev, st[1], t_old, h, k, c, W))
    return st[1]


# --------------------------------------------------------------------------- integration
@njit(cache=True, error_model="numpy")
def integrate(k, c, r0, th0, rd0, thd0, tau0, t_f, horizon, rtol, atol, n, W, res,
              ts, xs):
    """``slip.integrate_stance``: (failure, t_event, steps); event state into res[:n].

    Failure NONE (liftoff), LEG_HORIZONTAL, BODY_HIT_GROUND (r = 0), NO_LIFTOFF
    (horizon reached, scipy's TOO_SMALL_STEP, or a nan step size), NO_FLIGHT (r'_td >= 0).

    ``ts`` (ascending times; size 0: none) are sampled on the dense output as
    ``sol.sol(ts)`` of ``solve_ivp`` does (a time on a step boundary belongs to the step
    that ends there; t = 0 to the first): ``xs[j, :4]`` = (r, th, r', th') at ``ts[j]``
    for the samples up to the last step taken (the body-clearance check of
    ``hopper._body_clearance`` passes ``linspace(0, t_lo, 129)`` of a previous run).
    """
    if rd0 >= 0.0:
        return NO_FLIGHT, math.nan, 0
    for i in range(n):
        W[W_Y, i] = 0.0
    W[W_Y, 0] = r0
    W[W_Y, 1] = th0
    W[W_Y, 2] = rd0
    W[W_Y, 3] = thd0
    rhs(0.0, W, W_Y, W_F, k, c, tau0, t_f, n)
    h_abs = initial_step(k, c, tau0, t_f, horizon, rtol, atol, n, W)
    t = 0.0
    g0 = k * (1.0 - r0) - c * rd0
    g1 = math.cos(th0)
    g2 = r0
    steps = 0
    js = 0
    while True:
        if t == horizon:  # OdeSolver.step corner case: finished without a step
            return NO_LIFTOFF, math.nan, steps
        min_step = 10.0 * abs(np.nextafter(t, math.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        accepted = False
        rejected = False
        h = 0.0
        t_new = t
        while not accepted:
            if not h_abs >= min_step:  # TOO_SMALL_STEP: solver failed.  Also a nan step
                # (a nan state), on which scipy's loop never ends
                return NO_LIFTOFF, math.nan, steps
            h = h_abs
            t_new = t + h
            if t_new - horizon > 0.0:
                t_new = horizon
            if tau0 != 0.0 and t < t_f < t_new:  # no step across the ramp's end (kink)
                t_new = t_f
            h = t_new - t
            h_abs = abs(h)
            rk_step(t, h, k, c, tau0, t_f, n, W)
            err = error_norm(h, rtol, atol, n, W)
            if err < 1.0:
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = pymin(MAX_FACTOR, SAFETY * err ** EXPONENT)
                if rejected:
                    factor = pymin(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                h_abs *= pymax(MIN_FACTOR, SAFETY * err ** EXPONENT)
                rejected = True
        steps += 1
        if js < ts.size and ts[js] <= t_new:  # samples on this step's dense output
            dense_prepare(t, h, k, c, tau0, t_f, n, W)
            while js < ts.size and ts[js] <= t_new:
                x = (ts[js] - t) / h
                for i in range(4):
                    xs[js, i] = dense(W, i, x)
                js += 1
        n0 = k * (1.0 - W[W_YN, 0]) - c * W[W_YN, 2]
        n1 = math.cos(W[W_YN, 1])
        n2 = W[W_YN, 0]
        a0 = g0 >= 0.0 and n0 <= 0.0
        a1 = g1 >= 0.0 and n1 <= 0.0
        a2 = g2 >= 0.0 and n2 <= 0.0
        if a0 or a1 or a2:
            dense_prepare(t, h, k, c, tau0, t_f, n, W)
            best = math.inf
            kind = -1
            for ev in range(3):
                if (ev == 0 and a0) or (ev == 1 and a1) or (ev == 2 and a2):
                    root = _event_root(ev, t, t_new, t, h, k, c, W)
                    if kind < 0 or root < best:  # argsort: earliest, ties by index
                        best = root
                        kind = ev
            x = (best - t) / h
            for i in range(n):
                res[i] = dense(W, i, x)
            if kind == 0:
                return NONE, best, steps
            if kind == 1:
                return LEG_HORIZONTAL, best, steps
            return BODY_HIT_GROUND, best, steps
        if t_new - horizon >= 0.0:
            return NO_LIFTOFF, math.nan, steps
        # accept: y <- y_new, f <- f_new
        for i in range(n):
            W[W_Y, i] = W[W_YN, i]
            W[W_F, i] = W[NS, i]
        t = t_new
        g0 = n0
        g1 = n1
        g2 = n2


# --------------------------------------------------------------------------- TD-SLIP
@njit(cache=True, error_model="numpy")
def stance_into(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol, max_iter,
                out, codes):
    """One hopper: ``TDSLIP(k, c).stance(td, alpha)`` (alpha = 0: ``SLIP(k, c).stance``).

    Fills ``out[:NOUT]`` (liftoff state, t_lo, work terms, tau0, t_f, integrator steps)
    and ``codes[:3]`` (stance failure, apex-map failure on flat ground, secant rounds).
    The per-hopper kernel of both the scalar and the batch entry points.
    """
    for i in range(NOUT):
        out[i] = math.nan
    out[O_STEPS] = 0.0
    codes[2] = 0
    W = np.empty((W_ROWS, NWORK))
    res = np.full(NWORK, math.nan)
    best = np.full(NWORK, math.nan)
    ts0 = np.empty(0)  # no dense-output samples
    xs0 = np.empty((0, 4))
    steps = 0
    fail = NO_LIFTOFF
    t_lo = math.nan
    tau0 = 0.0
    t_f = math.inf
    if alpha != 0.0 and not abs(alpha) <= TAU0_MAX * abs(thd0):  # |tau0| > TAU0_MAX
        fail = INVALID_CONTROL
    else:
        if alpha != 0.0:
            tau0 = alpha / thd0
        # TDSLIP._consistent_tf: the passive stance first
        fail, t_lo, st = integrate(k, c, r0, th0, rd0, thd0, 0.0, math.inf, horizon, rtol,
                                    atol, n, W, res, ts0, xs0)
        steps += st
        if tau0 == 0.0:  # passive: this is the outcome (torque None)
            for i in range(n):
                best[i] = res[i]
            if fail != NONE:
                t_lo = math.nan
        else:
            x0 = t_lo if fail == NONE else math.pi / math.sqrt(k)
            # x0 = 0 (the passive leg lifts at once): the scalar model's ramp divides by
            # t_f = 0 (ZeroDivisionError); here it is a non-finite g, i.e. NO_LIFTOFF
            f0, tl0, st = integrate(k, c, r0, th0, rd0, thd0, tau0, x0, horizon, rtol, atol,
                                     n, W, res, ts0, xs0)
            steps += st
            gg0 = (tl0 if f0 == NONE else math.nan) - x0
            x1 = x0 + gg0 if math.isfinite(gg0) else 0.9 * x0
            fail = NO_LIFTOFF
            t_lo = math.nan
            for it in range(max_iter):
                if x1 <= 0.0:  # no ramp with t_f <= 0 (TDSLIP._consistent_tf)
                    break
                codes[2] = it + 1
                f1, tl1, st = integrate(k, c, r0, th0, rd0, thd0, tau0, x1, horizon, rtol,
                                         atol, n, W, res, ts0, xs0)
                steps += st
                gg1 = (tl1 if f1 == NONE else math.nan) - x1
                if not math.isfinite(gg1):
                    break
                if abs(gg1) < tf_tol:  # converged: the final law's outcome is this run
                    fail = f1
                    t_lo = tl1
                    t_f = x1
                    for i in range(n):
                        best[i] = res[i]
                    break
                if gg1 != gg0:
                    nxt = x1 - gg1 * (x1 - x0) / (gg1 - gg0)
                else:
                    nxt = x1 + gg1
                x0 = x1
                gg0 = gg1
                x1 = nxt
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


@njit(cache=True, error_model="numpy", parallel=True)
def stance_batch(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol, max_iter,
                 out, codes):
    """:func:`stance_into` for every hopper (prange); per-hopper parameter arrays."""
    for j in prange(th0.size):
        stance_into(k[j], c[j], r0[j], th0[j], rd0[j], thd0[j], alpha[j], horizon, rtol,
                    atol, n, tf_tol, max_iter, out[j], codes[j])


@njit(cache=True, error_model="numpy")
def stance_serial(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol,
                  max_iter, out, codes):
    """:func:`stance_into` for every hopper, one thread (the scalar entry: one hopper)."""
    for j in range(th0.size):
        stance_into(k[j], c[j], r0[j], th0[j], rd0[j], thd0[j], alpha[j], horizon, rtol,
                    atol, n, tf_tol, max_iter, out[j], codes[j])

