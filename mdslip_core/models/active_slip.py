"""Active SLIP of Piovan & Byl (2012), eqs 8-9, dimensionless and with leg damping c.

One series actuator enforces the angular law th' = A cos th + c1 (eq 9).  With no
hip torque, eq 6 then fixes the leg rate:  th'' = -A sin th th' = (sin th - 2 r' th')/r,
i.e.  dr/dth = sin th (1 + A r th') / (2 th'^2),  linear in r.  Integrating with
w = th' = A cos th + c1 (w < 0 in forward hopping, v = -w):

    r(th) sqrt(v) = sqrt(v_td) - (1/A) (v^{-1/2} - v_td^{-1/2})

so r depends on th only through cos th and the stance is symmetric: liftoff at
th = -th_td with r = 1, r' = -r'_td.  A, c1 follow from touchdown (r = 1):
A = 2 r'_td / sin th_td - 1/th'_td, c1 = th'_td - A cos th_td.
The actuator (eq 8 plus damping) is dr_act = (r''_d - r th'^2 + cos th + c r')/k + r - 1;
the stance fails if the leg force F = r'' - r th'^2 + cos th turns tensile.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from mdslip_core.models.hopper import HopperModel, StanceOutcome
from mdslip_core.models.riccati import phi_of_t
from mdslip_core.state import Failure, PolarState


class ActiveSLIP(HopperModel):
    """Piovan-Byl active SLIP: symmetric stance enforced for every touchdown state."""

    name = "active SLIP"
    controls = ()

    def stance(self, td: PolarState) -> StanceOutcome:
        th0, w0, rd0 = td.theta, td.thetadot, td.rdot
        if w0 >= 0.0 or math.sin(th0) <= 0.0:
            return StanceOutcome(Failure.INVALID_CONTROL)
        A = 2.0 * rd0 / math.sin(th0) - 1.0 / w0
        c1 = w0 - A * math.cos(th0)
        if not (math.isfinite(A) and math.isfinite(c1)):  # theta_td ~ 0: no such law
            return StanceOutcome(Failure.INVALID_CONTROL)
        v_at = lambda th: -(A * np.cos(th) + c1)  # noqa: E731
        if np.any(v_at(np.linspace(-th0, th0, 65)) <= 0.0):
            return StanceOutcome(Failure.FORWARD_REVERSAL)

        def r_of(th):
            v = v_at(th)
            return (math.sqrt(-w0) - (1.0 / A) * (v**-0.5 - (-w0) ** -0.5)) / np.sqrt(v)

        def sample(t):
            th = phi_of_t(np.asarray(t, float), th0, A, c1)
            w = A * np.cos(th) + c1
            r = r_of(th)
            rd = np.sin(th) * (1.0 + A * r * w) / (2.0 * w)
            return r, th, rd, w

        # stance time: th(t_s) = -th0 by symmetry; solve on the closed-form flow
        t_hi = 1e-3
        while not float(sample(t_hi)[1]) <= -th0:  # NaN: the flow left its domain
            t_hi *= 1.5
            if t_hi > 50:
                return StanceOutcome(Failure.NO_LIFTOFF, sample=sample)
        t_lo = brentq(lambda t: float(sample(t)[1]) + th0, 0.0, t_hi, xtol=1e-15, rtol=1e-15)
        t = np.linspace(0.0, t_lo, 4097)
        r, th, rd, w = sample(t)
        if np.any(r <= 0.0):
            return StanceOutcome(Failure.BODY_HIT_GROUND, sample=sample)
        force = np.gradient(rd, t, edge_order=2) - r * w**2 + np.cos(th)  # r'' - r th'^2 + cos
        if np.any(force < 0.0):
            return StanceOutcome(Failure.NO_FLIGHT, sample=sample)
        lo = PolarState(1.0, -th0, -rd0, w0)
        return StanceOutcome(Failure.NONE, t_lo, lo, self._work(t, r, rd, force), sample)

    def _work(self, t, r, rd, force) -> dict:
        """Stance energy terms from dense samples (second-order accurate)."""
        spring = force + self.c * rd
        dr_act = spring / self.k + r - 1.0
        p_leg = spring * np.gradient(dr_act, t, edge_order=2)
        preload = float(spring[0]) ** 2 / (2 * self.k)
        return {"leg": preload + float(np.trapezoid(p_leg, t)), "hip": 0.0,
                "damping": float(np.trapezoid(self.c * rd**2, t)),
                "unload": float(spring[-1]) ** 2 / (2 * self.k),
                "positive": preload + float(np.trapezoid(np.maximum(p_leg, 0.0), t))}
