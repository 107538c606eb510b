"""MD-SLIP: dissipative SLIP with a series leg actuator and a hip motor (Sect. 3).

Stance dynamics (eqs 11-12, conventions in :mod:`mdslip_core`):

    r''  = r th'^2 + k (1 - r + dr_act) - cos th - c r'
    th'' = (sin th - 2 r' th') / r + tau / r^2

Partial feedback linearisation, derived here (the paper's eq 21 drops a factor r'):

* radial, eq 13:  dr_act = (cos th - r th'^2 + c r')/k - A0 + C0 t
  gives r'' + k r = k (1 - A0 + C0 t), so with r(0) = 1, r'(0) = r'_td
  r(t) = 1 - A0 + A0 cos wt + A1 sin wt + C0 t,  w = sqrt(k)            (eq 19)
  A0 = (cos th_td - th'_td^2)/k  (leg force zero at touchdown, eq 14),
  A1 = (r'_td - C0)/w                                                  (eq 18)
* angular, eq 20: th' = B0 cos(th + C1) + B1 is enforced by
  tau = 2 r r' th' - r sin th - B0 r^2 sin(th + C1) th'               (eq 21, corrected)
  B0 = (2 r'_td th'_td - sin th_td) / (sin(th_td + C1) th'_td)  (tau(0) = 0, eq 22)
  B1 = th'_td - B0 cos(th_td + C1)                                     (eq 23)
  and th(t) is the closed-form flow in :mod:`mdslip_core.models.riccati` (eqs 24/27).
* leg force  F = k(1 + dr_act - r) - c r' = cos th - r th'^2 - k(A0 cos wt + A1 sin wt);
  liftoff is its first zero for t > 0 (eq 33); F(0) = 0 by construction.

The functions :func:`coefficients`, :func:`state` and :func:`leg_force` are
vectorised over numpy arrays.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from mdslip_core.limits import C0_RANGE, C1_RANGE  # MD-SLIP controls
from mdslip_core.models.hopper import (
    C_RANGE,
    K_RANGE,
    STANCE_HORIZON,
    HopperModel,
    StanceOutcome,
    check_law_time,
    check_state,
    check_touchdown,
)
from mdslip_core.models.riccati import phi_of_t
from mdslip_core.state import Apex, Failure, PolarState
from mdslip_core.validate import check_finite, quiet

_GL_X, _GL_W = np.polynomial.legendre.leggauss(96)


def coefficients(rdot_td, theta_td, thetadot_td, k, C0=0.0, C1=0.0):
    """(A0, A1, B0, B1) of eqs 14, 18, 22, 23 (arrays broadcast)."""
    w = np.sqrt(k)
    a0 = (np.cos(theta_td) - thetadot_td**2) / k
    a1 = (rdot_td - C0) / w
    with np.errstate(divide="ignore", invalid="ignore"):
        b0 = (2.0 * rdot_td * thetadot_td - np.sin(theta_td)) / (
            np.sin(theta_td + C1) * thetadot_td)
    b1 = thetadot_td - b0 * np.cos(theta_td + C1)
    return a0, a1, b0, b1


def state(t, theta_td, coef, k, C0=0.0, C1=0.0):
    """Closed-form (r, theta, rdot, thetadot) at stance time ``t`` (eqs 19, 17, 24, 20)."""
    a0, a1, b0, b1 = coef
    w = np.sqrt(k)
    cw, sw = np.cos(w * t), np.sin(w * t)
    r = 1.0 - a0 + a0 * cw + a1 * sw + C0 * t
    rdot = w * (a1 * cw - a0 * sw) + C0
    phi = phi_of_t(t, theta_td + C1, b0, b1)
    return r, phi - C1, rdot, b0 * np.cos(phi) + b1


def leg_force(t, theta_td, coef, k, C0=0.0, C1=0.0):
    """Leg force F(t) along the leg under the stance law (zero at liftoff, eq 33)."""
    a0, a1, _, _ = coef
    r, th, _, thd = state(t, theta_td, coef, k, C0, C1)
    w = np.sqrt(k)
    return np.cos(th) - r * thd**2 - k * (a0 * np.cos(w * t) + a1 * np.sin(w * t))


def control(t, x, coef, k, c, C0=0.0, C1=0.0):
    """Stance law (dr_act, tau) of eqs 13 and 21 (corrected) on leg state x (arrays broadcast)."""
    r, th, rd, thd = x
    a0, _, b0, _ = coef
    dr_act = (np.cos(th) - r * thd**2 + c * rd) / k - a0 + C0 * t
    tau = 2.0 * r * rd * thd - r * np.sin(th) - b0 * r**2 * np.sin(th + C1) * thd
    return dr_act, tau


def stance_power(t, theta_td, coef, k, c, C0=0.0, C1=0.0):
    """(leg actuator power F_k d(dr_act)/dt, hip power tau th', damping loss c r'^2) at ``t``."""
    a0, a1, b0, _ = coef
    r, th, rd, thd = state(t, theta_td, coef, k, C0, C1)
    thdd = -b0 * np.sin(th + C1) * thd
    wt = np.sqrt(k) * t
    rdd = -k * (a0 * np.cos(wt) + a1 * np.sin(wt))
    dr_act_dot = (-np.sin(th) * thd - rd * thd**2 - 2 * r * thd * thdd + c * rdd) / k + C0
    dr_act, tau = control(t, (r, th, rd, thd), coef, k, c, C0, C1)
    spring = k * (1.0 + dr_act - r)
    return spring * dr_act_dot, tau * thd, c * rd**2


class StanceLaw:
    """The MD-SLIP stance controller built at touchdown; the single source of truth.

    ``law(t, (r, theta, rdot, thetadot)) -> (dr_act, tau)`` is feedback on the
    measured state (eqs 13, 21); ``law.predict(t)`` the closed-form state;
    ``law.t_liftoff`` the predicted liftoff time (nan if none within the horizon).

    Valid inputs (ValueError naming the field outside): k in [1e-3, 1e5], c in [0, 1e3],
    ``touchdown`` r in [1e-6, 10], theta in (-pi/2, pi/2), rates in [-1e3, 1e3], C0 in
    [-10, 10], C1 in [-1.5, 1.5]; the law must be defined (thetadot_td != 0,
    sin(theta_td + C1) != 0, finite coefficients).
    """

    def __init__(self, k: float, c: float, touchdown: PolarState, C0: float = 0.0,
                 C1: float = 0.0, horizon: float = STANCE_HORIZON):
        k, c = check_finite("k", k, *K_RANGE), check_finite("c", c, *C_RANGE)
        touchdown = check_touchdown(touchdown)
        C0, C1 = check_finite("C0", C0, *C0_RANGE), check_finite("C1", C1, *C1_RANGE)
        horizon = check_finite("horizon", horizon, 0.0, 1e4, lo_open=True)
        if touchdown.thetadot == 0.0 or math.sin(touchdown.theta + C1) == 0.0:
            raise ValueError("MD-SLIP stance law undefined: need thetadot_td != 0 and "
                             "sin(theta_td + C1) != 0 (eq 22)")
        self.k, self.c, self.C0, self.C1 = k, c, C0, C1
        self.touchdown = touchdown
        with quiet():
            self.coef = coefficients(touchdown.rdot, touchdown.theta, touchdown.thetadot,
                                     k, C0, C1)
            self.A0, self.A1, self.B0, self.B1 = (float(x) for x in self.coef)
            if not all(math.isfinite(x) for x in (self.A0, self.A1, self.B0, self.B1)):
                raise ValueError("MD-SLIP stance law undefined: non-finite coefficients "
                                 "(sin(theta_td + C1) or thetadot_td too close to 0, eq 22)")
            self.failure, self.t_liftoff = _find_liftoff(self, horizon)

    def __call__(self, t, x):
        """(dr_act, tau) for measured leg state x = (r, theta, rdot, thetadot) at time t:
        t in [0, 1e6], r in [1e-6, 10], |theta| <= pi, rates in [-1e3, 1e3] (ValueError
        outside); the commands are finite.

        Floats in range take a ``math`` path (the ROS controller's per-sample path, no numpy
        for four numbers, same bits); anything else is validated and broadcast through
        :func:`control`."""
        if type(t) is float and type(x) is tuple and len(x) == 4:
            r, th, rd, thd = x
            if (type(r) is float and type(th) is float and type(rd) is float
                    and type(thd) is float and 0.0 <= t <= 1e6 and 0.0 < r <= 10.0
                    and -math.pi <= th <= math.pi and -1e3 <= rd <= 1e3
                    and -1e3 <= thd <= 1e3):
                dr_act = (math.cos(th) - r * thd**2 + self.c * rd) / self.k - self.A0 + \
                    self.C0 * t
                tau = 2.0 * r * rd * thd - r * math.sin(th) - self.B0 * r**2 * math.sin(
                    th + self.C1) * thd
                return dr_act, tau
        t = check_law_time(t)
        x = check_state(x)
        with quiet():
            out = control(t, x, self.coef, self.k, self.c, self.C0, self.C1)
        return out

    def predict(self, t):
        """Closed-form (r, theta, rdot, thetadot) at stance time(s) ``t`` in [0, 1e6]."""
        t = check_law_time(t)
        with quiet():
            return state(np.asarray(t, float), self.touchdown.theta, self.coef, self.k,
                         self.C0, self.C1)

    def forces(self, t, x=None):
        """(F, tau): leg force (eq 33) and hip torque (eq 21) at stance time(s) ``t``
        on the predicted state (or on ``x``), as arrays."""
        t = np.asarray(t, float)
        x = self.predict(t) if x is None else x
        return self.leg_force(t), control(t, x, self.coef, self.k, self.c, self.C0,
                                          self.C1)[1]

    def leg_force(self, t):
        return leg_force(np.asarray(t, float), self.touchdown.theta, self.coef, self.k,
                         self.C0, self.C1)

    def power(self, t):
        """Actuator powers (leg, hip) and damping loss rate at stance time(s) ``t``."""
        return stance_power(np.asarray(t, float), self.touchdown.theta, self.coef, self.k,
                            self.c, self.C0, self.C1)

    def work(self) -> dict:
        """Stance work terms (see :class:`mdslip_core.state.StrideResult`)."""
        t_lo = self.t_liftoff
        t = 0.5 * t_lo * (_GL_X + 1.0)
        w = 0.5 * t_lo * _GL_W
        p_leg, p_hip, p_damp = self.power(t)
        lo = self.predict(t_lo)
        preload = (self.c * self.touchdown.rdot) ** 2 / (2 * self.k)
        release = (self.c * float(lo[2])) ** 2 / (2 * self.k)
        return {"leg": preload + float(w @ p_leg), "hip": float(w @ p_hip),
                "damping": float(w @ p_damp), "unload": release,
                "positive": preload + float(w @ (np.maximum(p_leg, 0) + np.maximum(p_hip, 0)))}


def _find_liftoff(law: StanceLaw, horizon: float):
    """First zero of the leg force after it turns compressive; checks the leg on the way."""
    h = math.pi / (32.0 * math.sqrt(law.k))
    t0 = 0.0
    first = True
    while t0 < horizon:
        t = t0 + h * np.arange(1, 33)
        f = law.leg_force(t)
        r, th, _, _ = law.predict(t)
        if first and f[0] <= 0.0:
            return Failure.NO_FLIGHT, float("nan")
        neg = np.flatnonzero(f <= 0.0)
        m = neg[0] + 1 if neg.size else t.size  # samples up to the first non-compressive one
        if np.any(r[:m] <= 0.0):
            return Failure.BODY_HIT_GROUND, float("nan")
        if np.any(np.abs(th[:m]) >= math.pi / 2):
            return Failure.LEG_HORIZONTAL, float("nan")
        if neg.size:
            lo = t[neg[0] - 1] if neg[0] > 0 else t0
            t_lo = brentq(lambda s: float(law.leg_force(s)), lo, t[neg[0]],
                          xtol=1e-15, rtol=1e-15, maxiter=200)
            return (Failure.NONE, t_lo) if t_lo <= horizon else (Failure.NO_LIFTOFF, float("nan"))
        first = False
        t0 = float(t[-1])
    return Failure.NO_LIFTOFF, float("nan")


class MDSLIP(HopperModel):
    """Multi-actuated dissipative SLIP with closed-form stance; controls C0, C1."""

    name = "MD-SLIP"
    controls = ("C0", "C1")
    kernel = "MDSLIP"  #: engine.hopper model code (this class only: models.bridge)
    control_bounds = {"C0": C0_RANGE, "C1": C1_RANGE}

    def stance_law(self, touchdown: PolarState, C0: float = 0.0, C1: float = 0.0,
                   **controls) -> StanceLaw:
        """Build the stance law (eqs 13, 21) from the measured touchdown state
        (valid ranges: :class:`StanceLaw`; ValueError outside or for unknown controls)."""
        self._controls(controls)
        return StanceLaw(self.k, self.c, touchdown, C0, C1, self.stance_horizon)

    def stance(self, td: PolarState, C0: float = 0.0, C1: float = 0.0) -> StanceOutcome:
        try:
            law = self.stance_law(td, C0, C1)
        except ValueError:
            return StanceOutcome(Failure.INVALID_CONTROL)
        if law.failure:
            return StanceOutcome(law.failure, sample=law.predict)
        lo = PolarState(*(float(x) for x in law.predict(law.t_liftoff)))
        return StanceOutcome(Failure.NONE, law.t_liftoff, lo, law.work(), law.predict,
                             law.forces)

    # symmetric gaits (Sect. 3.4, eqs 34-36) -------------------------------------
    def bottom_time(self, td: PolarState) -> float:
        """t_b of eq 34 (C0 = 0): time of maximum compression."""
        a0, a1, _, _ = coefficients(td.rdot, td.theta, td.thetadot, self.k)
        return (math.pi - math.acos(a0 / math.hypot(a0, a1))) / self.omega

    def symmetric_theta_td(self, apex: Apex, n_scan: int = 400) -> float:
        """Touchdown angle with t_b = t_theta0 (eqs 34-36): the symmetric fixed point.

        Solves theta(t_b) = 0 for theta_td in (0, acos(min(z_a, 1))) on flat ground;
        returns the smallest root, or nan if there is none.

        The scan (``n_scan`` grid points from ``max(1e-4, acos z + 1e-9)`` to pi/2 - 1e-4,
        the first sign change refined by brentq, xtol = rtol = 1e-15) runs compiled
        (``engine.closed_form.symmetric_theta_td``); ``test_symmetric_gait.py`` checks
        that the apex map returns the apex at the angle found.
        """
        n_scan = int(n_scan)
        if n_scan < 2:
            raise ValueError(f"n_scan must be an integer >= 2, got {n_scan!r}")
        from mdslip_core.engine.closed_form import symmetric_theta_td

        return float(symmetric_theta_td(float(apex.z), float(apex.ydot), float(self.k), n_scan))


def touchdown_state(apex: Apex, theta_td: float) -> PolarState | None:
    """Polar touchdown state on flat ground (None if the apex is below cos theta_td)."""
    s, c = math.sin(theta_td), math.cos(theta_td)
    if apex.z < c:
        return None
    zd = -math.sqrt(2.0 * (apex.z - c))
    return PolarState(1.0, theta_td, -apex.ydot * s + zd * c, -apex.ydot * c - zd * s)
