"""Compiled SLIP / TD-SLIP stance: events, integration, the TD-SLIP ramp end, kernels.

What runs, per hopper, is the scalar model ``TDSLIP(k, c).stance`` (``models/slip.py``:
``integrate_stance`` under ``TDSLIP._consistent_tf``) ported operation by operation, on
the ODE of :mod:`.stance_rhs` (eqs 5-6, 10) stepped by :mod:`.dop853`, with two
deliberate changes (the step end at t_f, and Newton instead of the secant for t_f):

* the integrator is scipy's ``DOP853`` (same initial step, error norm, step control and
  ``TOO_SMALL_STEP`` rule); with a torque ramp, no step crosses its end ``t_f`` (a step
  that would is cut there, as at the horizon).  tau' jumps at t_f ~ t_lo; scipy's steps
  straddle that kink and lose up to ~5e-9 in theta' there, the kernel ~4e-12 (both
  against a tight reference; see ``test/core/test_engine_ode.py``);
* events as ``solve_ivp``: after each step the three terminal events of the scalar
  model -- leg force (liftoff, eq 33: ``F = k (1 - r) - c r'``), ``cos th`` (leg
  horizontal), ``r`` (collapse) -- are tested for a downward sign change (``g >= 0``,
  ``g_new <= 0``); each active one is solved on the DOP853 7th-order dense output by
  scipy's ``brentq`` (:func:`.flight.brent_iter`, ``xtol = rtol = 4 eps``); the earliest
  root wins (ties: liftoff, horizontal, collapse), and the event state is the dense
  output there;
* the work terms are integrated as three extra components, exactly as the scalar model
  does (they enter the error norm); ``unload = (c r'_lo)^2 / (2k)``, ``leg = 0``;
  ``n = NSTATE`` integrates the 4 states only.  The passive conservative stance (c = 0,
  alpha = 0) skips its identically zero work integrals but keeps their place in the
  error norm: the same steps, the same bits;
* TD-SLIP's ramp end ``t_f = T_lo(t_f)``: the scalar model's secant is replaced by
  Newton on g(t_f) = T_lo(t_f) - t_f with g' from the variational equation
  (:func:`_consistent_tf`; cheap rounds first, then the full accuracy); the stopping
  rule is the scalar model's (``|g| < tf_tol = 1e-12`` on the run whose outcome is
  returned, which takes the scalar model's steps at that t_f), so the engine and the
  scalar map converge to the same root along different paths: t_f and the liftoff state
  agree to ~1e-12 plus the kink error above (~1e-9 relative at worst), not bit for bit.
  Where Newton fails (an iterate that does not lift off, t_f <= 0, 60 rounds: T_lo far
  from monotone, e.g. a heavily damped leg) the scalar model's secant runs, so a
  NO_LIFTOFF is the scalar model's.  Failure codes therefore agree except where g has
  no root near the passive start: the secant can spend its 60 rounds (NO_LIFTOFF) while
  Newton reaches a far root (1 of 164 draws of ``test_engine_ode``'s wide box: k = 1.5,
  c = 12), and in grazing cases (a final run that barely lifts off, or barely
  misses the leg-horizontal or collapse event, at the two slightly different roots).
  On the paper's TD-SLIP gaits: 4-5 rounds, ~65 steps per stance (most on 4
  components) instead of the secant's ~120 on 7;
* the steps of the returned stance can be recorded (``tape``) and its dense output
  sampled afterwards (:func:`sample_tape`, the body-clearance check), with the bits a
  second integration would give.

Units: dimensionless (paper Table 1).

Bit-identity contract: passive stances take the scalar model's steps (the stage sums
differ from numpy's ``dot`` only in summation order), so they agree with it to ~1e-14;
TD-SLIP agrees to the root tolerance plus the scalar model's kink error (above).  The
scalar entry, the ``prange`` batch and its serial twin call the same per-hopper kernel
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
from .stance_rhs import NMAX, NSTATE, NWORK, rhs

RTOL, ATOL = 1e-12, 1e-13  #: as ``slip.RTOL, slip.ATOL``
TF_TOL = 1e-12  #: |T_lo(t_f) - t_f| accepted (as ``TDSLIP._consistent_tf``)
MAX_ITER = 60  #: Newton rounds (``TDSLIP.max_iter`` secant rounds)
CHEAP_RTOL, CHEAP_ATOL = 1e-7, 1e-8  #: tolerances of the first Newton rounds
PROMOTE_G = 1e-4  #: |g| below which Newton leaves the cheap rounds (next t_f to ~1e-8)
# tape of a stance's steps (for the body-clearance samples): rows per step
T_YOLD, T_YNEW, T_K, T_TH = 0, 1, 2, 2 + NS + 1  #: y_old, y_new, 13 stages, (t, h, t_new)
TAPE_ROWS = T_TH + 1
TAPE_STEPS = 128  #: steps recorded (a longer stance is integrated again instead)
EPS = float(np.finfo(float).eps)
# per-hopper float outputs
(O_R, O_TH, O_RD, O_THD, O_T, O_HIP, O_DAMP, O_POS, O_UNLOAD, O_TAU0, O_TF, O_STEPS) = range(12)
NOUT = 12
# per-hopper int outputs: stance failure, apex-map failure, Newton rounds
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
def _record(tape, s, t, h, t_new, W):
    """Step ``s`` (y_old, y_new, the 13 stages, (t, h, t_new); states only) on the tape."""
    for i in range(NSTATE):
        tape[s, T_YOLD, i] = W[W_Y, i]
        tape[s, T_YNEW, i] = W[W_YN, i]
        for j in range(NS + 1):
            tape[s, T_K + j, i] = W[j, i]
    tape[s, T_TH, 0] = t
    tape[s, T_TH, 1] = h
    tape[s, T_TH, 2] = t_new


@njit(cache=True, error_model="numpy", inline="always")
def _dense_samples(W, t, h, t_new, ts, xs, js):
    """Leg states at the sample times ts[js:] <= t_new into xs, from the prepared dense
    output of the step [t, t + h]; returns the next sample index."""
    while js < ts.size and ts[js] <= t_new:
        x = (ts[js] - t) / h
        for i in range(4):
            xs[js, i] = dense(W, i, x)
        js += 1
    return js


@njit(cache=True, error_model="numpy")
def sample_tape(tape, k, c, tau0, t_f, ts, xs):
    """``xs[j, :4]`` = (r, th, r', th') at ``ts[j]`` (ascending, within the recorded
    stance) on the dense output of the steps on ``tape``: the samples a rerun of
    :func:`integrate` with ``ts`` would give, bit for bit (the same stages; the states'
    extra dense stages need only the states).  False if the tape ends first (a stance
    of more than ``tape.shape[0]`` steps)."""
    W = np.empty((W_ROWS, NSTATE))
    js = 0
    for s in range(tape.shape[0]):
        if js == ts.size:
            break
        t = tape[s, T_TH, 0]
        h = tape[s, T_TH, 1]
        t_new = tape[s, T_TH, 2]
        if ts[js] <= t_new:
            for i in range(NSTATE):
                W[W_Y, i] = tape[s, T_YOLD, i]
                W[W_YN, i] = tape[s, T_YNEW, i]
                for j in range(NS + 1):
                    W[j, i] = tape[s, T_K + j, i]
            dense_prepare(t, h, k, c, tau0, t_f, NSTATE, NSTATE, W)
            js = _dense_samples(W, t, h, t_new, ts, xs, js)
    return js == ts.size


@njit(cache=True, error_model="numpy")
def integrate(k, c, r0, th0, rd0, thd0, tau0, t_f, horizon, rtol, atol, n, m, W, res,
              ts, xs, tape):
    """``slip.integrate_stance``: (failure, t_event, steps); event state into res[:m].

    Failure NONE (liftoff), LEG_HORIZONTAL, BODY_HIT_GROUND (r = 0), NO_LIFTOFF
    (horizon reached, scipy's TOO_SMALL_STEP, or a nan step size), NO_FLIGHT (r'_td >= 0).
    ``n``, ``m``: the ODE's and the integrated components (:func:`.stance_rhs.rhs`).

    ``ts`` (ascending times; size 0: none) are sampled on the dense output as
    ``sol.sol(ts)`` of ``solve_ivp`` does (a time on a step boundary belongs to the step
    that ends there; t = 0 to the first): ``xs[j, :4]`` = (r, th, r', th') at ``ts[j]``
    for the samples up to the last step taken.  ``tape`` (steps, TAPE_ROWS, 4; size 0:
    none) records the first ``tape.shape[0]`` steps for :func:`sample_tape`.
    """
    if rd0 >= 0.0:
        return NO_FLIGHT, math.nan, 0
    for i in range(m):
        W[W_Y, i] = 0.0
    W[W_Y, 0] = r0
    W[W_Y, 1] = th0
    W[W_Y, 2] = rd0
    W[W_Y, 3] = thd0
    rhs(0.0, W, W_Y, W_F, k, c, tau0, t_f, n, m)
    h_abs = initial_step(k, c, tau0, t_f, horizon, rtol, atol, n, m, W)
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
            rk_step(t, h, k, c, tau0, t_f, n, m, W)
            err = error_norm(h, rtol, atol, n, m, W)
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
        if steps < tape.shape[0]:
            _record(tape, steps, t, h, t_new, W)
        steps += 1
        if js < ts.size and ts[js] <= t_new:  # samples on this step's dense output
            dense_prepare(t, h, k, c, tau0, t_f, n, m, W)
            js = _dense_samples(W, t, h, t_new, ts, xs, js)
        n0 = k * (1.0 - W[W_YN, 0]) - c * W[W_YN, 2]
        n1 = math.cos(W[W_YN, 1])
        n2 = W[W_YN, 0]
        a0 = g0 >= 0.0 and n0 <= 0.0
        a1 = g1 >= 0.0 and n1 <= 0.0
        a2 = g2 >= 0.0 and n2 <= 0.0
        if a0 or a1 or a2:
            dense_prepare(t, h, k, c, tau0, t_f, n, m, W)
            best = math.inf
            kind = -1
            for ev in range(3):
                if (ev == 0 and a0) or (ev == 1 and a1) or (ev == 2 and a2):
                    root = _event_root(ev, t, t_new, t, h, k, c, W)
                    if kind < 0 or root < best:  # argsort: earliest, ties by index
                        best = root
                        kind = ev
            x = (best - t) / h
            for i in range(m):
                res[i] = dense(W, i, x)
            if kind == 0:
                return NONE, best, steps
            if kind == 1:
                return LEG_HORIZONTAL, best, steps
            return BODY_HIT_GROUND, best, steps
        if t_new - horizon >= 0.0:
            return NO_LIFTOFF, math.nan, steps
        # accept: y <- y_new, f <- f_new
        for i in range(m):
            W[W_Y, i] = W[W_YN, i]
            W[W_F, i] = W[NS, i]
        if m > n and tau0 != 0.0 and t_new == t_f:  # the sensitivity's forcing jumps to 0
            # at the ramp's end: the next step starts from f's right limit (tau = 0 both)
            rhs(t_new, W, W_Y, W_F, k, c, 0.0, t_f, n, m)
        t = t_new
        g0 = n0
        g1 = n1
        g2 = n2


# --------------------------------------------------------------------------- TD-SLIP
@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy", parallel=True)
def stance_batch(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol, max_iter,
                 out, codes):
    """:func:`stance_into` for every hopper (prange); per-hopper parameter arrays."""
    for j in prange(th0.size):
        stance_into(k[j], c[j], r0[j], th0[j], rd0[j], thd0[j], alpha[j], horizon, rtol,
                    atol, n, tf_tol, max_iter, out[j], codes[j],
                    np.empty((0, TAPE_ROWS, NSTATE)))


@njit(cache=True, error_model="numpy")
def stance_serial(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol,
                  max_iter, out, codes):
    """:func:`stance_into` for every hopper, one thread (the scalar entry: one hopper)."""
    for j in range(th0.size):
        stance_into(k[j], c[j], r0[j], th0[j], rd0[j], thd0[j], alpha[j], horizon, rtol,
                    atol, n, tf_tol, max_iter, out[j], codes[j],
                    np.empty((0, TAPE_ROWS, NSTATE)))

