"""Shared state types, failure codes and the polar <-> Cartesian maps (R_td, R_lo).

Conventions are in the :mod:`mdslip_core` docstring: body = toe + r(-sin th, cos th).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np


class Failure(IntEnum):
    """Why a stride did not reach the next apex (0 = success)."""

    NONE = 0
    APEX_BELOW_TOUCHDOWN = 1   #: toe is already at/below the ground at the apex
    BODY_HIT_GROUND = 2        #: body reaches the terrain (or the leg collapses, r <= 0)
    LEG_HORIZONTAL = 3         #: |theta| reaches pi/2 during stance
    FORWARD_REVERSAL = 4       #: horizontal velocity <= 0 at liftoff
    NO_LIFTOFF = 5             #: leg force never returns to zero within the horizon
    NO_FLIGHT = 6              #: liftoff with vertical velocity <= 0, or no compression
    INVALID_CONTROL = 7        #: control law undefined here (e.g. theta_dot_td = 0)
    NO_TOUCHDOWN = 8           #: toe never meets the terrain within the flight horizon
    TOE_SLIP = 9               #: stance needs |T| > mu N (friction cone left; with mu set)


@dataclass(frozen=True)
class Apex:
    """Apex state: height ``z`` (absolute, world frame), forward speed ``ydot``, position ``y``."""

    z: float
    ydot: float
    y: float = 0.0

    @property
    def energy(self) -> float:
        """Mechanical energy z + ydot^2/2 (dimensionless)."""
        return self.z + 0.5 * self.ydot**2


@dataclass(frozen=True)
class PolarState:
    """Leg state relative to the toe: length ``r``, angle ``theta`` and their rates."""

    r: float
    theta: float
    rdot: float
    thetadot: float

    def as_array(self) -> np.ndarray:
        return np.array([self.r, self.theta, self.rdot, self.thetadot])


def polar_to_cartesian(r, theta, rdot, thetadot):
    """Body offset from the toe and body velocity: (dy, dz, ydot, zdot)."""
    s, c = np.sin(theta), np.cos(theta)
    return (-r * s, r * c, -rdot * s - r * c * thetadot, rdot * c - r * s * thetadot)


def cartesian_to_polar(dy, dz, ydot, zdot):
    """Inverse of :func:`polar_to_cartesian`: (r, theta, rdot, thetadot)."""
    r = np.hypot(dy, dz)
    theta = np.arctan2(-dy, dz)
    s, c = np.sin(theta), np.cos(theta)
    return r, theta, -ydot * s + zdot * c, (-ydot * c - zdot * s) / r


@dataclass
class StrideResult:
    """Outcome of one apex-to-apex stride.

    ``apex`` is the next apex (None on failure).  ``touchdown``/``liftoff`` are
    polar states; ``toe`` the toe position (y, z); ``t_flight_down``, ``t_stance``
    and ``t_flight_up`` the phase durations.  ``work`` holds stance energy terms
    (dimensionless): ``leg`` (series actuator, including the spring preload at
    touchdown), ``hip`` (integral of tau theta_dot), ``damping`` (dissipated, >= 0),
    ``unload`` (spring energy still stored at liftoff, lost with the massless leg)
    and ``positive`` (integral of the positive part of the actuator power, for cost
    of transport).  Energy balance: E_next - E = leg + hip - damping - unload.
    """

    ok: bool
    failure: Failure
    apex: Apex | None = None
    touchdown: PolarState | None = None
    liftoff: PolarState | None = None
    toe: tuple[float, float] | None = None
    t_flight_down: float = float("nan")
    t_stance: float = float("nan")
    t_flight_up: float = float("nan")
    work: dict = field(default_factory=dict)
    trajectory: dict | None = None


@dataclass(frozen=True)
class Command:
    """Actuator command held over a sample: dr_act [r0], tau [m g r0], theta [rad]
    (the leg angle held in flight)."""

    dr_act: float = 0.0
    tau: float = 0.0
    theta: float = 0.0
