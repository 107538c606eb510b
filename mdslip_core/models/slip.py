"""SLIP (conservative, c = 0, or dissipative, eqs 5-6) and TD-SLIP (eq 10), integrated.

Stance ODE (dimensionless, conventions in :mod:`mdslip_core`), hip torque tau(t):

    r''  = r th'^2 + k (1 - r) - g cos th - c r'
    th'' = (g sin th - 2 r' th') / r + tau / r^2

with g = 1 (``gravity`` exists only so tests can compare with gravity-free
literature results).  The toe lifts when the leg force F = k(1 - r) - c r'
returns to zero.  TD-SLIP: tau = tau0 (1 - t/t_f) for t <= t_f, tau0 = alpha /
th'_td, with t_f the liftoff time itself, solved as the fixed point t_f = T_lo(t_f).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from mdslip_core.limits import ALPHA_RANGE
from mdslip_core.models.hopper import (
    STANCE_HORIZON,
    TAU0_MAX,
    HopperModel,
    StanceOutcome,
    check_law_time,
    check_state,
    check_touchdown,
)
from mdslip_core.state import Failure, PolarState
from mdslip_core.validate import quiet

RTOL, ATOL = 1e-12, 1e-13


def integrate_stance(k, c, td: PolarState, torque=None, gravity=1.0,
                     horizon=STANCE_HORIZON, rtol=RTOL, atol=ATOL) -> StanceOutcome:
    """Integrate one stance from ``td`` with hip torque ``torque(t)`` (None = passive)."""

    def rhs(t, x):
        r, th, rd, thd = x[0], x[1], x[2], x[3]
        tau = torque(t) if torque is not None else 0.0
        p = tau * thd
        return [rd, thd, r * thd * thd + k * (1.0 - r) - gravity * math.cos(th) - c * rd,
                (gravity * math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r),
                p, c * rd * rd, max(p, 0.0)]

    def liftoff(t, x):
        return k * (1.0 - x[0]) - c * x[2]

    def horizontal(t, x):
        return math.cos(x[1])

    def collapse(t, x):
        return x[0]

    for ev in (liftoff, horizontal, collapse):
        ev.terminal, ev.direction = True, -1
    if td.rdot >= 0.0:  # the leg would not compress: no stance
        return StanceOutcome(Failure.NO_FLIGHT)
    sol = solve_ivp(rhs, (0.0, horizon), [td.r, td.theta, td.rdot, td.thetadot, 0, 0, 0],
                    method="DOP853", rtol=rtol, atol=atol, events=(liftoff, horizontal, collapse),
                    dense_output=True)

    if sol.status == -1 or sol.sol is None:  # the integrator gave up: no trajectory
        return StanceOutcome(Failure.NO_LIFTOFF)

    def sample(t):
        x = sol.sol(np.asarray(t, float))
        return x[0], x[1], x[2], x[3]

    if sol.t_events[2].size:
        return StanceOutcome(Failure.BODY_HIT_GROUND, sample=sample)
    if sol.t_events[1].size:
        return StanceOutcome(Failure.LEG_HORIZONTAL, sample=sample)
    if not sol.t_events[0].size:
        return StanceOutcome(Failure.NO_LIFTOFF, sample=sample)
    def forces(t, x):  # leg force (eq 33) and hip torque on arrays of stance times
        t = np.asarray(t, float)
        tau = np.array([torque(v) for v in t.ravel()]).reshape(t.shape) \
            if torque is not None else np.zeros_like(t)
        return k * (1.0 - x[0]) - c * x[2], tau

    t_lo = float(sol.t_events[0][0])
    x = sol.y_events[0][0]
    work = {"leg": 0.0, "hip": float(x[4]), "damping": float(x[5]),
            "unload": (c * float(x[2])) ** 2 / (2.0 * k), "positive": float(x[6])}
    return StanceOutcome(Failure.NONE, t_lo, PolarState(*map(float, x[:4])), work, sample,
                         forces)


class SLIP(HopperModel):
    """Passive SLIP; conservative when ``c = 0``, dissipative otherwise (eqs 5-6)."""

    name = "SLIP"
    controls = ()
    kernel = "ODE"  #: engine.hopper model code (this class only: models.bridge)

    def stance(self, td: PolarState) -> StanceOutcome:
        return integrate_stance(self.k, self.c, td, horizon=self.stance_horizon)

    def stance_law(self, touchdown: PolarState, **controls) -> "TorqueProfileLaw":
        """Passive stance: zero commands, integrated prediction.

        ``touchdown``: r in [1e-6, 10], theta in (-pi/2, pi/2), rdot and thetadot in
        [-1e3, 1e3] (ValueError naming the field outside); a stance that cannot
        complete gives ``law.failure`` != 0."""
        self._controls(controls)
        touchdown = check_touchdown(touchdown)
        with quiet():
            return TorqueProfileLaw(self.k, self.c, touchdown, 0.0, None, self.stance_horizon)


class TDSLIP(HopperModel):
    """Torque-actuated dissipative SLIP (Ankarali & Saranli 2010); control ``alpha``."""

    name = "TD-SLIP"
    controls = ("alpha",)
    kernel = "ODE"  #: engine.hopper model code (this class only: models.bridge)
    control_bounds = {"alpha": ALPHA_RANGE}
    max_iter = 60

    def stance(self, td: PolarState, alpha: float = 0.0) -> StanceOutcome:
        law = self._stance_law(td, alpha)
        return law.outcome

    def stance_law(self, touchdown: PolarState, alpha: float = 0.0,
                   **controls) -> "TorqueProfileLaw":
        """Self-consistent torque profile tau0 (1 - t/t_f) from the touchdown state (eq 10).

        ``touchdown`` as :meth:`SLIP.stance_law`; ``alpha`` in [-100, 100] (ValueError
        naming the field outside); a stance that cannot complete gives ``law.failure``
        (``INVALID_CONTROL`` when ``|tau0| = |alpha / thetadot_td| > TAU0_MAX = 1e4``)."""
        alpha = self._controls({"alpha": alpha, **controls})["alpha"]
        touchdown = check_touchdown(touchdown)
        with quiet():
            return self._stance_law(touchdown, alpha)

    def _stance_law(self, touchdown: PolarState, alpha: float) -> "TorqueProfileLaw":
        if alpha != 0.0 and not abs(alpha) <= TAU0_MAX * abs(touchdown.thetadot):
            return TorqueProfileLaw.invalid(touchdown)  # |tau0| = |alpha / thetadot| too big
        tau0 = alpha / touchdown.thetadot if alpha != 0.0 else 0.0
        t_f = self._consistent_tf(touchdown, tau0)
        if t_f is None:
            return TorqueProfileLaw.invalid(touchdown, Failure.NO_LIFTOFF)
        return TorqueProfileLaw(self.k, self.c, touchdown, tau0, t_f, self.stance_horizon)

    def _consistent_tf(self, td: PolarState, tau0: float):
        """Secant iteration on g(t_f) = T_lo(t_f) - t_f (tolerance 1e-12)."""
        t_lo = integrate_stance(self.k, self.c, td, horizon=self.stance_horizon).t_lo
        if tau0 == 0.0:
            return t_lo if math.isfinite(t_lo) else self.stance_horizon
        if not math.isfinite(t_lo):
            t_lo = math.pi / self.omega
        if t_lo <= 0.0:
            # the passive leg lifts at once (c = 0: the leg force is 0 at touchdown):
            # no ramp tau0 (1 - t/t_f) with t_f = 0 exists; NO_LIFTOFF, as the engine
            return None
        x0, g0 = t_lo, self._g(td, tau0, t_lo)
        x1 = x0 + g0 if math.isfinite(g0) else 0.9 * x0
        for _ in range(self.max_iter):
            if x1 <= 0.0:  # no ramp tau0 (1 - t/t_f) with t_f <= 0
                return None
            g1 = self._g(td, tau0, x1)
            if not math.isfinite(g1):
                return None
            if abs(g1) < 1e-12:
                return x1
            x0, g0, x1 = x1, g1, x1 - g1 * (x1 - x0) / (g1 - g0) if g1 != g0 else x1 + g1
        return None

    def _g(self, td, tau0, t_f):
        return integrate_stance(self.k, self.c, td, _ramp(tau0, t_f),
                                horizon=self.stance_horizon).t_lo - t_f


def _ramp(tau0, t_f):
    return lambda t: tau0 * (1.0 - t / t_f) if t <= t_f else 0.0


class TorqueProfileLaw:
    """Open-loop stance law tau(t) (TD-SLIP ramp, or zero for passive SLIP).

    ``law(t, state) -> (dr_act, tau)`` with dr_act = 0; ``predict(t)`` integrates.
    """

    def __init__(self, k, c, touchdown: PolarState, tau0: float, t_f: float | None,
                 horizon: float = STANCE_HORIZON):
        self.touchdown, self.tau0, self.t_f = touchdown, tau0, t_f
        torque = _ramp(tau0, t_f) if (t_f is not None and tau0 != 0.0) else None
        self.outcome = integrate_stance(k, c, touchdown, torque, horizon=horizon)
        self.failure, self.t_liftoff = self.outcome.failure, self.outcome.t_lo
        if self.failure == Failure.NONE and not self.t_liftoff > 0.0:
            # the leg force never builds up (lifts at t = 0): no stance to control, the
            # stride's NO_FLIGHT ("no compression"), as apex_map reports it
            self.failure = Failure.NO_FLIGHT

    @classmethod
    def invalid(cls, touchdown, failure=Failure.INVALID_CONTROL):
        law = cls.__new__(cls)
        law.touchdown, law.tau0, law.t_f = touchdown, 0.0, None
        law.outcome = StanceOutcome(failure)
        law.failure, law.t_liftoff = failure, float("nan")
        return law

    def torque(self, t: float) -> float:
        if self.t_f is None or t > self.t_f or t < 0.0:
            return 0.0
        return self.tau0 * (1.0 - t / self.t_f)

    def __call__(self, t, x):
        """(dr_act, tau) = (0, tau(t)); ``t`` in [0, 1e6], ``x`` a finite leg state
        (r in [1e-6, 10], |theta| <= pi, rates in [-1e3, 1e3]); ValueError outside."""
        t = check_law_time(t)
        check_state(x)
        return 0.0, self.torque(t)

    def predict(self, t):
        """Integrated (r, theta, rdot, thetadot) at stance time(s) ``t`` in [0, 1e6]
        (ValueError outside, or if the law has no stance trajectory: ``law.failure``)."""
        t = check_law_time(t)
        if self.outcome.sample is None:
            raise ValueError(f"no stance trajectory to predict: {self.failure.name}")
        with quiet():
            return self.outcome.sample(t)
