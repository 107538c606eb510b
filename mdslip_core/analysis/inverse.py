"""The numeric inverse of the apex map, shared by the deadbeat planner and the fixed-point
solvers: controls ``u`` (named unknowns inside a box) that drive a residual ``e(u)``, the
relative apex error, to zero.  A failed stride has no residual (``None``); it counts as
:data:`FAIL_RESIDUAL` per component, so steps into failing strides are rejected.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from mdslip_core.engine.contact import MU_OFF
from mdslip_core.engine.inverse import (
    FAIL_RESIDUAL,
    PLAN_LIMITS,
    gauss_newton,
    gauss_newton_py,
    problem,
)
from mdslip_core.models.bridge import _fast_inputs, model_code, next_apex
from mdslip_core.state import Apex
from mdslip_core.terrain import FLAT, Terrain

EXACT = 1e-10  #: |e| of a solve that needs no second search (one unknown)
#: default search box per unknown (dimensionless; theta_td in rad)
DEFAULT_BOUNDS = {"theta_td": (1e-3, 1.35), "alpha": (-5.0, 5.0), "C0": (-3.0, 3.0),
                  "C1": (-0.8, 0.8)}


def apex_error(model, apex: Apex, target: Apex, values: dict, terrain: Terrain = FLAT,
               mu=None):
    """e(u) = ((z1 - z_d)/z_d, (ydot1 - ydot_d)/ydot_d) of the stride from ``apex`` with the
    controls ``values`` (theta_td and the model's controls); None if the stride fails
    (with ``mu``: also if its stance leaves the friction cone, ``Failure.TOE_SLIP``).

    The stride runs on the compiled engine (``models.bridge.next_apex``: the scalar
    map's result to rounding; ``terrain`` may be an encoded pair)."""
    ctrl = {n: values[n] for n in model.controls}
    nxt = next_apex(model, apex, values["theta_td"], terrain, mu, **ctrl)
    if nxt is None:
        return None
    return np.array([(nxt[0] - target.z) / target.z, (nxt[1] - target.ydot) / target.ydot])


class ApexError:
    """e(u) of :func:`apex_error` for one stride problem, callable on value dicts; also the
    packed problem of the compiled solver (:meth:`compiled`)."""

    def __init__(self, model, apex: Apex, target: Apex, terrain: Terrain = FLAT, mu=None):
        self.model, self.apex, self.target, self.terrain = model, apex, target, terrain
        self.mu = mu

    def __call__(self, values: dict):
        return apex_error(self.model, self.apex, self.target, values, self.terrain, self.mu)

    def compiled(self, values: dict, free, lo, hi):
        """(prob, slots, kind, params) for ``engine.inverse.gauss_newton`` with the
        unknowns ``free`` boxed in [lo, hi], or None if the engine cannot run every
        stride of the box as ``model.apex_map`` would (then the Python binding solves)."""
        model = self.model
        ctrl = {n: values[n] for n in model.controls}
        code = _fast_inputs(model, self.apex, values["theta_td"], self.terrain, ctrl)
        box = {n: (a, b) for n, a, b in zip(free, lo, hi, strict=True)}
        if code is None or not all(math.isfinite(a) and math.isfinite(b)
                                   for a, b in box.values()):
            return None
        m, names = model_code(model)
        slots = {"theta_td": 0, **{n: j + 1 for j, n in enumerate(names)}}
        th_lo, th_hi = box.get("theta_td", (0.0, 0.0))
        if not set(free) <= set(slots) or th_lo < -math.pi / 2 or th_hi > math.pi / 2:
            return None
        vals = [values["theta_td"], *(values[n] for n in names), 0.0, 0.0][:3]
        a, t = self.apex, self.target
        prob = problem(m, model.k, model.c, model.stance_horizon, (a.z, a.ydot, a.y),
                       (t.z, t.ydot), vals, MU_OFF if self.mu is None else float(self.mu))
        return prob, np.array([slots[n] for n in free], np.int64), code[0], code[1]


def solve_inverse(error, start: dict, free, fixed: dict, bounds: dict = DEFAULT_BOUNDS,
                  limits=PLAN_LIMITS):
    """Minimise |error(values)| over the unknowns named in ``free`` (others from ``fixed``,
    then ``start``) inside ``bounds``, from ``start``; returns (values, |e|).  The damped
    Gauss-Newton of :mod:`mdslip_core.engine.inverse`: one compiled call when ``error`` is
    an :class:`ApexError` the engine can run, else its Python binding on ``error``.  With
    one unknown (SLIP's theta_td for two targets) a result above :data:`EXACT` is
    compared with a bounded scalar minimisation over the box, and the lower kept.
    ``limits``: the solver's (iterations, residuals, refresh) budget."""
    free = tuple(free)

    def values_of(x):
        return {**start, **fixed, **dict(zip(free, (float(v) for v in x), strict=True))}

    def fun(x):
        e = error(values_of(x))
        return np.full(2, FAIL_RESIDUAL) if e is None else e

    lo = np.array([bounds[n][0] for n in free], np.float64)
    hi = np.array([bounds[n][1] for n in free], np.float64)
    x0 = np.clip([start[n] for n in free], lo + 1e-12, hi - 1e-12)
    packed = error.compiled(values_of(x0), free, lo, hi) \
        if isinstance(error, ApexError) else None
    x, e = (gauss_newton(*packed, x0, lo, hi, *limits) if packed is not None
            else gauss_newton_py(fun, None, 0, None, x0, lo, hi, *limits))
    if len(free) == 1 and not np.linalg.norm(e) <= EXACT:
        # one unknown, two targets: Gauss-Newton stops at the nearest stationary point;
        # the bounded scalar search over the whole box may find a lower least squares
        sol = minimize_scalar(lambda v: float(fun([v]) @ fun([v])), bounds=(lo[0], hi[0]),
                              method="bounded", options={"xatol": 1e-12})
        e2 = fun(np.array([sol.x]))
        if float(e2 @ e2) < float(e @ e):
            x, e = np.array([sol.x]), e2
    return values_of(x), float(np.linalg.norm(e))
