"""Compiled DOP853 (Dormand-Prince 8(5,3)) for the stance ODE of :mod:`.stance_rhs`.

Holds scipy's ``DOP853`` ported operation by operation: the tableau (read from
:class:`scipy.integrate.DOP853`), the initial step (``select_initial_step``), one step
(``rk_step``), the 5th/3rd-order blended error norm (``_estimate_error_norm``), the
step-size control constants (safety 0.9, factors in [0.2, 10], exponent -1/8) and the
7th-order dense output (``_dense_output_impl``, ``Dop853DenseOutput``).

Every stage sum is :func:`_combo`: ``sum_j W[j, i] a[j]`` over the tableau row's nonzero
columns in increasing ``j``, read from scipy's arrays at import (skipping zeros changes
no finite sum), with the coefficients as compile-time constants.

All arithmetic is on rows of one workspace ``W`` (see ``_W_*``): rows, not array views,
are passed around (a view costs a reference-count round trip per call).  ``n`` is the
ODE's component count (the RMS norms divide by it), ``m`` the count integrated
(:func:`.stance_rhs.rhs`): the norms sum over the first ``min(m, n)`` components, so
components that are identically zero (m < n) or are a sensitivity (m > n) change no step.

Units: dimensionless (paper Table 1).  Bit-identity contract: the steps are scipy's up to
the summation order of its ``dot`` (stance values agree with the scalar model to ~1e-14).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import DOP853

from .jit import kernel
from .stance_rhs import NWORK, rhs

__all__ = ["NWORK", "SAFETY", "MIN_FACTOR", "MAX_FACTOR", "EXPONENT"]


def _row(a):
    return tuple(float(v) for v in a)


def _nz(a):
    return tuple(int(j) for j in np.flatnonzero(a))


# tableau rows (global tuples: numba freezes them, so every coefficient is a compile-time
# constant) and their nonzero columns
_A1, _A2, _A3, _A4, _A5, _A6, _A7, _A8, _A9, _A10, _A11 = (_row(DOP853.A[s]) for s in range(1, 12))
_N1, _N2, _N3, _N4, _N5, _N6, _N7, _N8, _N9, _N10, _N11 = (_nz(DOP853.A[s]) for s in range(1, 12))
_B, _NB = _row(DOP853.B), _nz(DOP853.B)  # 12
_C = _row(DOP853.C)  # 12
_E3, _NE3 = _row(DOP853.E3), _nz(DOP853.E3)  # 13
_E5, _NE5 = _row(DOP853.E5), _nz(DOP853.E5)  # 13
_D0, _D1, _D2, _D3 = (_row(DOP853.D[m]) for m in range(4))  # 16 each
_ND0, _ND1, _ND2, _ND3 = (_nz(DOP853.D[m]) for m in range(4))
_AX0, _AX1, _AX2 = (_row(DOP853.A_EXTRA[e]) for e in range(3))  # 16 each
_NX0, _NX1, _NX2 = (_nz(DOP853.A_EXTRA[e]) for e in range(3))
_CX = _row(DOP853.C_EXTRA)  # 3
if DOP853.A.shape != (12, 12) or DOP853.D.shape != (4, 16):  # pragma: no cover
    raise ImportError("scipy's DOP853 tableau is not the one engine.dop853 was written for")

NS = 12  #: stages of a step (f_new is stage NS)
_ORDER_EST = DOP853.error_estimator_order  # 7
EXPONENT = -1.0 / (_ORDER_EST + 1)
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0  # scipy.integrate._ivp.rk
# workspace rows: K (16 stages), y, y_new, stage state, f, dense-output F (7 rows)
W_Y, W_YN, W_YS, W_F, W_DF = 16, 17, 18, 19, 20
W_ROWS = 27


@kernel
def _combo(W, i, a, cols):
    """``sum_j W[j, i] a[j]`` over ``cols``, summed left to right in increasing j."""
    v = W[cols[0], i] * a[cols[0]]
    for q in range(1, len(cols)):
        j = cols[q]
        v += W[j, i] * a[j]
    return v


@kernel
def _stage(tt, h, W, dst, a, cols, k, c, tau0, t_f, n, m):
    """Stage ``dst``: y + (sum_j a[j] K_j) h into the stage row, its rhs at ``tt``."""
    for i in range(m):
        W[W_YS, i] = W[W_Y, i] + _combo(W, i, a, cols) * h
    rhs(tt, W, W_YS, dst, k, c, tau0, t_f, n, m)


@kernel
def _rms(W, v, scale, n, m):
    """scipy ``common.norm(v / scale)`` of workspace rows: RMS norm (n components, the
    first min(m, n) nonzero)."""
    s = 0.0
    for i in range(min(m, n)):
        q = W[v, i] / W[scale, i]
        s += q * q
    return math.sqrt(s) / n ** 0.5


@kernel
def pymin(a, b):
    """Python ``min(a, b)`` (keeps ``a`` unless ``b < a``; nan-safe as Python)."""
    return b if b < a else a


@kernel
def pymax(a, b):
    """Python ``max(a, b)``."""
    return b if b > a else a


@kernel
def initial_step(k, c, tau0, t_f, horizon, rtol, atol, n, m, W):
    """scipy ``select_initial_step`` for t0 = 0, direction +1, max_step inf.

    y0 = W[W_Y], f0 = W[W_F]; rows W_DF (scale), W_YS (y1), W_DF + 1 (f1) are scratch.
    """
    interval = abs(horizon - 0.0)
    if interval == 0.0:
        return 0.0
    sc = W_DF
    for i in range(min(m, n)):
        W[sc, i] = atol + abs(W[W_Y, i]) * rtol
    d0 = _rms(W, W_Y, sc, n, m)
    d1 = _rms(W, W_F, sc, n, m)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = pymin(h0, interval)
    for i in range(m):
        W[W_YS, i] = W[W_Y, i] + h0 * 1.0 * W[W_F, i]
    rhs(0.0 + h0 * 1.0, W, W_YS, W_DF + 1, k, c, tau0, t_f, n, m)
    s = 0.0
    for i in range(min(m, n)):
        q = (W[W_DF + 1, i] - W[W_F, i]) / W[sc, i]
        s += q * q
    d2 = (math.sqrt(s) / n ** 0.5) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = pymax(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / pymax(d1, d2)) ** (1.0 / (_ORDER_EST + 1))
    return pymin(pymin(pymin(100.0 * h0, h1), interval), math.inf)


@kernel
def rk_step(t, h, k, c, tau0, t_f, n, m, W):
    """scipy ``rk_step``: stages into W[0:13], y_new into W[W_YN] (f_new = W[NS])."""
    for i in range(m):
        W[0, i] = W[W_F, i]
    _stage(t + _C[1] * h, h, W, 1, _A1, _N1, k, c, tau0, t_f, n, m)
    _stage(t + _C[2] * h, h, W, 2, _A2, _N2, k, c, tau0, t_f, n, m)
    _stage(t + _C[3] * h, h, W, 3, _A3, _N3, k, c, tau0, t_f, n, m)
    _stage(t + _C[4] * h, h, W, 4, _A4, _N4, k, c, tau0, t_f, n, m)
    _stage(t + _C[5] * h, h, W, 5, _A5, _N5, k, c, tau0, t_f, n, m)
    _stage(t + _C[6] * h, h, W, 6, _A6, _N6, k, c, tau0, t_f, n, m)
    _stage(t + _C[7] * h, h, W, 7, _A7, _N7, k, c, tau0, t_f, n, m)
    _stage(t + _C[8] * h, h, W, 8, _A8, _N8, k, c, tau0, t_f, n, m)
    _stage(t + _C[9] * h, h, W, 9, _A9, _N9, k, c, tau0, t_f, n, m)
    _stage(t + _C[10] * h, h, W, 10, _A10, _N10, k, c, tau0, t_f, n, m)
    _stage(t + _C[11] * h, h, W, 11, _A11, _N11, k, c, tau0, t_f, n, m)
    for i in range(m):
        W[W_YN, i] = W[W_Y, i] + h * _combo(W, i, _B, _NB)
    rhs(t + h, W, W_YN, NS, k, c, tau0, t_f, n, m)


@kernel
def error_norm(h, rtol, atol, n, m, W):
    """DOP853 ``_estimate_error_norm`` with scipy's scale atol + max(|y|, |y_new|) rtol."""
    s5 = 0.0
    s3 = 0.0
    for i in range(min(m, n)):
        scale = atol + _npmax(abs(W[W_Y, i]), abs(W[W_YN, i])) * rtol
        e5 = _combo(W, i, _E5, _NE5) / scale
        e3 = _combo(W, i, _E3, _NE3) / scale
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


@kernel
def _npmax(a, b):
    """``np.maximum`` on floats (nan propagates)."""
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


@kernel
def dense_prepare(t_old, h, k, c, tau0, t_f, n, m, W):
    """DOP853 ``_dense_output_impl``: extra stages W[13:16] and F into W[W_DF:W_DF+7].

    Needs W[W_Y] = y_old, W[W_YN] = y, W[0] = f_old, W[12] = f (the step's stages).
    """
    _stage(t_old + _CX[0] * h, h, W, 13, _AX0, _NX0, k, c, tau0, t_f, n, m)
    _stage(t_old + _CX[1] * h, h, W, 14, _AX1, _NX1, k, c, tau0, t_f, n, m)
    _stage(t_old + _CX[2] * h, h, W, 15, _AX2, _NX2, k, c, tau0, t_f, n, m)
    for i in range(m):
        dy = W[W_YN, i] - W[W_Y, i]
        fo = W[0, i]
        W[W_DF, i] = dy
        W[W_DF + 1, i] = h * fo - dy
        W[W_DF + 2, i] = 2.0 * dy - h * (W[NS, i] + fo)
        W[W_DF + 3, i] = h * _combo(W, i, _D0, _ND0)
        W[W_DF + 4, i] = h * _combo(W, i, _D1, _ND1)
        W[W_DF + 5, i] = h * _combo(W, i, _D2, _ND2)
        W[W_DF + 6, i] = h * _combo(W, i, _D3, _ND3)


@kernel
def dense(W, i, x):
    """Component i of ``Dop853DenseOutput`` at x = (t - t_old) / h."""
    v = 0.0
    for q in range(7):  # reversed(F): F[6], F[5], ..., F[0]
        v += W[W_DF + 6 - q, i]
        if q % 2 == 0:
            v *= x
        else:
            v *= 1.0 - x
    return v + W[W_Y, i]
