"""Compiled SLIP / TD-SLIP stance integration: DOP853 steps, events, the step tape.

The TD-SLIP ramp end and the per-hopper stance kernels built on :func:`integrate` are in
:mod:`.slip_stance`; the module doc below describes the stance as a whole.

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
    LEG_HORIZONTAL,
    NO_FLIGHT,
    NO_LIFTOFF,
    NONE,
    STANCE_HORIZON,
    brent_iter,
    brent_set,
    brent_start,
)
from .jit import kernel
from .stance_rhs import NSTATE, NWORK, rhs

RTOL, ATOL = 1e-12, 1e-13  #: as ``slip.RTOL, slip.ATOL``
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
@kernel
def _event(ev, tt, t_old, h, k, c, W):
    """Event ``ev`` (0 liftoff, 1 horizontal, 2 collapse) on the dense output at tt."""
    x = (tt - t_old) / h
    if ev == 0:
        return k * (1.0 - dense(W, 0, x)) - c * dense(W, 2, x)
    if ev == 1:
        return math.cos(dense(W, 1, x))
    return dense(W, 0, x)


@kernel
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
@kernel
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


@kernel(inline="always")
def _dense_samples(W, t, h, t_new, ts, xs, js):
    """Leg states at the sample times ts[js:] <= t_new into xs, from the prepared dense
    output of the step [t, t + h]; returns the next sample index."""
    while js < ts.size and ts[js] <= t_new:
        x = (ts[js] - t) / h
        for i in range(4):
            xs[js, i] = dense(W, i, x)
        js += 1
    return js


@kernel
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


@kernel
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
