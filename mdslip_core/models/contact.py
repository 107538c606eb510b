"""Unilateral Coulomb contact of the massless-leg stance (beyond the paper, issue 19).

The Python reference of the contact check (the engine's is :mod:`mdslip_core.engine.contact`).

**Ground force.**  The leg is massless, so the ground pushes the toe with the force the
leg applies to the body.  With the body at ``p = toe + r u``, ``u = (-sin th, cos th)``
(conventions of :mod:`mdslip_core`), virtual work ``G . dp = F dr + tau dth`` gives

    G = F u + (tau / r) v,   v = (-cos th, -sin th)                    [m g]

with ``F`` the leg force along the leg (spring + damper, eq 33) and ``tau`` the hip
torque (the generalised force on th, eq 12).  **Frame:** N and T are taken along the
local ground normal and tangent at the toe, ``n = (-s, 1) / q``, ``t = (1, s) / q``,
``q = sqrt(1 + s^2)``, ``s = dh/dy`` the terrain slope at the toe (central difference
over +-:data:`SLOPE_STEP`; the toe does not move in stance, so one slope per stance):

    N = (G_z - s G_y) / q,   T = (G_y + s G_z) / q     (flat ground: N = G_z, T = G_y)

T > 0 pushes the toe forward (+y along the slope).  On flat ground these are the forces
of :func:`mdslip_core.analysis.contact.ground_reaction`.

**Conditions.**  The contact holds (the toe sticks) while ``|T| <= mu N``; this implies
``N >= 0`` (the ground only pushes).  **Early liftoff:** at the first instant N reaches 0
the toe would leave the ground, the massless leg extending at once and the spring's
stored energy ``k (1 + dr_act - r)^2 / 2`` lost (the ``unload`` term, which at the
regular liftoff F = 0 is ``(c r')^2 / (2k)``).  But with a finite ``mu`` that instant
cannot be reached without slipping first: if ``N(t*) = 0`` and ``T(t*) != 0`` then
``|T| / N -> inf > mu`` as ``t -> t*`` from inside, so the cone is left before N reaches 0;
and ``N = T = 0`` means ``G = 0``, i.e. ``F = tau = 0``: the regular liftoff (eq 33, with
``tau_lo = 0``).  So for finite mu the whole stance is feasible iff ``|T| <= mu N`` on
(0, t_lo), else the stride fails with ``Failure.TOE_SLIP`` (which covers pulling ground,
N < 0: its cone was left before N crossed 0), and a feasible stance never lifts off early.

**Check.**  At :data:`CONTACT_SAMPLES` times ``t_lo f_j``, ``f_j = j / (CONTACT_SAMPLES -
1)`` with the ends replaced by ``EDGE`` and ``1 - EDGE`` (G vanishes at touchdown and at
a torque-free liftoff: the ratio's limits from inside).  Failure order in a stride: the
stance's own (leg horizontal, collapse, no liftoff), then TOE_SLIP, then body clearance,
then the liftoff checks.
"""
from __future__ import annotations

import math

import numpy as np

from mdslip_core.limits import MU_RANGE  # friction coefficient mu accepted
from mdslip_core.validate import check_finite

CONTACT_SAMPLES = 65   #: stance samples of the cone check
EDGE = 1e-7            #: first / last sample at t_lo EDGE, t_lo (1 - EDGE)
SLOPE_STEP = 1e-6      #: half-width [r0] of the slope's central difference


def check_mu(mu):
    """None (bilateral, frictionless: the paper) or a float in :data:`MU_RANGE`;
    ValueError naming ``mu`` and the range (negative, NaN, inf refused)."""
    if mu is None:
        return None
    return check_finite("mu (friction coefficient)", mu, *MU_RANGE)


def contact_fractions() -> np.ndarray:
    """The sample fractions f_j of the stance (module doc)."""
    f = np.arange(CONTACT_SAMPLES) / (CONTACT_SAMPLES - 1)
    f[0], f[-1] = EDGE, 1.0 - EDGE
    return f


def ground_slope(terrain, y_toe: float) -> float:
    """dh/dy at the toe: central difference over +-SLOPE_STEP (0 on flat ground)."""
    h = terrain.height(np.array([y_toe + SLOPE_STEP, y_toe - SLOPE_STEP]))
    return float((h[0] - h[1]) / (2.0 * SLOPE_STEP))


def normal_tangent(f, tau, r, th, slope=0.0):
    """(N, T) [m g] from the leg force ``f``, hip torque ``tau`` and leg state (module doc)."""
    s, c = np.sin(th), np.cos(th)
    gy = -f * s - tau / r * c
    gz = f * c - tau / r * s
    q = math.sqrt(1.0 + slope * slope)
    return (gz - slope * gy) / q, (gy + slope * gz) / q


def slips(forces, sample, t_lo: float, slope: float, mu: float) -> bool:
    """True if the stance needs ``|T| > mu N`` at a sample: ``sample(t) -> (r, th, rd,
    thd)`` and ``forces(t, x) -> (F, tau)`` on arrays of stance times."""
    t = t_lo * contact_fractions()
    x = sample(t)
    f, tau = forces(t, x)
    n, tt = normal_tangent(np.asarray(f, float), np.asarray(tau, float), x[0], x[1], slope)
    return bool(np.any(np.abs(tt) > mu * n))
