"""The damped Gauss-Newton/Broyden solve of the apex-map inverse, compiled with its residual.

:func:`gauss_newton` minimises |e(x)| inside a box, where e is the relative apex error
of one predicted stride (``analysis.inverse.apex_error``): the stride kernel
:func:`.hopper.stride_into` runs for every residual, so a solve is one compiled call
with no Python per evaluation.  The problem is packed in a float array (:func:`problem`:
model code, k, c, horizon, apex, target, the full values ``(theta_td, u0, u1)``) and
``free``, the value slots the unknowns ``x`` fill.

The algorithm is written once (:func:`_solve`) and bound twice: compiled with the
stride residual (:func:`gauss_newton`), and as plain Python with a Python residual
``fun(x)`` (:func:`gauss_newton_py`, for models and terrains the engine cannot run).

Units: dimensionless (paper Table 1).
"""
from __future__ import annotations

import math
import types

import numpy as np

from .contact import MU_OFF
from .flight import F_YD, F_Z, NFIELD, NONE
from .hopper import stride_into
from .jit import kernel

FAIL_RESIDUAL = 10.0  #: residual component used when a predicted stride fails
MAX_ITER = 30  #: Gauss-Newton iterations (a Jacobian refresh counts as one)
MAX_NFEV = 80  #: about this many residual evaluations at most
#: the planner's limits (real time): (iterations, residuals, refresh after a damped step)
PLAN_LIMITS = (MAX_ITER, MAX_NFEV, False)
#: the fixed-point solves' limits (offline): a damped step refreshes the Jacobian, since
#: Broyden's update from a short step crawls along curved valleys (TD-SLIP gaits)
FIXED_POINT_LIMITS = (100, 240, True)
REL_STEP = 1e-7  #: forward-difference step, relative to max(1, |x|)
FTOL = 1e-14  #: |e| accepted as converged (the noise floor of the integrated maps)
HALVINGS = 9  #: step lengths 1, 1/2, ..., 1/256 tried before a step is rejected

#: slots of the packed problem (:func:`problem`)
P_MODEL, P_K, P_C, P_H, P_Z, P_YD, P_Y, P_ZT, P_YDT, P_MU, P_V = range(11)
NPROB = P_V + 3


def problem(code, k, c, horizon, apex, target, values, mu=MU_OFF) -> np.ndarray:
    """The packed problem: kernel model ``code``, k, c, stance horizon, apex (z, ydot, y),
    target (z, ydot), contact ``mu`` (:data:`.contact.MU_OFF`: none) and ``values`` =
    (theta_td, u0, u1) (the fixed ones and the start)."""
    return np.array([code, k, c, horizon, apex[0], apex[1], apex[2], target[0], target[1],
                     mu, *values], np.float64)


@kernel
def stride_error(prob, free, kind, tp, x):
    """e(x) = ((z1 - z_d)/z_d, (ydot1 - ydot_d)/ydot_d) of the stride with ``x`` in the
    value slots ``free``; FAIL_RESIDUAL per component if the stride fails."""
    v = prob[P_V:P_V + 3].copy()
    for i in range(free.size):
        v[free[i]] = x[i]
    row = np.empty(NFIELD)
    fail = stride_into(int(prob[P_MODEL]), prob[P_Z], prob[P_YD], prob[P_Y], v[0], v[1],
                       v[2], prob[P_K], prob[P_C], kind, tp, prob[P_H], prob[P_MU], False,
                       row)
    e = np.empty(2)
    if fail != NONE:
        e[:] = FAIL_RESIDUAL
    else:
        e[0] = (row[F_Z] - prob[P_ZT]) / prob[P_ZT]
        e[1] = (row[F_YD] - prob[P_YDT]) / prob[P_YDT]
    return e


def _norm(e):
    return math.sqrt(e[0] * e[0] + e[1] * e[1])


def _solve(prob, free, kind, tp, x0, lo, hi, max_iter, max_nfev, refresh):
    """Damped Gauss-Newton/Broyden from ``x0`` inside [lo, hi]: returns (x, e(x)).

    The Jacobian is a forward difference, refreshed only when a Broyden-updated step
    fails; the step is the minimum-norm least-squares solution (``lstsq``: square,
    under- and over-determined systems).  Steps are halved until |e| decreases (a step
    into a failing stride, FAIL_RESIDUAL, is so rejected); with ``refresh`` a damped step
    (halved at least once) is followed by a fresh Jacobian.  Stops at |e| < FTOL, after
    ``max_iter`` iterations or about ``max_nfev`` residuals, when a fresh Jacobian's step
    fails, or at a non-finite Jacobian or residual (limits: :data:`PLAN_LIMITS`,
    :data:`FIXED_POINT_LIMITS`).
    """
    n = x0.size
    x = x0.copy()
    e = _error(prob, free, kind, tp, x)
    nfev = 1
    jac = np.empty((2, n))
    stale, fresh = True, False
    for _ in range(max_iter):
        norm = _norm(e)
        if norm < FTOL or nfev >= max_nfev:
            break
        if stale:  # forward differences, stepping inward at the upper bound
            for i in range(n):
                xp = x.copy()
                h = REL_STEP * max(1.0, abs(x[i]))
                h = -h if x[i] + h > hi[i] else h
                xp[i] = x[i] + h
                jac[:, i] = (_error(prob, free, kind, tp, xp) - e) / h
            nfev += n
            stale, fresh = False, True
        if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(e))):
            break  # no least-squares step from non-finite numbers (lstsq would raise)
        step = np.linalg.lstsq(jac, -e, -1.0)[0]  # rcond < 0: machine precision
        xn = x.copy()
        en = e
        accepted = False
        for halving in range(HALVINGS):
            for i in range(n):
                xn[i] = min(max(x[i] + 0.5**halving * step[i], lo[i]), hi[i])
            en = _error(prob, free, kind, tp, xn)
            nfev += 1
            if _norm(en) < norm:
                accepted = True
                break
        if not accepted:
            if fresh:
                break
            stale = True
            continue
        _broyden(jac, xn - x, en - e)
        x, e, fresh = xn, en, False
        stale = refresh and halving > 0
    return x, e


@kernel
def _broyden(jac, s, de):
    """Broyden's rank-one update of ``jac`` in place for the step ``s`` and the change
    ``de`` of the residual: jac += (de - jac s) s^T / (s^T s)."""
    ss = 0.0
    for i in range(s.size):
        ss += s[i] * s[i]
    if ss > 0.0:
        for j in range(2):
            d = de[j]
            for i in range(s.size):
                d -= jac[j, i] * s[i]
            for i in range(s.size):
                jac[j, i] += d * s[i] / ss


def _python_error(fun, free, kind, tp, x):
    """The Python binding's residual: ``fun(x)`` (``prob`` is the callable itself)."""
    return np.asarray(fun(x), np.float64)


_error = stride_error
_norm = kernel(_norm)
gauss_newton = kernel(_solve)
gauss_newton.__doc__ = "Compiled :func:`_solve` on the stride residual (:func:`stride_error`)."
#: :func:`_solve` as plain Python on ``fun(x)``: ``gauss_newton_py(fun, None, 0, None, x0,
#: lo, hi, *limits)`` (same code object, only the residual differs)
gauss_newton_py = types.FunctionType(_solve.__code__, {**globals(), "_error": _python_error},
                                     "gauss_newton_py")
