"""Asymmetric MD-SLIP gaits: the eq 43 optimisation and the stable theta_td range (Figs 8-10).

For a fixed apex w* the gaits through it form a one-parameter family: for each
touchdown angle theta_td the controls (C0, C1) solve F(w*) = w*
(:func:`mdslip_core.analysis.fixed_points.mdslip_fixed_point`).  The family is followed by
continuation from the symmetric gait (theta_sym, C0 = C1 = 0), so eq 43,

    min over (theta_td, C0, C1) of max(|lambda_1|, |lambda_2|)  s.t.  F(w*) = w*,

becomes a bounded 1-D minimisation over theta_td (scan + ``minimize_scalar``).
On the family both eigenvalues count (no neutral direction: at theta_sym one
eigenvalue is exactly 1).  ``max_stable_theta`` is the largest theta_td of the
connected stable interval next to theta_sym (Fig 9); Fig 10 shows the angle
bisector (theta_td + theta_lo)/2 there (0 for a symmetric stance).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from mdslip_core.analysis.contact import gait_friction
from mdslip_core.analysis.fixed_points import mdslip_fixed_point, mdslip_symmetric_fixed_point
from mdslip_core.analysis.stability import GaitStability, gait_stability
from mdslip_core.models.contact import check_mu
from mdslip_core.state import Apex
from mdslip_core.validate import quiet

SPAN = 0.35    #: theta_td range searched above theta_sym [rad]
N_SCAN = 24    #: continuation steps over SPAN


@dataclass
class FamilyGait:
    """One member of the asymmetric family: stability plus the liftoff angle [rad]."""

    stability: GaitStability
    theta_lo: float

    @property
    def theta_td(self) -> float:
        return self.stability.fixed_point.theta_td

    @property
    def controls(self) -> dict:
        return self.stability.fixed_point.controls

    @property
    def rho(self) -> float:
        """max |lambda| (both eigenvalues)."""
        return float(np.max(np.abs(self.stability.eigenvalues)))

    @property
    def bisector(self) -> float:
        """Angle bisector (theta_td + theta_lo)/2 [rad] (Fig 10)."""
        return 0.5 * (self.theta_td + self.theta_lo)


def family_gait(model, apex: Apex, theta_td: float, guess: dict | None = None,
                method: str = "central") -> FamilyGait | None:
    """The family member at ``theta_td`` (None if no fixed point or a stride fails)."""
    return _member(model, mdslip_fixed_point(model, apex, theta_td=theta_td, guess=guess),
                   method)


def _member(model, fp, method: str = "central") -> FamilyGait | None:
    """The fixed point ``fp`` as a family member: both eigenvalues count (None if it is
    not converged or a perturbed stride fails)."""
    if not fp.ok:
        return None
    try:
        st = gait_stability(model, fp, method)
    except ArithmeticError:
        return None
    st.neutral = False
    lo = model.apex_map(fp.apex, fp.theta_td, **fp.controls).liftoff
    return FamilyGait(st, lo.theta)


def mdslip_family(model, apex: Apex, thetas, method: str = "central", seed=None) -> list:
    """Family members at the angles ``thetas`` by continuation from ``seed`` (a
    :class:`FixedPoint` through ``apex``; default the symmetric gait); entries are None
    where the family is lost (continuation stops there)."""
    thetas = np.asarray(thetas, float)
    sym = mdslip_symmetric_fixed_point(model, apex) if seed is None else seed
    out = [None] * thetas.size
    if not sym.ok:
        return out
    for side in (thetas >= sym.theta_td, thetas < sym.theta_td):
        idx = np.flatnonzero(side)
        idx = idx[np.argsort(np.abs(thetas[idx] - sym.theta_td))]
        guess = dict(sym.controls)
        for i in idx:
            g = family_gait(model, apex, float(thetas[i]), guess, method)
            if g is None:
                break
            out[i], guess = g, dict(g.controls)
    return out


def _march(model, apex: Apex, span: float, n: int):
    """Family members on theta_sym + span * (1..n) / n (below 1.35), each continued from
    the last member found; None where the solve fails (the family can reappear beyond)."""
    sym = mdslip_symmetric_fixed_point(model, apex)
    if not sym.ok:
        return sym, []
    members, guess = [], dict(sym.controls)
    for th in _grid(sym.theta_td, span, n):
        g = family_gait(model, apex, float(th), guess)
        members.append(g)
        if g is not None:
            guess = dict(g.controls)
    return sym, members


def _grid(theta_sym: float, span: float, n: int) -> np.ndarray:
    """The march's angles theta_sym + span * (1..n) / n below 1.35 rad."""
    th = theta_sym + span * np.arange(1, n + 1) / n
    return th[th < 1.35]


def contact_feasible(model, gait: FamilyGait, mu: float) -> bool:
    """True if the gait's stance keeps N >= 0 and |T| <= mu N throughout: the map with
    ``mu`` completes the stride (its sampled check, ``models.contact``) and the dense
    demand of :func:`mdslip_core.analysis.contact.gait_friction` (2000 samples) is within
    ``mu`` with no tensile sample."""
    fp = gait.stability.fixed_point
    if not model.apex_map(fp.apex, fp.theta_td, mu=mu, **fp.controls).ok:
        return False
    d = gait_friction(model, fp.apex, fp.theta_td, **fp.controls)
    return d is not None and not d.tensile and d.mu_max <= mu


def optimise_gait(model, apex: Apex, span: float = SPAN, n: int = N_SCAN,
                  mu: float | None = None) -> FamilyGait | None:
    """eq 43: the gait through ``apex`` with the smallest max|lambda| (None if there is no
    symmetric gait).

    The best member of the :func:`_march` grid is refined by a bounded scalar search
    between its grid neighbours (``xatol`` 1e-7 rad).  The symmetric gait itself
    (max|lambda| >= 1: one eigenvalue is 1) is the answer where no member beats it.

    ``mu`` (a friction coefficient in [0, 1e3]; None: the paper's bilateral contact):
    only members whose whole stance is contact-feasible (:func:`contact_feasible`) count;
    None where no member, the symmetric gait included, is feasible."""
    mu = check_mu(mu)

    def ok(g):
        return g is not None and (mu is None or contact_feasible(model, g, mu))

    sym, members = _march(model, apex, span, n)
    members = [m if ok(m) else None for m in members]
    found = [i for i, m in enumerate(members) if m is not None]
    base = _member(model, sym)
    base = base if ok(base) else None
    if not found:
        return base
    i = min(found, key=lambda j: members[j].rho)
    grid = _grid(sym.theta_td, span, n)
    lo = grid[i - 1] if i > 0 else sym.theta_td + 1e-6
    hi = grid[i + 1] if i + 1 < len(members) else grid[i]
    guess = dict(members[i].controls)

    def rho(th):
        g = family_gait(model, apex, th, guess)
        return g.rho if ok(g) else math.inf

    if hi > lo:
        with quiet():  # lost members (inf) leave Brent's parabola undefined: golden steps
            res = minimize_scalar(rho, bounds=(lo, hi), method="bounded",
                                  options={"xatol": 1e-7})
        best = family_gait(model, apex, float(res.x), guess)
        if ok(best) and best.rho < members[i].rho:
            members[i] = best
    return base if base is not None and base.rho <= members[i].rho else members[i]


def max_stable_theta(model, apex: Apex, span: float = SPAN, n: int = N_SCAN):
    """Largest theta_td of the stable interval (theta_sym, theta_max) of the family.

    Returns the member just inside the boundary max|lambda| = 1 (Fig 9; its
    ``bisector`` is Fig 10), or None if no member is stable.  If the family is lost
    (or the scan ends) while still stable, the last stable member is returned.
    """
    _, members = _march(model, apex, span, n)
    stable = [m is not None and m.rho < 1.0 for m in members]
    if not any(stable):
        return None
    first = stable.index(True)
    last = first
    while last + 1 < len(members) and stable[last + 1]:
        last += 1
    if last + 1 == len(members) or members[last + 1] is None:
        return members[last]  # the scan ends or the family is lost while still stable
    inside, outside = members[last], members[last + 1]
    guess = dict(inside.controls)

    def margin(th):
        g = family_gait(model, apex, th, guess)
        return (g.rho - 1.0) if g is not None else 1.0

    th = brentq(margin, inside.theta_td, outside.theta_td, xtol=1e-9)
    g = family_gait(model, apex, th, guess)
    return g if g is not None and g.rho <= 1.0 + 1e-6 else inside
