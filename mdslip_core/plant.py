"""Hybrid hopper plant stepped by a sampled controller (the ROS simulator's physics).

Dimensionless (Table 1), pure numpy.  Unlike :meth:`HopperModel.apex_map`, which
applies each model's stance law in continuous time, the plant takes *commands*
held constant between samples (zero-order hold), as a real actuator does:

* stance (eqs 11-12, toe pinned at (y_toe, z_toe)):

      r''  = r th'^2 + k (1 - r + dr_act) - cos th - c r'
      th'' = (sin th - 2 r' th') / r + tau / r^2

  integrated with classical RK4 sub-steps of at most ``max_step``;
* flight: exact ballistics (eq 1).  From liftoff to the apex the massless leg is
  retracted (as in :mod:`mdslip_core.models.flight`); from the apex on it is held at the
  commanded angle ``theta``, and touchdown is the toe meeting the terrain.

Events, located inside a sub-step by root finding on the RK4 flow:
touchdown (toe gap = 0), liftoff (leg force F = k(1 + dr_act - r) - c r' = 0,
eq 33), apex (zdot = 0) and falls (the :class:`~mdslip_core.state.Failure` codes
of the apex map: body on the ground or r <= 0, |theta| >= pi/2, no liftoff within
the stance horizon, liftoff without upward or with backward speed, toe below the
ground at the apex).  :meth:`Plant.advance` stops at the first event so the
caller can sample the state there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from scipy.optimize import brentq

from mdslip_core.engine.jit import kernel
from mdslip_core.models.hopper import STANCE_HORIZON
from mdslip_core.state import (
    Apex,
    Command,
    Failure,
    PolarState,
    cartesian_to_polar,
    polar_to_cartesian,
)
from mdslip_core.terrain import FLAT, Flat, Terrain
from mdslip_core.validate import check_finite

MAX_STEP = 1e-3  #: longest RK4 sub-step [sqrt(r0/g)]


class Phase(IntEnum):
    ASCENT = 0    #: flight from liftoff to apex, leg retracted
    DESCENT = 1   #: flight from apex to touchdown, leg at the commanded angle
    STANCE = 2
    FALLEN = 3


_STANCE, _ASCENT, _FALLEN = Phase.STANCE, Phase.ASCENT, Phase.FALLEN
_isfinite = math.isfinite


class Event(IntEnum):
    NONE = 0
    TOUCHDOWN = 1
    LIFTOFF = 2
    APEX = 3
    FALL = 4


@dataclass(frozen=True)
class Limits:
    """Actuator limits: stroke dr_min <= dr_act <= dr_max [r0], |tau| <= tau_max [m g r0]."""

    dr_min: float = -math.inf
    dr_max: float = math.inf
    tau_max: float = math.inf

    def __post_init__(self):
        if not self.dr_min < self.dr_max:
            raise ValueError(f"Limits need dr_min < dr_max, got {self.dr_min}, {self.dr_max}")
        if not self.tau_max > 0.0:
            raise ValueError(f"Limits.tau_max must be in (0, inf], got {self.tau_max}")

    def apply(self, cmd: Command) -> tuple[Command, bool, bool]:
        """Saturated command and flags (dr_act saturated, tau saturated)."""
        if (self.dr_min <= cmd.dr_act <= self.dr_max) and -self.tau_max <= cmd.tau <= self.tau_max:
            return cmd, False, False
        dr = min(max(cmd.dr_act, self.dr_min), self.dr_max)
        tau = min(max(cmd.tau, -self.tau_max), self.tau_max)
        return Command(dr, tau, cmd.theta), dr != cmd.dr_act, tau != cmd.tau


@kernel
def _rk4(r, th, rd, thd, h, k, c, dr_act, tau):
    """One classical Runge-Kutta step of length ``h`` of eqs 11-12 for the leg state
    (r, theta, rdot, thetadot) with dr_act and tau held: the four stages written out
    (the ROS simulator takes several per control sample)."""
    hh, h6 = 0.5 * h, h / 6.0
    a1, b1 = rd, thd
    c1 = r * thd * thd + k * (1.0 - r + dr_act) - math.cos(th) - c * rd
    d1 = (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)
    r2, th2, rd2, thd2 = r + hh * a1, th + hh * b1, rd + hh * c1, thd + hh * d1
    a2, b2 = rd2, thd2
    c2 = r2 * thd2 * thd2 + k * (1.0 - r2 + dr_act) - math.cos(th2) - c * rd2
    d2 = (math.sin(th2) - 2.0 * rd2 * thd2) / r2 + tau / (r2 * r2)
    r3, th3, rd3, thd3 = r + hh * a2, th + hh * b2, rd + hh * c2, thd + hh * d2
    a3, b3 = rd3, thd3
    c3 = r3 * thd3 * thd3 + k * (1.0 - r3 + dr_act) - math.cos(th3) - c * rd3
    d3 = (math.sin(th3) - 2.0 * rd3 * thd3) / r3 + tau / (r3 * r3)
    r4, th4, rd4, thd4 = r + h * a3, th + h * b3, rd + h * c3, thd + h * d3
    a4, b4 = rd4, thd4
    c4 = r4 * thd4 * thd4 + k * (1.0 - r4 + dr_act) - math.cos(th4) - c * rd4
    d4 = (math.sin(th4) - 2.0 * rd4 * thd4) / r4 + tau / (r4 * r4)
    return (r + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4), th + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
            rd + h6 * (c1 + 2.0 * c2 + 2.0 * c3 + c4), thd + h6 * (d1 + 2.0 * d2 + 2.0 * d3 + d4))


def rk4_step(x, h, k, c, dr_act, tau):
    """:func:`_rk4` of the tuple ``x`` in plain Python (the event refinement's steps):
    the same expressions, so the compiled sub-steps and these agree bit for bit."""
    return _rk4.py_func(*x, h, k, c, dr_act, tau)


@kernel
def _stance_steps(r, th, rd, thd, t, t_end, t_td, max_step, horizon, k, c, dr_act, tau,
                  toe_z, zmax, flat):
    """RK4 sub-steps of a stance from t towards t_end, compiled, while no event can be near.

    Returns (status, r, th, rd, thd, t): 0 reached t_end; 1 an event function (liftoff,
    collapse, horizontal leg) changes sign in the next sub-step, or 3 the body comes
    below the highest ground there (both: the caller takes that sub-step itself, with
    the exact event functions and root finding); 2 past the stance horizon."""
    half_pi = math.pi / 2
    g0 = k * (1.0 + dr_act - r) - c * rd
    g1 = r
    g2 = half_pi - abs(th)
    while t < t_end:
        h = min(max_step, t_end - t)
        r1, th1, rd1, thd1 = _rk4(r, th, rd, thd, h, k, c, dr_act, tau)
        n0 = k * (1.0 + dr_act - r1) - c * rd1
        n1 = r1
        n2 = half_pi - abs(th1)
        if (g0 > 0.0 >= n0) or (g1 > 0.0 >= n1) or (g2 > 0.0 >= n2):
            return 1, r, th, rd, thd, t
        if not flat and not toe_z + r1 * math.cos(th1) > zmax:
            return 3, r, th, rd, thd, t
        r, th, rd, thd = r1, th1, rd1, thd1
        g0, g1, g2 = n0, n1, n2
        t = t_end if h == t_end - t else t + h
        if t - t_td > horizon:
            return 2, r, th, rd, thd, t
    return 0, r, th, rd, thd, t


def warm_up():
    """Load (or compile) the compiled stance kernel now rather than in the first stance."""
    _stance_steps(1.0, 0.1, -0.5, -1.0, 0.0, 1e-3, 0.0, 1e-3, 10.0, 36.0, 0.96, 0.0, 0.0,
                  0.0, 0.0, True)


class Plant:
    """Sampled hybrid plant of one hopper on ``terrain``; see the module docstring.

    State: time ``t``, ``phase``, body ``(y, z, ydot, zdot)`` in flight, leg state
    ``x = (r, theta, rdot, thetadot)`` and ``toe`` in stance; ``event_state`` the
    leg state at the last touchdown or liftoff.  ``failure`` is set when the plant
    falls; ``saturated`` holds the flags of the last command.
    """

    def __init__(self, k: float, c: float, terrain: Terrain = FLAT, limits: Limits | None = None,
                 max_step: float = MAX_STEP, stance_horizon: float = STANCE_HORIZON):
        self.k = check_finite("k", k, 1e-9)
        self.c = check_finite("c", c, 0.0)
        self.terrain = terrain
        self.limits = limits or Limits()
        self.max_step = check_finite("max_step", max_step, 1e-9)
        self.stance_horizon = check_finite("stance_horizon", stance_horizon, 1e-9)
        self.reset(Apex(1.2, 1.0))

    # -- state ------------------------------------------------------------------------
    def reset(self, apex: Apex, t: float = 0.0):
        """Put the body at ``apex`` (flight, zdot = 0) at time ``t``."""
        self.t = check_finite("t", t)
        self.body = (check_finite("apex.y", apex.y), check_finite("apex.z", apex.z),
                     check_finite("apex.ydot", apex.ydot), 0.0)
        self.phase = Phase.DESCENT
        self.x = None
        self.toe = None
        self.t_touchdown = math.nan
        self.failure = Failure.NONE
        self.cmd = Command()
        self.saturated = (False, False)
        self.event_state = None  #: leg state at the last touchdown or liftoff

    @property
    def apex(self) -> Apex:
        """The body state as an apex (meaningful right after an APEX event)."""
        y, z, yd, _ = self.body_state()
        return Apex(z, yd, y)

    def body_state(self):
        """(y, z, ydot, zdot) of the body."""
        if self.phase is not _STANCE:
            return self.body
        dy, dz, yd, zd = polar_to_cartesian(*self.x)
        return (self.toe[0] + dy, self.toe[1] + dz, yd, zd)

    def leg_state(self) -> PolarState:
        """Leg (r, theta, rdot, thetadot); in flight the massless leg is at rest length
        at the held angle, with zero rates."""
        if self.phase is _STANCE:
            return PolarState(*self.x)
        return PolarState(1.0, self.cmd.theta, 0.0, 0.0)

    def leg_force(self) -> float:
        """Spring/damper force along the leg (eq 33), zero in flight."""
        if self.phase is not _STANCE:
            return 0.0
        return self.k * (1.0 + self.cmd.dr_act - self.x[0]) - self.c * self.x[2]

    def toe_gap(self, theta: float | None = None) -> float:
        """Height of the (extended) toe above the ground in flight."""
        th = self.cmd.theta if theta is None else theta
        y, z, _, _ = self.body
        return z - math.cos(th) - float(self.terrain.height(y + math.sin(th)))

    # -- stepping ---------------------------------------------------------------------
    def advance(self, t_end: float, cmd: Command) -> Event:
        """Integrate with ``cmd`` held from ``t`` to ``t_end`` or to the first event."""
        phase = self.phase
        if phase is _FALLEN:
            return Event.FALL
        if not (_isfinite(cmd.dr_act) and _isfinite(cmd.tau) and _isfinite(cmd.theta)):
            for name in ("dr_act", "tau", "theta"):
                check_finite(f"cmd.{name}", getattr(cmd, name))  # raises, naming the field
        self.cmd, *flags = self.limits.apply(cmd)
        self.saturated = tuple(flags)
        if phase is _STANCE:
            return self._stance(t_end)
        if phase is _ASCENT:
            return self._ascent(t_end)
        return self._descent(t_end)

    def _fall(self, failure: Failure) -> Event:
        self.failure = Failure(failure)
        self.phase = Phase.FALLEN
        return Event.FALL

    def _ballistic(self, dt: float):
        y, z, yd, zd = self.body
        self.body = (y + yd * dt, z + zd * dt - 0.5 * dt * dt, yd, zd - dt)
        self.t += dt

    def _ascent(self, t_end: float) -> Event:
        t_apex = self.t + self.body[3]
        if t_apex > t_end:
            self._ballistic(t_end - self.t)
            return Event.NONE
        self._ballistic(t_apex - self.t)
        self.body = (*self.body[:3], 0.0)
        self.phase = Phase.DESCENT
        return Event.APEX

    def _descent(self, t_end: float) -> Event:
        g0 = self.toe_gap()
        if g0 < -1e-12:
            return self._fall(Failure.APEX_BELOW_TOUCHDOWN)
        dt = self._touchdown_time(t_end - self.t) if g0 > 1e-12 else 0.0
        if dt is None:
            self._ballistic(t_end - self.t)
            return Event.NONE
        self._ballistic(dt)
        self._touch_down()
        return Event.TOUCHDOWN

    def _touchdown_time(self, span: float):
        """First time in [0, span] at which the toe meets the ground, or None."""
        y, z, yd, zd = self.body
        s, c = math.sin(self.cmd.theta), math.cos(self.cmd.theta)
        if z + zd * span - 0.5 * span * span - c > self.terrain.zmax and zd <= 0.0:
            return None  # falling, and the toe stays above the highest ground all the span
        if isinstance(self.terrain, Flat):
            gap = z - c - self.terrain.h  # gap(t) = gap - zd t... solve 0.5 t^2 - zd t - gap = 0
            t = zd + math.sqrt(zd * zd + 2.0 * gap)
            return t if t <= span else None

        def gap(t):
            return z + zd * t - 0.5 * t * t - c - float(self.terrain.height(y + yd * t + s))

        res = self.terrain.resolution
        step = min(span, res / (4.0 * max(abs(yd), 1e-9)), 0.01) if math.isfinite(res) else span
        n = max(int(math.ceil(span / max(step, 1e-12))), 1)
        ts = np.linspace(0.0, span, n + 1)
        yv = y + yd * ts + s
        g = z + zd * ts - 0.5 * ts * ts - c - self.terrain.height(yv)
        hit = np.flatnonzero(g <= 0.0)
        if hit.size == 0:
            return None
        i = hit[0]
        return 0.0 if i == 0 else brentq(gap, ts[i - 1], ts[i], xtol=1e-15, rtol=1e-15)

    def _touch_down(self):
        y, z, yd, zd = self.body
        th = self.cmd.theta
        self.toe = (y + math.sin(th), z - math.cos(th))
        r, _, rd, thd = cartesian_to_polar(-math.sin(th), math.cos(th), yd, zd)
        self.x = (1.0, th, float(rd), float(thd))
        self.event_state = PolarState(*self.x)
        self.phase = Phase.STANCE
        self.t_touchdown = self.t

    def _stance_events(self, x):
        """Event functions, each positive while the stance continues."""
        r, th, rd, _ = x
        ev = [self.k * (1.0 + self.cmd.dr_act - r) - self.c * rd,  # liftoff
              r, math.pi / 2 - abs(th)]                              # collapse, horizontal
        if not isinstance(self.terrain, Flat):
            z = self.toe[1] + r * math.cos(th)
            if z > self.terrain.zmax:  # above the highest ground: the sign is what counts
                ev.append(z - self.terrain.zmax)
            else:
                y = self.toe[0] - r * math.sin(th)
                ev.append(z - float(self.terrain.height(y)))
        return ev

    def _stance(self, t_end: float) -> Event:
        kc = (self.k, self.c, self.cmd.dr_act, self.cmd.tau)
        g = self._stance_events(self.x)
        if self.t > self.t_touchdown and g[0] <= 0.0:  # the new command unloads the leg
            return self._lift_off()
        flat = isinstance(self.terrain, Flat)
        zmax = float(self.terrain.zmax)
        while self.t < t_end:
            # the compiled sub-steps as far as they go; one exact sub-step where they stop
            status, *x, t = _stance_steps(*self.x, self.t, t_end, self.t_touchdown,
                                          self.max_step, self.stance_horizon, *kc,
                                          self.toe[1], zmax, flat)
            self.x, self.t = tuple(x), t
            if status == 0:
                return Event.NONE
            if status == 2:
                return self._fall(Failure.NO_LIFTOFF)
            g = self._stance_events(self.x)
            h = min(self.max_step, t_end - self.t)
            x1 = rk4_step(self.x, h, *kc)
            g1 = self._stance_events(x1)
            crossed = [i for i, (a, b) in enumerate(zip(g, g1, strict=True)) if a > 0.0 >= b]
            if crossed:
                return self._stance_event(h, crossed, kc)
            self.x = x1
            self.t = t_end if h == t_end - self.t else self.t + h
            if self.t - self.t_touchdown > self.stance_horizon:
                return self._fall(Failure.NO_LIFTOFF)
        return Event.NONE

    def _stance_event(self, h, crossed, kc) -> Event:
        x0 = self.x

        def g_at(i):
            return lambda s: self._stance_events(rk4_step(x0, s, *kc))[i]

        times = {i: brentq(g_at(i), 0.0, h, xtol=1e-15, rtol=1e-14) for i in crossed}
        first = min(times, key=times.get)
        self.x = rk4_step(x0, times[first], *kc)
        self.t += times[first]
        if first == 0:
            return self._lift_off()
        return self._fall(Failure.LEG_HORIZONTAL if first == 2 else Failure.BODY_HIT_GROUND)

    def _lift_off(self) -> Event:
        self.event_state = PolarState(*self.x)
        y, z, yd, zd = self.body_state()
        self.body = (y, z, yd, zd)
        self.phase = Phase.ASCENT
        if yd < 0.0:
            return self._fall(Failure.FORWARD_REVERSAL)
        if zd <= 0.0:
            return self._fall(Failure.NO_FLIGHT)
        return Event.LIFTOFF
