"""Ground reaction and friction demand of an MD-SLIP stance (beyond the paper).

The leg is massless, so the ground pushes the toe with the force the leg applies to the
body.  With the body at ``p = toe + r (-sin th, cos th)`` (conventions of
:mod:`mdslip_core`) that force ``G`` satisfies ``G . dp/dr = F`` (leg force, eq 33) and
``G . dp/dth = tau`` (hip torque, the generalised force on ``th`` in eq 12), so

    G = F u + (tau / r) v,   u = (-sin th, cos th),   v = (-cos th, -sin th)

    N = G_z =  F cos th - (tau / r) sin th      normal force (unilateral: N >= 0)
    T = G_y = -F sin th - (tau / r) cos th      tangential force (+ = forward)

in units of m g (flat ground; the map's contact check, :mod:`mdslip_core.models.contact`,
takes the local slope's normal and tangent).  The toe does not slip while ``|T| <= mu N``.
Liftoff is ``F = 0`` (eq 33), where MD-SLIP's hip torque is in general not zero: there
``N = -(tau / r) sin th`` and ``|T / N| = |cot th_lo|``, a finite but large demand for a
steep liftoff angle, and
``N < 0`` (the ground would have to pull the toe) when ``tau_lo sin th_lo > 0``.  For a
symmetric gait (C0 = C1 = 0) tau is odd about mid-stance, so ``tau_lo = tau_td = 0``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mdslip_core.models.contact import normal_tangent
from mdslip_core.models.mdslip import StanceLaw, control, touchdown_state
from mdslip_core.state import Apex
from mdslip_core.validate import quiet

N_SAMPLES = 2000  #: stance samples t_j = j t_lo / N_SAMPLES, j = 1..N_SAMPLES
LIMIT = 1e-10     #: liftoff ratio |T/N| taken at t_lo (1 - LIMIT): the limit from inside


def ground_reaction(law: StanceLaw, t):
    """(N, T): normal and tangential ground force [m g] at stance time(s) ``t`` on flat
    ground (``models.contact.normal_tangent``, the map's contact check)."""
    t = np.asarray(t, float)
    x = law.predict(t)
    f, tau = law.forces(t, x)
    return normal_tangent(f, tau, x[0], x[1])


@dataclass(frozen=True)
class FrictionDemand:
    """Friction a stance needs (forces in m g, times in sqrt(r0/g)).

    ``mu_liftoff``: |T/N| at liftoff, the limit t -> t_lo from inside (|cot th_lo| when
    ``tau_liftoff`` != 0; the ratio of the forces' slopes when it is 0), whatever the sign
    of N.  ``n_liftoff``: N there (< 0: the ground would have to pull the toe).
    ``n_min`` and ``tensile_fraction``: the smallest N over the stance and the share of
    the stance time with N < 0.  ``mu_max``: max |T|/N over the stance, ``t_mu_max`` its
    time (inf where N < 0: no friction coefficient holds a tensile contact).
    """

    mu_liftoff: float
    n_liftoff: float
    tau_liftoff: float
    n_min: float
    tensile_fraction: float
    mu_max: float
    t_mu_max: float
    t_liftoff: float

    @property
    def tensile(self) -> bool:
        return self.n_min < 0.0


def stance_friction(law: StanceLaw, n: int = N_SAMPLES) -> FrictionDemand | None:
    """:class:`FrictionDemand` of a stance law (None if the stance has no liftoff).

    Samples t_j = j t_lo / n for j = 1..n-1 and the liftoff limit t_lo (1 - LIMIT): at t_lo
    itself F = 0 holds only to rounding, so N there is noise when tau_lo = 0 too."""
    if law.failure or not math.isfinite(law.t_liftoff):
        return None
    t_lo = law.t_liftoff
    t = t_lo * np.append(np.arange(1, n) / n, 1.0 - LIMIT)
    with quiet():
        nf, tf = ground_reaction(law, t)
        mu = np.where(nf > 0.0, np.abs(tf) / np.where(nf > 0.0, nf, 1.0), np.inf)
        _, tau = control(t_lo, law.predict(t_lo), law.coef, law.k, law.c, law.C0, law.C1)
    j = int(np.argmax(mu))
    return FrictionDemand(float(abs(tf[-1] / nf[-1])), float(nf[-1]), float(tau),
                          float(nf.min()), float(np.mean(nf < 0.0)), float(mu[j]),
                          float(t[j]), float(t_lo))


def gait_friction(model, apex: Apex, theta_td: float, C0: float = 0.0,
                  C1: float = 0.0) -> FrictionDemand | None:
    """Friction demand of the MD-SLIP stance reached from ``apex`` on flat ground with
    touchdown angle ``theta_td`` [rad] and controls C0, C1 (None if there is no touchdown
    or no liftoff)."""
    td = touchdown_state(apex, theta_td)
    if td is None:
        return None
    return stance_friction(model.stance_law(td, C0=C0, C1=C1))


def required_friction(model, target: Apex, mu_max: float = 10.0, tol: float = 1e-3,
                      **planner) -> float | None:
    """Smallest friction coefficient at which :class:`DeadbeatPlanner` ``(model, target,
    mu=...)`` finds an exact plan from ``target`` back to itself (the target's periodic
    gait, contact-feasible), by bisection to ``tol`` over [0, ``mu_max``]; None when even
    ``mu_max`` has none (the gait needs a pulling ground, or there is no periodic gait).
    ``planner``: further DeadbeatPlanner options (``mode``, ``terrain``, ``spare``)."""
    from mdslip_core.analysis.deadbeat import DeadbeatPlanner

    def feasible(mu: float) -> bool:
        return DeadbeatPlanner(model, target, mu=mu, **planner).plan(target).ok

    if not feasible(mu_max):
        return None
    lo, hi = 0.0, mu_max
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi
