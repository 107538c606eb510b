"""MD-SLIP with the hip torque switched off whenever it would do negative work (Sect. 3.4).

Sect. 3.4 says negative work is avoided "by turning off the torque control".  Here that is
an option of the same stance law (:class:`mdslip_core.models.mdslip.StanceLaw`, eqs 13
and 21 on the measured state): the hip applies

    tau = tau_law(t, x)   if tau_law(t, x) * theta' >= 0,   else 0,

and the leg actuator keeps eq 13.  Eq 13 is state feedback, so the radial motion is still
the closed-form r(t) of eq 19 (r'' + k r = k (1 - A0 + C0 t) whatever theta does), but the
angle leaves eq 20's invariant theta' - B0 cos(theta + C1) = B1 while the torque is off,
so theta has no closed form: the stance is integrated numerically (DOP853, the law
evaluated on the state, terminal event at the leg force's zero, eq 33).  The work terms
are integrated alongside: leg actuator power F_spring d(dr_act)/dt, hip power tau theta'
(>= 0 by construction), damping c r'^2.

The compiled engine does not run this model: its strides go through ``apex_map`` (the
analysis functions fall back to it automatically), about 5 ms per stride.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from mdslip_core.models.hopper import StanceOutcome
from mdslip_core.models.mdslip import MDSLIP
from mdslip_core.state import Failure, PolarState

RTOL, ATOL = 1e-11, 1e-13  #: stance integration tolerances
T_MIN = 1e-9               #: a leg-force zero before this time counts as NO_FLIGHT


class MDSLIPTorqueOff(MDSLIP):
    """MD-SLIP whose hip never does negative work (controls C0, C1 as MD-SLIP)."""

    name = "MD-SLIP (torque off)"

    def stance(self, td: PolarState, C0: float = 0.0, C1: float = 0.0) -> StanceOutcome:
        try:
            law = self.stance_law(td, C0, C1)
        except ValueError:
            return StanceOutcome(Failure.INVALID_CONTROL)
        try:
            sol = _integrate(law, self.k, self.c, self.stance_horizon)
        except ValueError:  # the state left the law's valid range mid-stance (StanceLaw)
            return StanceOutcome(Failure.NO_LIFTOFF)
        return _outcome(sol, law, self.k, self.c)


def _rates(t, x, law, k, c):
    """(state derivative, F_spring, d(dr_act)/dt, tau) for x = (r, th, r', th', works...)."""
    r, th, rd, thd = (float(v) for v in x[:4])
    dr_act, tau = law(float(t), (r, th, rd, thd))
    if tau * thd < 0.0:
        tau = 0.0
    spring = k * (1.0 + dr_act - r)
    rdd = r * thd * thd + spring - math.cos(th) - c * rd
    thdd = (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)
    dr_dot = (-math.sin(th) * thd - rd * thd * thd - 2.0 * r * thd * thdd + c * rdd) / k + law.C0
    return (rd, thd, rdd, thdd), spring, dr_dot, tau


def _integrate(law, k, c, horizon):
    """Stance from touchdown with the clipped law; extra states: leg work, hip work,
    damping loss, positive leg work."""
    def rhs(t, x):
        (rd, thd, rdd, thdd), spring, dr_dot, tau = _rates(t, x, law, k, c)
        p_leg = spring * dr_dot
        return [rd, thd, rdd, thdd, p_leg, tau * thd, c * rd * rd, max(p_leg, 0.0)]

    def force(t, x):
        dr_act, _ = law(float(t), tuple(float(v) for v in x[:4]))
        return k * (1.0 + dr_act - x[0]) - c * x[2]

    def fallen(t, x):  # body at the toe's height or leg horizontal
        return min(x[0], math.pi / 2 - abs(x[1]))

    force.terminal, force.direction = True, -1
    fallen.terminal = True
    td = law.touchdown
    x0 = [td.r, td.theta, td.rdot, td.thetadot, 0.0, 0.0, 0.0, 0.0]
    return solve_ivp(rhs, (0.0, horizon), x0, method="DOP853", rtol=RTOL, atol=ATOL,
                     events=(force, fallen), dense_output=True)


def _outcome(sol, law, k, c) -> StanceOutcome:
    def sample(t):
        return tuple(sol.sol(np.asarray(t, float))[:4])

    if sol.status != 1 or not np.all(np.isfinite(sol.y[:, -1])):
        return StanceOutcome(Failure.NO_LIFTOFF, sample=sample)
    if sol.t_events[1].size:
        r = sol.y_events[1][0][0]
        return StanceOutcome(Failure.BODY_HIT_GROUND if r <= 0 else Failure.LEG_HORIZONTAL,
                             sample=sample)
    t_lo = float(sol.t_events[0][0])
    if t_lo < T_MIN:
        return StanceOutcome(Failure.NO_FLIGHT, sample=sample)
    x = sol.y_events[0][0]
    preload = (c * law.touchdown.rdot) ** 2 / (2 * k)
    work = {"leg": preload + float(x[4]), "hip": float(x[5]), "damping": float(x[6]),
            "unload": (c * float(x[2])) ** 2 / (2 * k),
            "positive": preload + float(x[7]) + float(x[5])}
    return StanceOutcome(Failure.NONE, t_lo, PolarState(*(float(v) for v in x[:4])), work,
                         sample)
