"""Fixed points of the apex return map on flat ground (eq 37): w* = F(w*; u).

* SLIP, c = 0: energy is conserved, so z_next = z forces ydot_next = ydot and the
  fixed point is the 1-D root of z_next(theta_td) - z (brentq).
* TD-SLIP: (theta_td, alpha) from the 2x2 system F(w*) = w*.
* MD-SLIP symmetric gait: C0 = C1 = 0 and theta_td from t_b = t_theta0 (eqs 34-36,
  :meth:`MDSLIP.symmetric_theta_td`).
* MD-SLIP asymmetric family: any two of (theta_td, C0, C1) given the third; the
  family is parameterised by theta_td and starts at the symmetric gait.

The 2x2 solves use the planner's inverse solver
(:func:`mdslip_core.analysis.inverse.solve_inverse`) with the apex itself as target: a
fixed point is a deadbeat plan from w* to w*.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from mdslip_core.analysis.inverse import DEFAULT_BOUNDS, ApexError, solve_inverse
from mdslip_core.engine.inverse import FIXED_POINT_LIMITS
from mdslip_core.models.bridge import next_apex
from mdslip_core.models.hopper import APEX_Z_RANGE, check_apex
from mdslip_core.models.mdslip import MDSLIP
from mdslip_core.models.slip import SLIP, TDSLIP
from mdslip_core.state import Apex
from mdslip_core.validate import check_finite, quiet

FP_TOL = 1e-9  #: max |F(w) - w| accepted as a fixed point
#: start-angle scan of the fixed-point solves [rad] (fine at small angles: slow gaits)
THETA_SCAN = np.concatenate([[0.004, 0.008, 0.015, 0.025, 0.035], np.linspace(0.05, 1.3, 26)])


@dataclass
class FixedPoint:
    """A periodic gait: ``apex`` w*, ``theta_td`` [rad], model ``controls``; ``residual`` is
    max |F(w*) - w*| (nan if the stride fails), ``ok`` means residual <= FP_TOL;
    ``neutral`` marks a gait inside a family of fixed points (one eigenvalue is 1)."""

    apex: Apex
    theta_td: float
    controls: dict
    residual: float
    neutral: bool = False
    message: str = ""

    @property
    def ok(self) -> bool:
        return bool(self.residual <= FP_TOL)


def map_residual(model, apex: Apex, theta_td: float, controls: dict) -> float:
    """max(|z1 - z|, |ydot1 - ydot|) of one flat-ground stride (nan if it fails)."""
    if not math.isfinite(theta_td):
        return math.nan
    res = model.apex_map(apex, theta_td, **controls)
    if not res.ok:
        return math.nan
    return max(abs(res.apex.z - apex.z), abs(res.apex.ydot - apex.ydot))


def _apex(apex: Apex) -> Apex:
    """z in [0, 1e3], ydot in [0, 100] (ValueError naming the field outside)."""
    a = check_apex(apex)
    return Apex(check_finite("apex.z", a.z, 0.0, APEX_Z_RANGE[1]), a.ydot)


def _theta_range(apex: Apex):
    """Touchdown angles for which the toe reaches flat ground from ``apex``."""
    lo = math.acos(apex.z) + 1e-9 if apex.z < 1.0 else DEFAULT_BOUNDS["theta_td"][0]
    return lo, DEFAULT_BOUNDS["theta_td"][1]


def _finish(model, apex, theta, controls, neutral, message=""):
    return FixedPoint(apex, float(theta), controls, map_residual(model, apex, theta, controls),
                      neutral, message)


def slip_fixed_point(model: SLIP, apex: Apex, guess: float | None = None) -> FixedPoint:
    """Conservative SLIP gait through ``apex``: theta_td with z_next = z (c must be 0)."""
    if model.c != 0.0 or not isinstance(model, SLIP):
        raise ValueError(f"slip_fixed_point needs SLIP with c = 0 (energy conservation), "
                         f"got {model!r}")
    apex = _apex(apex)

    def gap(th):
        res = model.apex_map(apex, th)
        return res.apex.z - apex.z if res.ok else math.nan

    lo, hi = _theta_range(apex)
    if guess is None:
        guess = MDSLIP(model.k).symmetric_theta_td(apex)
    bracket = _bracket(gap, guess if math.isfinite(guess) else 0.5 * (lo + hi), lo, hi)
    if bracket is None:
        return FixedPoint(apex, math.nan, {}, math.nan, True, "no SLIP fixed point found")
    th = brentq(gap, *bracket, xtol=1e-15, rtol=1e-15, maxiter=200)
    return _finish(model, apex, th, {}, True)


def _bracket(f, x0, lo, hi, step=0.01, shrink=8):
    """Search outward from ``x0`` for a sign change of ``f`` within [lo, hi].  Where the
    next point fails (nan) after a finite one, the step is halved up to ``shrink`` times
    first: a root can sit just below a failing range (slow SLIP gaits, theta ~ 0.008)."""
    x0 = min(max(x0, lo), hi)
    f0 = f(x0)
    for direction in (1.0, -1.0):
        a, fa, h = x0, f0, step
        while lo <= a <= hi:
            b = min(max(a + direction * h, lo), hi)
            fb = f(b)
            if math.isfinite(fa) and math.isfinite(fb) and fa * fb <= 0.0:
                return (a, b) if a < b else (b, a)
            if math.isfinite(fa) and not math.isfinite(fb) and h > step / 2**shrink:
                h *= 0.5
                continue
            h = step
            if b in (lo, hi):
                break
            a, fa = b, fb
    return None


def mdslip_symmetric_fixed_point(model: MDSLIP, apex: Apex) -> FixedPoint:
    """Symmetric MD-SLIP gait through ``apex`` (C0 = C1 = 0, eqs 34-36)."""
    apex = _apex(apex)
    th = model.symmetric_theta_td(apex)
    return _finish(model, apex, th, {"C0": 0.0, "C1": 0.0}, True)


def _solve_fixed(model, apex: Apex, start: dict, free, restarts: int = 2) -> FixedPoint:
    """F(w) = w for the unknowns ``free`` from ``start``; a solve that ends short of
    FP_TOL but 10x lower than it began is restarted from its end (a fresh budget)."""
    error = ApexError(model, apex, apex)
    values, res = solve_inverse(error, start, free, {}, limits=FIXED_POINT_LIMITS)
    for _ in range(restarts):
        if res <= FP_TOL * 1e-3:
            break
        again, res2 = solve_inverse(error, values, free, {}, limits=FIXED_POINT_LIMITS)
        if not res2 < 0.1 * res:
            break
        values, res = again, res2
    ctrl = {n: values[n] for n in model.controls}
    return _finish(model, apex, values["theta_td"], ctrl, False)


def mdslip_fixed_point(model: MDSLIP, apex: Apex, theta_td: float | None = None,
                       C1: float | None = None, guess: dict | None = None) -> FixedPoint:
    """Asymmetric MD-SLIP gait through ``apex``: give ``theta_td`` (solve C0, C1) or ``C1``
    (solve theta_td, C0).  ``guess`` seeds the unknowns (default: the symmetric gait)."""
    if (theta_td is None) == (C1 is None):
        raise ValueError("mdslip_fixed_point needs exactly one of theta_td or C1")
    apex = _apex(apex)
    start = {"theta_td": model.symmetric_theta_td(apex), "C0": 0.0, "C1": 0.0}
    start.update(guess or {})
    if theta_td is not None:
        start["theta_td"] = check_finite("theta_td", theta_td, *_theta_range(apex))
        free = ("C0", "C1")
    else:
        start["C1"] = check_finite("C1", C1, *DEFAULT_BOUNDS["C1"])
        free = ("theta_td", "C0")
    if not math.isfinite(start["theta_td"]):
        start["theta_td"] = 0.5 * sum(_theta_range(apex))
    return _solve_fixed(model, apex, start, free)


def tdslip_fixed_point(model: TDSLIP, apex: Apex, guess: dict | None = None) -> FixedPoint:
    """TD-SLIP gait through ``apex``: (theta_td, alpha) with F(w*) = w*."""
    apex = _apex(apex)
    start = {"theta_td": MDSLIP(model.k).symmetric_theta_td(apex), "alpha": 0.0}
    start.update(guess or {})
    if not math.isfinite(start["theta_td"]):
        start["theta_td"] = 0.5 * sum(_theta_range(apex))
    if guess is not None:
        return _solve_fixed(model, apex, start, ("theta_td", "alpha"))
    start["alpha"] = _alpha_guess(model, apex, start["theta_td"])
    fp = _solve_fixed(model, apex, start, ("theta_td", "alpha"))
    th = math.nan if fp.ok else _scan_start(model, apex, {"alpha": 0.0})
    if math.isfinite(th):  # the symmetric-angle start missed: restart from the scan
        alt = _solve_fixed(model, apex, {"theta_td": th,
                                         "alpha": _alpha_guess(model, apex, th)},
                           ("theta_td", "alpha"))
        if alt.ok or (math.isfinite(alt.residual) and not fp.residual <= alt.residual):
            return alt
    return fp



def _scan_start(model, apex: Apex, fixed: dict) -> float:
    """The :data:`THETA_SCAN` angle whose flat stride (controls ``fixed``) lands nearest
    to ``apex`` itself, |e| relative as the inverse solver's; nan if every stride fails."""
    best, cost = math.nan, math.inf
    for th in THETA_SCAN:
        nxt = next_apex(model, apex, float(th), **fixed)
        if nxt is None:
            continue
        e = math.hypot((nxt[0] - apex.z) / apex.z, (nxt[1] - apex.ydot) / apex.ydot)
        if e < cost:
            best, cost = float(th), e
    return best


def _alpha_guess(model: TDSLIP, apex: Apex, theta_td: float) -> float:
    """alpha replacing the passive stance's energy loss: tau theta_dot ~ alpha (1 - t/t_f)
    (tau0 = alpha/theta_dot_td) gives hip work ~ alpha t_s / 2."""
    passive = model.apex_map(apex, theta_td)
    if not passive.ok:
        return 0.0
    loss = apex.energy - passive.apex.energy
    return float(np.clip(2.0 * loss / passive.t_stance, *DEFAULT_BOUNDS["alpha"]))


def fixed_point(model, apex: Apex, **kwargs) -> FixedPoint:
    """Dispatch: SLIP (c=0), TD-SLIP, MD-SLIP (symmetric unless theta_td/C1 given).

    Valid inputs (ValueError naming the field outside): ``apex.z`` in [0, 1e3],
    ``apex.ydot`` in [0, 100]; ``theta_td`` / ``C1`` / guesses as their solvers
    document.  No fixed point gives ``FixedPoint.ok`` False; no RuntimeWarning escapes."""
    _apex(apex)
    with quiet():
        return _fixed_point(model, apex, **kwargs)


def _fixed_point(model, apex: Apex, **kwargs) -> FixedPoint:
    if isinstance(model, MDSLIP):
        if kwargs:
            return mdslip_fixed_point(model, apex, **kwargs)
        return mdslip_symmetric_fixed_point(model, apex)
    if isinstance(model, TDSLIP):
        return tdslip_fixed_point(model, apex, **kwargs)
    if isinstance(model, SLIP):
        return slip_fixed_point(model, apex, **kwargs)
    raise ValueError(f"model must be SLIP, TDSLIP or MDSLIP, got {model!r}")
