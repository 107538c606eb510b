"""Compiled SLIP / TD-SLIP stance (numba ``@njit(cache=True, error_model="numpy")``).

Stance ODE (eqs 5-6 with the hip torque of eq 10, conventions in :mod:`mdslip_core`)::

    r''  = r th'^2 + k (1 - r) - cos th - c r'
    th'' = (sin th - 2 r' th') / r + tau / r^2
    tau(t) = tau0 (1 - t / t_f) for t <= t_f, else 0,   tau0 = alpha / th'_td

``alpha = 0`` is the passive dissipative SLIP, ``c = 0`` the conservative one.  The
toe lifts when the leg force ``F = k (1 - r) - c r'`` falls to zero (eq 33).

What runs, per hopper, is the scalar model ``TDSLIP(k, c).stance`` (``models/slip.py``:
``integrate_stance`` under ``TDSLIP._consistent_tf``) ported operation by operation,
with one deliberate change (the step end at t_f below):

* the integrator is scipy's ``DOP853`` (Dormand-Prince 8(5,3), the tableau read from
  :class:`scipy.integrate.DOP853`): same initial step selection
  (``select_initial_step``), same 5th/3rd-order blended error norm and step control
  (safety 0.9, factors in [0.2, 10], exponent -1/8), same ``TOO_SMALL_STEP`` rule;
  the one change: with a torque ramp, no step crosses its end ``t_f`` (a step that
  would is cut there, as at the horizon).  tau' jumps at t_f ~ t_lo; scipy's steps
  straddle that kink and lose up to ~5e-9 in theta' there, the kernel ~4e-12 (both
  against a tight reference; see ``test/core/test_engine_ode.py``);
* events as ``solve_ivp``: after each step the three terminal events of the scalar
  model -- leg force (liftoff), ``cos th`` (leg horizontal), ``r`` (collapse) -- are
  tested for a downward sign change (``g >= 0``, ``g_new <= 0``); each active one is
  solved on the DOP853 7th-order dense output by a port of scipy's ``brentq``
  (``xtol = rtol = 4 eps``, so the event time is located to ~1e-15 on the
  interpolant); the earliest root wins (ties: liftoff, horizontal, collapse), and the
  event state is the dense output there;
* the work terms of ``res.work`` are integrated as three extra components, exactly as
  the scalar model does (``hip = int tau th'``, ``damping = int c r'^2``, ``positive =
  int max(tau th', 0)``; ``unload = (c r'_lo)^2 / (2k)``, ``leg = 0``).  They enter the
  error norm as in the scalar model; ``work=False`` integrates the 4 states only;
* TD-SLIP's ramp end ``t_f = T_lo(t_f)`` is ``TDSLIP._consistent_tf``'s secant (start at
  the passive liftoff time, or pi/sqrt(k) if there is none; ``x1 = x0 + g0``; stop at
  ``|g| < tf_tol = 1e-12``; at most 60 rounds; a non-finite ``g`` or ``t_f <= 0``
  gives ``NO_LIFTOFF``), the final outcome being that of the converged round.

Failure codes are the integers of :class:`mdslip_core.Failure`: ``failure`` is that of
the scalar ``model.stance(td)``; ``map_failure`` adds the liftoff checks of
``model.apex_map`` (``FORWARD_REVERSAL`` if y' < 0, ``NO_FLIGHT`` if z' <= 0 at liftoff),
i.e. what ``apex_map`` reports on flat ground.  Passive stances take the scalar
model's steps (same libm ``sin``/``cos`` as ``math``; the stage sums differ from numpy's
``dot`` only in summation order), so they agree with it to ~1e-14; TD-SLIP agrees to
the scalar model's kink error (above).

The scalar entry and the ``prange`` batch call the same per-hopper kernel
:func:`_stance_into`; each hopper gets the same bits either way.

Usage::

    from mdslip_core.engine.ode import stance, batch_stance
    s = stance(theta=0.3, rdot=-1.2, thetadot=-2.0, k=36.0, c=0.5, alpha=0.4)
    b = batch_stance(theta_array, rdot_array, thetadot_array, k=36.0, c=0.5, alpha=a)
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, prange
from scipy.integrate import DOP853

__all__ = ["stance", "batch_stance", "StanceResult", "StanceBatch", "STANCE_HORIZON",
           "RTOL", "ATOL", "TF_TOL", "MAX_ITER"]

STANCE_HORIZON = 20.0  #: as ``hopper.STANCE_HORIZON``
RTOL, ATOL = 1e-12, 1e-13  #: as ``slip.RTOL, slip.ATOL``
TF_TOL = 1e-12  #: |T_lo(t_f) - t_f| accepted by the secant (as ``TDSLIP._consistent_tf``)
MAX_ITER = 60  #: secant rounds (``TDSLIP.max_iter``)
EPS = float(np.finfo(float).eps)

# failure codes (mdslip_core.Failure)
NONE, BODY_HIT_GROUND, LEG_HORIZONTAL, FORWARD_REVERSAL = 0, 2, 3, 4
NO_LIFTOFF, NO_FLIGHT, INVALID_CONTROL = 5, 6, 7

# DOP853 tableau (scipy.integrate.DOP853: the Hairer-Wanner coefficients) as global
# tuples: numba freezes them, so every coefficient below is a compile-time constant and
# the stage sums are unrolled over the tableau's nonzero entries (skipping its zeros
# changes no finite sum).
def _row(a):
    return tuple(float(v) for v in a)


_A1, _A2, _A3, _A4, _A5, _A6, _A7, _A8, _A9, _A10, _A11 = (_row(DOP853.A[s]) for s in range(1, 12))
_B = _row(DOP853.B)  # 12
_C = _row(DOP853.C)  # 12
_E3 = _row(DOP853.E3)  # 13
_E5 = _row(DOP853.E5)  # 13
_D0, _D1, _D2, _D3 = (_row(DOP853.D[m]) for m in range(4))  # 16 each
_AX0, _AX1, _AX2 = (_row(DOP853.A_EXTRA[e]) for e in range(3))  # 16 each
_CX = _row(DOP853.C_EXTRA)  # 3


def _check_tableau():
    """The unrolled stage sums skip the tableau's zeros: fail loudly if scipy's differ."""
    def nz(a):
        return tuple(int(j) for j in np.flatnonzero(a))

    late = (0,) + tuple(range(5, 12))
    expect = {1: (0,), 2: (0, 1), 3: (0, 2), 4: (0, 2, 3), 5: (0, 3, 4)}
    expect.update({s: (0,) + tuple(range(3, s)) for s in range(6, 12)})
    ok = all(nz(DOP853.A[s]) == expect[s] for s in range(1, 12))
    ok &= nz(DOP853.B) == late and nz(DOP853.E3) == late and nz(DOP853.E5) == late
    ok &= all(nz(DOP853.D[m]) == (0,) + tuple(range(5, 16)) for m in range(4))
    ok &= nz(DOP853.A_EXTRA[0]) == (0, 6, 7, 8, 9, 10, 11, 12)
    ok &= nz(DOP853.A_EXTRA[1]) == (0, 5, 6, 7, 10, 11, 12, 13)
    ok &= nz(DOP853.A_EXTRA[2]) == (0, 5, 6, 7, 8, 12, 13, 14)
    ok &= DOP853.A.shape == (12, 12) and DOP853.D.shape == (4, 16)
    if not ok:  # pragma: no cover
        raise ImportError("scipy's DOP853 tableau is not the one engine.ode was unrolled for")


_check_tableau()

_NS = 12  #: stages of a step
_ORDER_EST = DOP853.error_estimator_order  # 7
_EXPONENT = -1.0 / (_ORDER_EST + 1)
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0  # scipy.integrate._ivp.rk
NSTATE, NWORK = 4, 7  #: components without / with the work integrals
# workspace rows: K (16 stages), y, y_new, stage state, f, dense-output F (7 rows)
_W_Y, _W_YN, _W_YS, _W_F, _W_DF = 16, 17, 18, 19, 20
_W_ROWS = 27
# per-hopper float outputs
(O_R, O_TH, O_RD, O_THD, O_T, O_HIP, O_DAMP, O_POS, O_UNLOAD, O_TAU0, O_TF, O_STEPS) = range(12)
NOUT = 12
# per-hopper int outputs: stance failure, apex-map failure, secant rounds
NCODE = 3


# --------------------------------------------------------------------------- ODE
@njit(cache=True, error_model="numpy")
def _rhs(t, W, src, dst, k, c, tau0, t_f, n):
    """``slip.integrate_stance.rhs`` (gravity 1) of state row ``src`` into row ``dst``.

    Workspace rows, not array views, are passed around: a view costs a reference-count
    round trip per call, which was half the time of a step.
    """
    r = W[src, 0]
    th = W[src, 1]
    rd = W[src, 2]
    thd = W[src, 3]
    if tau0 != 0.0 and t <= t_f:  # slip._ramp
        tau = tau0 * (1.0 - t / t_f)
    else:
        tau = 0.0
    W[dst, 0] = rd
    W[dst, 1] = thd
    W[dst, 2] = r * thd * thd + k * (1.0 - r) - math.cos(th) - c * rd
    W[dst, 3] = (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)
    if n > NSTATE:
        p = tau * thd
        W[dst, 4] = p
        W[dst, 5] = c * rd * rd
        W[dst, 6] = 0.0 if 0.0 > p else p  # Python max(p, 0.0)


@njit(cache=True, error_model="numpy")
def _rms(W, v, scale, n):
    """scipy ``common.norm(v / scale)`` of workspace rows: RMS norm."""
    s = 0.0
    for i in range(n):
        q = W[v, i] / W[scale, i]
        s += q * q
    return math.sqrt(s) / n ** 0.5


@njit(cache=True, error_model="numpy")
def _pymin(a, b):
    """Python ``min(a, b)`` (keeps ``a`` unless ``b < a``; nan-safe as Python)."""
    return b if b < a else a


@njit(cache=True, error_model="numpy")
def _pymax(a, b):
    """Python ``max(a, b)``."""
    return b if b > a else a


@njit(cache=True, error_model="numpy")
def _initial_step(k, c, tau0, t_f, horizon, rtol, atol, n, W):
    """scipy ``select_initial_step`` for t0 = 0, direction +1, max_step inf.

    y0 = W[_W_Y], f0 = W[_W_F]; rows _W_DF (scale), _W_YS (y1), _W_DF + 1 (f1) are scratch.
    """
    interval = abs(horizon - 0.0)
    if interval == 0.0:
        return 0.0
    sc = _W_DF
    for i in range(n):
        W[sc, i] = atol + abs(W[_W_Y, i]) * rtol
    d0 = _rms(W, _W_Y, sc, n)
    d1 = _rms(W, _W_F, sc, n)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = _pymin(h0, interval)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + h0 * 1.0 * W[_W_F, i]
    _rhs(0.0 + h0 * 1.0, W, _W_YS, _W_DF + 1, k, c, tau0, t_f, n)
    s = 0.0
    for i in range(n):
        q = (W[_W_DF + 1, i] - W[_W_F, i]) / W[sc, i]
        s += q * q
    d2 = (math.sqrt(s) / n ** 0.5) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = _pymax(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / _pymax(d1, d2)) ** (1.0 / (_ORDER_EST + 1))
    return _pymin(_pymin(_pymin(100.0 * h0, h1), interval), math.inf)


@njit(cache=True, error_model="numpy")
def _rk_step(t, h, k, c, tau0, t_f, n, W):
    """scipy ``rk_step``: stages into W[0:13], y_new into W[_W_YN] (f_new = W[12]).

    dy = (sum_j A[s, j] K_j) h summed in increasing j, unrolled over the nonzero entries
    of the tableau (pattern checked at import by :func:`_check_tableau`).
    """
    for i in range(n):
        W[0, i] = W[_W_F, i]
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A1[0]) * h
    _rhs(t + _C[1] * h, W, _W_YS, 1, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A2[0] + W[1, i] * _A2[1]) * h
    _rhs(t + _C[2] * h, W, _W_YS, 2, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A3[0] + W[2, i] * _A3[2]) * h
    _rhs(t + _C[3] * h, W, _W_YS, 3, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A4[0] + W[2, i] * _A4[2] + W[3, i] * _A4[3]) * h
    _rhs(t + _C[4] * h, W, _W_YS, 4, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A5[0] + W[3, i] * _A5[3] + W[4, i] * _A5[4]) * h
    _rhs(t + _C[5] * h, W, _W_YS, 5, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A6[0] + W[3, i] * _A6[3] + W[4, i] * _A6[4]
                                    + W[5, i] * _A6[5]) * h
    _rhs(t + _C[6] * h, W, _W_YS, 6, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A7[0] + W[3, i] * _A7[3] + W[4, i] * _A7[4]
                                    + W[5, i] * _A7[5] + W[6, i] * _A7[6]) * h
    _rhs(t + _C[7] * h, W, _W_YS, 7, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A8[0] + W[3, i] * _A8[3] + W[4, i] * _A8[4]
                                    + W[5, i] * _A8[5] + W[6, i] * _A8[6] + W[7, i] * _A8[7]) * h
    _rhs(t + _C[8] * h, W, _W_YS, 8, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A9[0] + W[3, i] * _A9[3] + W[4, i] * _A9[4]
                                    + W[5, i] * _A9[5] + W[6, i] * _A9[6] + W[7, i] * _A9[7]
                                    + W[8, i] * _A9[8]) * h
    _rhs(t + _C[9] * h, W, _W_YS, 9, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A10[0] + W[3, i] * _A10[3] + W[4, i] * _A10[4]
                                    + W[5, i] * _A10[5] + W[6, i] * _A10[6] + W[7, i] * _A10[7]
                                    + W[8, i] * _A10[8] + W[9, i] * _A10[9]) * h
    _rhs(t + _C[10] * h, W, _W_YS, 10, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _A11[0] + W[3, i] * _A11[3] + W[4, i] * _A11[4]
                                    + W[5, i] * _A11[5] + W[6, i] * _A11[6] + W[7, i] * _A11[7]
                                    + W[8, i] * _A11[8] + W[9, i] * _A11[9]
                                    + W[10, i] * _A11[10]) * h
    _rhs(t + _C[11] * h, W, _W_YS, 11, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YN, i] = W[_W_Y, i] + h * (W[0, i] * _B[0] + W[5, i] * _B[5] + W[6, i] * _B[6]
                                        + W[7, i] * _B[7] + W[8, i] * _B[8] + W[9, i] * _B[9]
                                        + W[10, i] * _B[10] + W[11, i] * _B[11])
    _rhs(t + h, W, _W_YN, _NS, k, c, tau0, t_f, n)


@njit(cache=True, error_model="numpy")
def _error_norm(h, rtol, atol, n, W):
    """DOP853 ``_estimate_error_norm`` with scipy's scale atol + max(|y|, |y_new|) rtol."""
    s5 = 0.0
    s3 = 0.0
    for i in range(n):
        scale = atol + _npmax(abs(W[_W_Y, i]), abs(W[_W_YN, i])) * rtol
        e5 = (W[0, i] * _E5[0] + W[5, i] * _E5[5] + W[6, i] * _E5[6] + W[7, i] * _E5[7]
              + W[8, i] * _E5[8] + W[9, i] * _E5[9] + W[10, i] * _E5[10]
              + W[11, i] * _E5[11]) / scale
        e3 = (W[0, i] * _E3[0] + W[5, i] * _E3[5] + W[6, i] * _E3[6] + W[7, i] * _E3[7]
              + W[8, i] * _E3[8] + W[9, i] * _E3[9] + W[10, i] * _E3[10]
              + W[11, i] * _E3[11]) / scale
        s5 += e5 * e5
        s3 += e3 * e3
    n5 = math.sqrt(s5)
    n3 = math.sqrt(s3)
    n5 = n5 * n5
    n3 = n3 * n3
    if n5 == 0.0 and n3 == 0.0:
        return 0.0
    denom = n5 + 0.01 * n3
    return abs(h) * n5 / math.sqrt(denom * n)


@njit(cache=True, error_model="numpy")
def _npmax(a, b):
    """``np.maximum`` on floats (nan propagates)."""
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


@njit(cache=True, error_model="numpy")
def _dense_prepare(t_old, h, k, c, tau0, t_f, n, W):
    """DOP853 ``_dense_output_impl``: extra stages W[13:16] and F into W[_W_DF:_W_DF+7].

    Needs W[_W_Y] = y_old, W[_W_YN] = y, W[0] = f_old, W[12] = f (the step's stages).
    """
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _AX0[0] + W[6, i] * _AX0[6] + W[7, i] * _AX0[7]
                                    + W[8, i] * _AX0[8] + W[9, i] * _AX0[9] + W[10, i] * _AX0[10]
                                    + W[11, i] * _AX0[11] + W[12, i] * _AX0[12]) * h
    _rhs(t_old + _CX[0] * h, W, _W_YS, 13, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _AX1[0] + W[5, i] * _AX1[5] + W[6, i] * _AX1[6]
                                    + W[7, i] * _AX1[7] + W[10, i] * _AX1[10] + W[11, i] * _AX1[11]
                                    + W[12, i] * _AX1[12] + W[13, i] * _AX1[13]) * h
    _rhs(t_old + _CX[1] * h, W, _W_YS, 14, k, c, tau0, t_f, n)
    for i in range(n):
        W[_W_YS, i] = W[_W_Y, i] + (W[0, i] * _AX2[0] + W[5, i] * _AX2[5] + W[6, i] * _AX2[6]
                                    + W[7, i] * _AX2[7] + W[8, i] * _AX2[8] + W[12, i] * _AX2[12]
                                    + W[13, i] * _AX2[13] + W[14, i] * _AX2[14]) * h
    _rhs(t_old + _CX[2] * h, W, _W_YS, 15, k, c, tau0, t_f, n)
    for i in range(n):
        dy = W[_W_YN, i] - W[_W_Y, i]
        fo = W[0, i]
        W[_W_DF, i] = dy
        W[_W_DF + 1, i] = h * fo - dy
        W[_W_DF + 2, i] = 2.0 * dy - h * (W[_NS, i] + fo)
        W[_W_DF + 3, i] = h * (_D0[0] * W[0, i] + _D0[5] * W[5, i] + _D0[6] * W[6, i]
                               + _D0[7] * W[7, i] + _D0[8] * W[8, i] + _D0[9] * W[9, i]
                               + _D0[10] * W[10, i] + _D0[11] * W[11, i] + _D0[12] * W[12, i]
                               + _D0[13] * W[13, i] + _D0[14] * W[14, i] + _D0[15] * W[15, i])
        W[_W_DF + 4, i] = h * (_D1[0] * W[0, i] + _D1[5] * W[5, i] + _D1[6] * W[6, i]
                               + _D1[7] * W[7, i] + _D1[8] * W[8, i] + _D1[9] * W[9, i]
                               + _D1[10] * W[10, i] + _D1[11] * W[11, i] + _D1[12] * W[12, i]
                               + _D1[13] * W[13, i] + _D1[14] * W[14, i] + _D1[15] * W[15, i])
        W[_W_DF + 5, i] = h * (_D2[0] * W[0, i] + _D2[5] * W[5, i] + _D2[6] * W[6, i]
                               + _D2[7] * W[7, i] + _D2[8] * W[8, i] + _D2[9] * W[9, i]
                               + _D2[10] * W[10, i] + _D2[11] * W[11, i] + _D2[12] * W[12, i]
                               + _D2[13] * W[13, i] + _D2[14] * W[14, i] + _D2[15] * W[15, i])
        W[_W_DF + 6, i] = h * (_D3[0] * W[0, i] + _D3[5] * W[5, i] + _D3[6] * W[6, i]
                               + _D3[7] * W[7, i] + _D3[8] * W[8, i] + _D3[9] * W[9, i]
                               + _D3[10] * W[10, i] + _D3[11] * W[11, i] + _D3[12] * W[12, i]
                               + _D3[13] * W[13, i] + _D3[14] * W[14, i] + _D3[15] * W[15, i])


@njit(cache=True, error_model="numpy")
def _dense(W, i, x):
    """Component i of ``Dop853DenseOutput`` at x = (t - t_old) / h."""
    v = 0.0
    for q in range(7):  # reversed(F): F[6], F[5], ..., F[0]
        v += W[_W_DF + 6 - q, i]
        if q % 2 == 0:
            v *= x
        else:
            v *= 1.0 - x
    return v + W[_W_Y, i]


@njit(cache=True, error_model="numpy")
def _event(ev, tt, t_old, h, k, c, W):
    """Event ``ev`` (0 liftoff, 1 horizontal, 2 collapse) on the dense output at tt."""
    x = (tt - t_old) / h
    if ev == 0:
        return k * (1.0 - _dense(W, 0, x)) - c * _dense(W, 2, x)
    if ev == 1:
        return math.cos(_dense(W, 1, x))
    return _dense(W, 0, x)


@njit(cache=True, error_model="numpy")
def _brentq(ev, xa, xb, t_old, h, k, c, W):
    """scipy.optimize.brentq (Zeros/brentq.c) with xtol = rtol = 4 eps, maxiter 100.

    nan where scipy raises (no sign change on the interpolant).
    """
    xtol = 4.0 * EPS
    rtol = 4.0 * EPS
    xpre, xcur = xa, xb
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    fpre = _event(ev, xpre, t_old, h, k, c, W)
    fcur = _event(ev, xcur, t_old, h, k, c, W)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if (fpre < 0.0) == (fcur < 0.0):
        return math.nan
    for _ in range(100):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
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
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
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
        fcur = _event(ev, xcur, t_old, h, k, c, W)
    return xcur


@njit(cache=True, error_model="numpy")
def _integrate(k, c, r0, th0, rd0, thd0, tau0, t_f, horizon, rtol, atol, n, W, res,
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
        W[_W_Y, i] = 0.0
    W[_W_Y, 0] = r0
    W[_W_Y, 1] = th0
    W[_W_Y, 2] = rd0
    W[_W_Y, 3] = thd0
    _rhs(0.0, W, _W_Y, _W_F, k, c, tau0, t_f, n)
    h_abs = _initial_step(k, c, tau0, t_f, horizon, rtol, atol, n, W)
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
            _rk_step(t, h, k, c, tau0, t_f, n, W)
            err = _error_norm(h, rtol, atol, n, W)
            if err < 1.0:
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = _pymin(MAX_FACTOR, SAFETY * err ** _EXPONENT)
                if rejected:
                    factor = _pymin(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                h_abs *= _pymax(MIN_FACTOR, SAFETY * err ** _EXPONENT)
                rejected = True
        steps += 1
        if js < ts.size and ts[js] <= t_new:  # samples on this step's dense output
            _dense_prepare(t, h, k, c, tau0, t_f, n, W)
            while js < ts.size and ts[js] <= t_new:
                x = (ts[js] - t) / h
                for i in range(4):
                    xs[js, i] = _dense(W, i, x)
                js += 1
        n0 = k * (1.0 - W[_W_YN, 0]) - c * W[_W_YN, 2]
        n1 = math.cos(W[_W_YN, 1])
        n2 = W[_W_YN, 0]
        a0 = g0 >= 0.0 and n0 <= 0.0
        a1 = g1 >= 0.0 and n1 <= 0.0
        a2 = g2 >= 0.0 and n2 <= 0.0
        if a0 or a1 or a2:
            _dense_prepare(t, h, k, c, tau0, t_f, n, W)
            best = math.inf
            kind = -1
            for ev in range(3):
                if (ev == 0 and a0) or (ev == 1 and a1) or (ev == 2 and a2):
                    root = _brentq(ev, t, t_new, t, h, k, c, W)
                    if kind < 0 or root < best:  # argsort: earliest, ties by index
                        best = root
                        kind = ev
            x = (best - t) / h
            for i in range(n):
                res[i] = _dense(W, i, x)
            if kind == 0:
                return NONE, best, steps
            if kind == 1:
                return LEG_HORIZONTAL, best, steps
            return BODY_HIT_GROUND, best, steps
        if t_new - horizon >= 0.0:
            return NO_LIFTOFF, math.nan, steps
        # accept: y <- y_new, f <- f_new
        for i in range(n):
            W[_W_Y, i] = W[_W_YN, i]
            W[_W_F, i] = W[_NS, i]
        t = t_new
        g0 = n0
        g1 = n1
        g2 = n2


# --------------------------------------------------------------------------- TD-SLIP
@njit(cache=True, error_model="numpy")
def _stance_into(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol, max_iter,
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
    W = np.empty((_W_ROWS, NWORK))
    res = np.full(NWORK, math.nan)
    best = np.full(NWORK, math.nan)
    ts0 = np.empty(0)  # no dense-output samples
    xs0 = np.empty((0, 4))
    steps = 0
    fail = NO_LIFTOFF
    t_lo = math.nan
    tau0 = 0.0
    t_f = math.inf
    if alpha != 0.0 and thd0 == 0.0:
        fail = INVALID_CONTROL
    else:
        if alpha != 0.0:
            tau0 = alpha / thd0
        # TDSLIP._consistent_tf: the passive stance first
        fail, t_lo, st = _integrate(k, c, r0, th0, rd0, thd0, 0.0, math.inf, horizon, rtol,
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
            f0, tl0, st = _integrate(k, c, r0, th0, rd0, thd0, tau0, x0, horizon, rtol, atol,
                                     n, W, res, ts0, xs0)
            steps += st
            gg0 = (tl0 if f0 == NONE else math.nan) - x0
            x1 = x0 + gg0 if math.isfinite(gg0) else 0.9 * x0
            fail = NO_LIFTOFF
            t_lo = math.nan
            for it in range(max_iter):
                codes[2] = it + 1
                f1, tl1, st = _integrate(k, c, r0, th0, rd0, thd0, tau0, x1, horizon, rtol,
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
                if x1 <= 0.0:
                    break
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
        s = math.sin(th)
        co = math.cos(th)
        yd = -rd * s - r * co * thd  # model.polar_to_cartesian, hopper._ascend
        zd = rd * co - r * s * thd
        if yd < 0.0:
            codes[1] = FORWARD_REVERSAL
        elif zd <= 0.0:
            codes[1] = NO_FLIGHT
    return fail


@njit(cache=True, error_model="numpy", parallel=True)
def _stance_batch(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol, max_iter,
                  out, codes):
    """``_stance_into`` for every hopper (prange); per-hopper parameter arrays."""
    for j in prange(th0.size):
        _stance_into(k[j], c[j], r0[j], th0[j], rd0[j], thd0[j], alpha[j], horizon, rtol,
                     atol, n, tf_tol, max_iter, out[j], codes[j])


@njit(cache=True, error_model="numpy")
def _stance_serial(k, c, r0, th0, rd0, thd0, alpha, horizon, rtol, atol, n, tf_tol,
                   max_iter, out, codes):
    """``_stance_into`` for every hopper, one thread (the scalar entry: one hopper)."""
    for j in range(th0.size):
        _stance_into(k[j], c[j], r0[j], th0[j], rd0[j], thd0[j], alpha[j], horizon, rtol,
                     atol, n, tf_tol, max_iter, out[j], codes[j])


# --------------------------------------------------------------------------- wrappers
class StanceResult(NamedTuple):
    """One stance: liftoff state and time (nan unless ``failure == 0``), failure codes.

    ``failure``: as ``model.stance(td).failure``; ``map_failure``: as
    ``model.apex_map`` on flat ground (adds FORWARD_REVERSAL / NO_FLIGHT at liftoff).
    ``work``: hip, damping, positive (nan with ``work=False``) and unload, as
    ``res.work``.  ``tau0``, ``t_f``: the TD-SLIP ramp (t_f nan when passive);
    ``iterations``: secant rounds; ``steps``: accepted integrator steps in total.
    """

    r: float
    theta: float
    rdot: float
    thetadot: float
    t_lo: float
    failure: int
    map_failure: int
    hip: float
    damping: float
    positive: float
    unload: float
    tau0: float
    t_f: float
    iterations: int
    steps: int

    @property
    def ok(self) -> bool:
        return self.failure == 0


@dataclass
class StanceBatch:
    """:func:`batch_stance` output, every array of the broadcast input shape."""

    r: np.ndarray
    theta: np.ndarray
    rdot: np.ndarray
    thetadot: np.ndarray
    t_lo: np.ndarray
    failure: np.ndarray
    map_failure: np.ndarray
    hip: np.ndarray
    damping: np.ndarray
    positive: np.ndarray
    unload: np.ndarray
    tau0: np.ndarray
    t_f: np.ndarray
    iterations: np.ndarray
    steps: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        return self.failure == 0

    @property
    def liftoff(self) -> np.ndarray:
        """(..., 4) liftoff states (r, theta, rdot, thetadot)."""
        return np.stack([self.r, self.theta, self.rdot, self.thetadot], axis=-1)


_HALF_PI = math.pi / 2
_RANGES = {  # name: (lo, hi, lo_open, text)
    "theta": (-_HALF_PI, _HALF_PI, False, f"finite and in [{-_HALF_PI}, {_HALF_PI}] rad"),
    "rdot": (-math.inf, math.inf, False, "finite"),
    "thetadot": (-math.inf, math.inf, False, "finite"),
    "r": (0.0, math.inf, True, "finite and > 0"),
    "k": (0.0, math.inf, True, "finite and > 0"),
    "c": (0.0, math.inf, False, "finite and >= 0"),
    "alpha": (-math.inf, math.inf, False, "finite"),
}


def _check_array(name, value):
    lo, hi, lo_open, text = _RANGES[name]
    if isinstance(value, (bool, np.bool_)) or (
            isinstance(value, np.ndarray) and value.dtype == np.bool_):
        raise ValueError(f"{name} must be real number(s) ({text}), got {value!r}")
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real number(s) ({text}), got {value!r}") from None
    bad = ~np.isfinite(a) | (a < lo) | (a > hi)
    if lo_open:
        bad |= a == lo
    if np.any(bad):
        first = float(a[bad].flat[0])
        where = f" (at index {np.argwhere(bad)[0].tolist()})" if a.ndim else ""
        raise ValueError(f"{name} must be {text}, got {first!r}{where}")
    return a


def _check_scalar(name, value, lo, hi, text, lo_open=False, hi_open=False, integer=False):
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be {text}, got {value!r}")
    if integer:
        if not isinstance(value, numbers.Integral) or not lo <= value <= hi:
            raise ValueError(f"{name} must be {text}, got {value!r}")
        return int(value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {text}, got {value!r}") from None
    ok = math.isfinite(v) and lo <= v <= hi and not (lo_open and v == lo) \
        and not (hi_open and v == hi)
    if not ok:
        raise ValueError(f"{name} must be {text}, got {value!r}")
    return v


def _options(horizon, rtol, atol, tf_tol, max_iter):
    return (_check_scalar("horizon", horizon, 0.0, math.inf, "finite and in (0, inf)",
                          lo_open=True),
            _check_scalar("rtol", rtol, 100 * EPS, 1.0,
                          f"finite and in [{100 * EPS}, 1) (scipy's floor 100 eps)",
                          hi_open=True),
            _check_scalar("atol", atol, 0.0, math.inf, "finite and in (0, inf)",
                          lo_open=True),
            _check_scalar("tf_tol", tf_tol, 0.0, math.inf, "finite and in (0, inf)",
                          lo_open=True),
            _check_scalar("max_iter", max_iter, 1, 100000, "an integer in [1, 100000]",
                          integer=True))


def _inputs(theta, rdot, thetadot, k, c, alpha, r):
    names = ("theta", "rdot", "thetadot", "k", "c", "alpha", "r")
    arrays = [_check_array(n, v) for n, v in zip(names, (theta, rdot, thetadot, k, c, alpha, r),
                                                  strict=True)]
    try:
        b = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrays, strict=True))
        raise ValueError(f"input shapes do not broadcast: {shapes}") from None
    flat = {n: np.ascontiguousarray(a, dtype=np.float64).ravel()
            for n, a in zip(names, b, strict=True)}
    return flat, b[0].shape


def _unpack(out, codes):
    return (out[:, O_R], out[:, O_TH], out[:, O_RD], out[:, O_THD], out[:, O_T],
            codes[:, 0], codes[:, 1], out[:, O_HIP], out[:, O_DAMP], out[:, O_POS],
            out[:, O_UNLOAD], out[:, O_TAU0], out[:, O_TF], codes[:, 2],
            out[:, O_STEPS].astype(np.int64))


def stance(theta, rdot, thetadot, k=36.0, c=0.0, alpha=0.0, r=1.0, horizon=STANCE_HORIZON,
           rtol=RTOL, atol=ATOL, work=True, tf_tol=TF_TOL, max_iter=MAX_ITER) -> StanceResult:
    """One stance from touchdown ``(r, theta, rdot, thetadot)``: plain floats and ints.

    Same outcome as ``TDSLIP(k, c).stance(PolarState(r, theta, rdot, thetadot), alpha)``
    (``alpha = 0``: ``SLIP(k, c).stance``) to rounding.  ``work=False`` integrates the
    four states only (work terms nan; the error norm then differs from the scalar
    model's, so results agree to the tolerance, not to rounding).
    """
    vals = []
    for name, v in (("theta", theta), ("rdot", rdot), ("thetadot", thetadot), ("k", k),
                    ("c", c), ("alpha", alpha), ("r", r)):
        a = _check_array(name, v)
        if a.ndim != 0:
            raise ValueError(f"stance takes scalars ({name} has shape {a.shape}); "
                             "use batch_stance for arrays")
        vals.append(np.array([float(a)]))
    opts = _options(horizon, rtol, atol, tf_tol, max_iter)
    out = np.empty((1, NOUT))
    codes = np.empty((1, NCODE), np.int64)
    th_, rd_, thd_, k_, c_, al_, r_ = vals
    _stance_serial(k_, c_, r_, th_, rd_, thd_, al_, opts[0], opts[1], opts[2],
                   NWORK if work else NSTATE, opts[3], opts[4], out, codes)
    fields = _unpack(out, codes)
    return StanceResult(*(int(v[0]) if v.dtype.kind == "i" else float(v[0]) for v in fields))


def batch_stance(theta, rdot, thetadot, k=36.0, c=0.0, alpha=0.0, r=1.0,
                 horizon=STANCE_HORIZON, rtol=RTOL, atol=ATOL, work=True, tf_tol=TF_TOL,
                 max_iter=MAX_ITER, threads=None) -> StanceBatch:
    """Every hopper's stance (inputs broadcast; ``prange`` over hoppers).

    Hopper ``i`` gets exactly the bits :func:`stance` gives for its inputs.
    ``threads``: numba threads for this call (default: numba's current setting).
    """
    a, shape = _inputs(theta, rdot, thetadot, k, c, alpha, r)
    opts = _options(horizon, rtol, atol, tf_tol, max_iter)
    m = a["theta"].size
    out = np.empty((m, NOUT))
    codes = np.empty((m, NCODE), np.int64)
    old = None
    if threads is not None:
        import numba

        if isinstance(threads, bool) or not isinstance(threads, numbers.Integral) \
                or not 1 <= threads <= numba.config.NUMBA_NUM_THREADS:
            raise ValueError(f"threads must be an integer in [1, "
                             f"{numba.config.NUMBA_NUM_THREADS}], got {threads!r}")
        old = numba.get_num_threads()
        numba.set_num_threads(int(threads))
    try:
        _stance_batch(a["k"], a["c"], a["r"], a["theta"], a["rdot"], a["thetadot"], a["alpha"],
                      opts[0], opts[1], opts[2], NWORK if work else NSTATE, opts[3], opts[4],
                      out, codes)
    finally:
        if old is not None:
            import numba

            numba.set_num_threads(old)
    return StanceBatch(*(v.reshape(shape) for v in _unpack(out, codes)))
