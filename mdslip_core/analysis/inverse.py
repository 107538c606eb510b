"""The numeric inverse of the apex map, shared by the deadbeat planner and the fixed-point
solvers: controls ``u`` (named unknowns inside a box) that drive a residual ``e(u)``, the
relative apex error, to zero.  A failed stride has no residual (``None``); it counts as
:data:`FAIL_RESIDUAL` per component, so steps into failing strides are rejected.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

from mdslip_core.engine.api import next_apex
from mdslip_core.state import Apex
from mdslip_core.terrain import FLAT, Terrain

#: default search box per unknown (dimensionless; theta_td in rad)
DEFAULT_BOUNDS = {"theta_td": (1e-3, 1.35), "alpha": (-5.0, 5.0), "C0": (-3.0, 3.0),
                  "C1": (-0.8, 0.8)}
FAIL_RESIDUAL = 10.0  #: residual component used when a predicted stride fails


def apex_error(model, apex: Apex, target: Apex, values: dict, terrain: Terrain = FLAT):
    """e(u) = ((z1 - z_d)/z_d, (ydot1 - ydot_d)/ydot_d) of the stride from ``apex`` with the
    controls ``values`` (theta_td and the model's controls); None if the stride fails.

    The stride runs on the compiled engine (``engine.api.next_apex``: the scalar
    map's result to rounding; ``terrain`` may be an encoded pair)."""
    ctrl = {n: values[n] for n in model.controls}
    nxt = next_apex(model, apex, values["theta_td"], terrain, **ctrl)
    if nxt is None:
        return None
    return np.array([(nxt[0] - target.z) / target.z, (nxt[1] - target.ydot) / target.ydot])


def solve_inverse(error, start: dict, free, fixed: dict, bounds: dict = DEFAULT_BOUNDS):
    """Minimise |error(values)| over the unknowns named in ``free`` (others from ``fixed``,
    then ``start``) inside ``bounds``, from ``start``; returns (values, |e|).  One unknown:
    bounded scalar minimisation; more: :func:`_gauss_newton`."""
    free = tuple(free)

    def values_of(x):
        return {**start, **fixed, **dict(zip(free, (float(v) for v in x), strict=True))}

    def fun(x):
        e = error(values_of(x))
        return np.full(2, FAIL_RESIDUAL) if e is None else e

    lo = np.array([bounds[n][0] for n in free])
    hi = np.array([bounds[n][1] for n in free])
    x0 = np.clip([start[n] for n in free], lo + 1e-12, hi - 1e-12)
    if len(free) == 1:
        sol = minimize_scalar(lambda x: float(fun([x]) @ fun([x])), bounds=(lo[0], hi[0]),
                              method="bounded", options={"xatol": 1e-12})
        x = np.array([sol.x])
        if float(fun(x) @ fun(x)) > float(fun(x0) @ fun(x0)):
            x = x0
    else:
        x = _gauss_newton(fun, x0, lo, hi)
    e = fun(x)
    return values_of(x), float(np.linalg.norm(e))


def _gauss_newton(fun, x0, lo, hi, max_iter=30, rel_step=1e-7, ftol=1e-14, max_nfev=80):
    """Damped Gauss-Newton/Broyden iteration on ``fun`` inside the box [lo, hi].

    The Jacobian is a forward difference, refreshed only when a Broyden-updated
    step fails; the step is the minimum-norm least-squares solution (``lstsq``), so
    square, under- and over-determined systems all work.  Steps are halved (up to 8
    times) until |e| decreases; failed strides (FAIL_RESIDUAL) are thereby rejected.
    Stops at |e| < ``ftol`` (the noise floor of the integrated maps is ~1e-14) or after
    about ``max_nfev`` evaluations of ``fun``.
    """
    calls = [0]
    raw = fun

    def fun(x):
        calls[0] += 1
        return raw(x)

    x = np.asarray(x0, float)
    e = fun(x)
    jac, fresh = _fd_jacobian(fun, x, e, hi, rel_step), True
    for _ in range(max_iter):
        norm = float(np.linalg.norm(e))
        if norm < ftol or calls[0] >= max_nfev:
            break
        if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(e))):
            break  # a non-finite Jacobian (FAIL_RESIDUAL-sized differences): no step
        try:
            step = np.linalg.lstsq(jac, -e, rcond=None)[0]
        except np.linalg.LinAlgError:  # SVD did not converge: stop at the best x so far
            break
        for halving in range(9):
            xn = np.clip(x + 0.5**halving * step, lo, hi)
            en = fun(xn)
            if float(np.linalg.norm(en)) < norm:
                break
        else:
            if fresh:
                break
            jac, fresh = _fd_jacobian(fun, x, e, hi, rel_step), True
            continue
        s_, y_ = xn - x, en - e
        if s_ @ s_ > 0.0:
            jac = jac + np.outer(y_ - jac @ s_, s_) / (s_ @ s_)
        x, e, fresh = xn, en, False
    return x


def _fd_jacobian(fun, x, e, hi, rel_step):
    h = rel_step * np.maximum(1.0, np.abs(x))
    h = np.where(x + h > hi, -h, h)
    return np.column_stack([(fun(x + h[i] * np.eye(x.size)[i]) - e) / h[i]
                            for i in range(x.size)])
