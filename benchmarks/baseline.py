"""The plain per-stride baseline of ``bench_models``, written the way a user would:
closed-form flat-ground flight and one ``scipy.integrate.solve_ivp`` stance with a
terminal liftoff event (eqs 5-6 for SLIP; with the eq 10 torque ramp and a secant on t_f
for TD-SLIP; eqs 11-12 with ``MDSLIP.stance_law`` on the state for MD-SLIP).
Dimensionless (paper Table 1).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from mdslip_core import MDSLIP, TDSLIP, Apex
from mdslip_core.models.hopper import STANCE_HORIZON

RTOL = 1e-10  #: the plain baseline's rtol (atol = rtol/100)


# --- (b) the plain solve_ivp baseline ---------------------------------------------------
def _touchdown(apex: Apex, theta):
    """Flat-ground descent (eq 28) and the polar touchdown state, or None."""
    s, c = math.sin(theta), math.cos(theta)
    if apex.z < c:
        return None
    zd = -math.sqrt(2.0 * (apex.z - c))
    return np.array([1.0, theta, -apex.ydot * s + zd * c, -apex.ydot * c - zd * s])


def _apex_from(x, apex: Apex):
    """Liftoff polar state -> next apex height and speed (toe at the origin height)."""
    r, th, rd, thd = x
    yd = -rd * math.sin(th) - r * math.cos(th) * thd
    zd = rd * math.cos(th) - r * math.sin(th) * thd
    if yd < 0.0 or zd <= 0.0:
        return None
    return r * math.cos(th) + 0.5 * zd * zd, yd


def tolerances(rtol: float) -> dict:
    """The plain baseline's settings at ``rtol``: atol = rtol/100, no step cap, the TD-SLIP
    secant to min(1e-12, rtol)."""
    return {"rtol": rtol, "atol": rtol * 1e-2, "max_step": math.inf,
            "tf_tol": min(1e-12, rtol)}


def _solve(rhs, event, x0, tol, t0=0.0, t1=STANCE_HORIZON):
    """solve_ivp on [t0, t1] to the liftoff event: (t, state) at liftoff, (None, None)
    if there is none, or (None, state at t1) if ``t1`` is before the horizon."""
    event.terminal, event.direction = True, -1
    sol = solve_ivp(rhs, (t0, t1), x0, method="DOP853", rtol=tol["rtol"],
                    atol=tol["atol"], max_step=tol["max_step"], events=event)
    if not sol.t_events[0].size:
        return None, (sol.y[:, -1] if t1 < STANCE_HORIZON and sol.success else None)
    return float(sol.t_events[0][0]), sol.y_events[0][0]


def slip_stance(k, c, x0, tol, tau0=0.0, t_f=math.inf):
    """Eqs 5-6 with the TD-SLIP torque ramp tau0 (1 - t/t_f), t <= t_f (eq 10).  With
    ``tol["split"]`` (the reference) the integration stops at the ramp's kink t_f and
    restarts there."""
    def rhs(t, x):
        r, th, rd, thd = x
        tau = tau0 * (1.0 - t / t_f) if t <= t_f else 0.0
        return [rd, thd, r * thd * thd + k * (1.0 - r) - math.cos(th) - c * rd,
                (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)]

    def liftoff(t, x):
        return k * (1.0 - x[0]) - c * x[2]

    if not (tol.get("split") and tau0 != 0.0 and t_f < STANCE_HORIZON):
        return _solve(rhs, liftoff, x0, tol)
    t_lo, x = _solve(rhs, liftoff, x0, tol, 0.0, t_f)
    if t_lo is not None or x is None:
        return t_lo, x
    return _solve(rhs, liftoff, x, tol, t_f)


def mdslip_stance(model: MDSLIP, x0, C0, C1, tol):
    """Eqs 11-12 with the stance law (eqs 13, 21) evaluated on the integrated state."""
    from mdslip_core.state import PolarState
    law = model.stance_law(PolarState(*x0), C0, C1)
    k, c = model.k, model.c

    def rhs(t, x):
        r, th, rd, thd = x
        dr_act, tau = law(t, x)
        return [rd, thd, r * thd * thd + k * (1.0 - r + dr_act) - math.cos(th) - c * rd,
                (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)]

    def liftoff(t, x):
        return k * (1.0 + law(t, x)[0] - x[0]) - c * x[2]

    return _solve(rhs, liftoff, x0, tol)


def tdslip_stance(model: TDSLIP, x0, alpha, tol):
    """Secant on t_f = T_lo(t_f) with a solve_ivp stance per evaluation."""
    k, c = model.k, model.c
    t_lo, x = slip_stance(k, c, x0, tol)
    if alpha == 0.0:
        return t_lo, x
    tau0 = alpha / x0[3]
    xa = t_lo if t_lo is not None else math.pi / model.omega
    t_a = slip_stance(k, c, x0, tol, tau0, xa)[0]
    ga = math.nan if t_a is None else t_a - xa
    xb = xa + ga if math.isfinite(ga) else 0.9 * xa
    for _ in range(60):
        t_lo, x = slip_stance(k, c, x0, tol, tau0, xb)
        if t_lo is None:
            return None, None
        gb = t_lo - xb
        if abs(gb) < tol["tf_tol"]:
            return t_lo, x
        xa, ga, xb = xb, gb, xb - gb * (xb - xa) / (gb - ga) if gb != ga else xb + gb
    return None, None


def baseline_stride(name: str, model, apex: Apex, ctrl: dict, rtol: float = RTOL, tol=None):
    """One stride (z, ydot) of the plain baseline at ``rtol`` (or the settings ``tol``),
    or None on failure."""
    td = _touchdown(apex, ctrl["theta_td"])
    if td is None:
        return None
    x0 = td
    tol = tol or tolerances(rtol)
    if name == "SLIP":
        t_lo, x = slip_stance(model.k, model.c, x0, tol)
    elif name == "TD-SLIP":
        t_lo, x = tdslip_stance(model, x0, ctrl["alpha"], tol)
    elif name == "MD-SLIP":
        t_lo, x = mdslip_stance(model, x0, ctrl["C0"], ctrl["C1"], tol)
    else:
        return None
    return None if x is None else _apex_from(x, apex)
