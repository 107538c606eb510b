"""Exact ballistic flight maps (eq 1: y'' = 0, z'' = -1).

Apex -> touchdown: the leg is held at ``theta_td`` from the apex on, so the toe
is at ``(y + sin th, z - cos th)`` and touchdown is the first ``t > 0`` with
``z(t) - cos th = z_g(y(t) + sin th)`` (eq 28 generalised to terrain).  The leg is
assumed to clear the ground during ascent (massless leg, retracted).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from mdslip_core.limits import FLIGHT_HORIZON  # noqa: F401  (longest descent searched)
from mdslip_core.state import Apex, Command, Failure
from mdslip_core.terrain import Flat, Terrain

MAX_SAMPLES = 2**25  #: most grid points of one touchdown scan (ValueError beyond)
CHUNK = 2**16  #: grid points evaluated at once


class Touchdown(NamedTuple):
    """Body state at toe strike: descent time ``t``, body ``(y, z, ydot, zdot)``, toe
    ``(y_toe, z_toe)`` [r0, sqrt(g r0)]; ``failure`` is Failure.NONE on success."""

    t: float
    y: float
    z: float
    ydot: float
    zdot: float
    y_toe: float
    z_toe: float
    failure: Failure


def apex_to_touchdown(apex: Apex, theta_td: float, terrain: Terrain):
    """Descent from ``apex`` to toe strike.

    Returns a :class:`Touchdown` (nan fields and the failure code if there is none).
    """
    s, c = math.sin(theta_td), math.cos(theta_td)

    def gap(t):  # toe height above ground during descent
        return apex.z - 0.5 * t * t - c - float(terrain.height(apex.y + apex.ydot * t + s))

    g0 = gap(0.0)
    if g0 < 0.0:
        return _no_td(Failure.APEX_BELOW_TOUCHDOWN)
    if isinstance(terrain, Flat):
        t = math.sqrt(2.0 * g0)
    else:
        t = _first_root(gap, apex, terrain, theta_td)
        if t is None:
            return _no_td(Failure.NO_TOUCHDOWN)
    y = apex.y + apex.ydot * t
    z = apex.z - 0.5 * t * t
    return Touchdown(t, y, z, apex.ydot, -t, y + s, z - c, Failure.NONE)


def _no_td(failure):
    nan = float("nan")
    return Touchdown(nan, nan, nan, nan, nan, nan, nan, failure)


def _first_root(gap, apex: Apex, terrain: Terrain, theta_td: float):
    """First sign change of the toe gap on a grid fine enough for the terrain features."""
    if np.isfinite(terrain.zmin):  # the toe cannot fall below zmin before touching
        t_end = math.sqrt(2.0 * max(apex.z - math.cos(theta_td) - terrain.zmin, 0.0)) + 1e-9
    else:
        t_end = FLIGHT_HORIZON
    dt = min(0.01, terrain.resolution / (4.0 * max(abs(apex.ydot), 1e-9)))
    n = t_end / dt if dt > 0.0 else math.inf
    if not n <= MAX_SAMPLES:
        raise ValueError(f"terrain feature size (resolution {terrain.resolution!r} r0) too "
                         f"fine for apex.ydot = {apex.ydot!r} and a descent of {t_end!r}: "
                         f"the touchdown scan would need more than {MAX_SAMPLES} samples")
    n = max(int(math.ceil(n)), 1)
    # np.linspace(0, t_end, n + 1) scanned in chunks (bit-identical samples)
    step = t_end / n
    for i0 in range(0, n + 1, CHUNK):
        t = np.arange(i0, min(i0 + CHUNK, n + 1), dtype=float) * step
        if i0 + CHUNK >= n + 1:
            t[-1] = t_end
        g = (apex.z - 0.5 * t * t - math.cos(theta_td)
             - terrain.height(apex.y + apex.ydot * t + math.sin(theta_td)))
        hit = np.flatnonzero(g <= 0.0)
        if hit.size:
            i = i0 + int(hit[0])
            if i == 0:
                return 0.0
            t0 = (i - 1) * step if i - 1 < n else t_end
            t1 = i * step if i < n else t_end
            return brentq(gap, t0, t1, xtol=1e-15, rtol=1e-15)
    return None


def liftoff_to_apex(y, z, ydot, zdot) -> tuple[Apex, float]:
    """Ascent from a liftoff state with ``zdot > 0``: (next apex, flight time)."""
    t = zdot
    return Apex(z=float(z + 0.5 * zdot * zdot), ydot=float(ydot), y=float(y + ydot * t)), float(t)


def flight_leg_command(theta_td: float, retract: float = 0.0, ascending: bool = False):
    """The leg's command in flight: hip held at ``theta_td`` [rad], no torque, and
    ``dr_act = -retract`` [r0] while ``ascending`` (from liftoff to the apex), 0 after.

    The flight maps above assume the leg clears the ground in the ascent and is at its rest
    length, at ``theta_td``, from the apex on.  A real leg has mass and a finite hip speed:
    swung forward at full length right after liftoff, its toe passes below the hip while the
    body is still low and scuffs the ground.  ``retract`` > 0 shortens it by that much until
    the apex (the toe clears the ground by ``retract`` more); 0 is the paper's leg."""
    return Command(-retract if ascending else 0.0, 0.0, theta_td)
