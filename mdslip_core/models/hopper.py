"""The shared apex-to-apex driver (eq 31): F_a^a = F_lo^a o R_lo o F_td^lo o R_td o F_a^td.

Every model supplies only its stance phase (:meth:`HopperModel.stance`); flight,
coordinate changes, terrain contact and failure bookkeeping live here once.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from mdslip_core.models.flight import apex_to_touchdown, liftoff_to_apex
from mdslip_core.state import Apex, Failure, PolarState, StrideResult, polar_to_cartesian
from mdslip_core.terrain import FLAT, Flat, Terrain
from mdslip_core.validate import check_finite

STANCE_HORIZON = 20.0  #: longest stance searched [sqrt(r0/g)]


@dataclass
class StanceOutcome:
    """What a model's stance phase returns to the driver."""

    failure: Failure
    t_lo: float = float("nan")
    liftoff: PolarState | None = None
    work: dict = field(default_factory=dict)
    #: ``sample(t) -> (r, theta, rdot, thetadot)`` on arrays of stance times
    sample: Callable | None = None


class HopperModel:
    """Base class: dimensionless stiffness ``k`` and damping ``c`` (Table 1)."""

    name = "hopper"
    controls: tuple[str, ...] = ()
    stance_horizon: float = STANCE_HORIZON  #: longest stance searched [sqrt(r0/g)]

    def __init__(self, k: float = 36.0, c: float = 0.0):
        self.k = check_finite("k", k, 1e-9)
        self.c = check_finite("c", c, 0.0)
        self.omega = math.sqrt(self.k)

    def __repr__(self):
        return f"{type(self).__name__}(k={self.k}, c={self.c})"

    def stance(self, td: PolarState, **controls) -> StanceOutcome:  # pragma: no cover
        raise NotImplementedError

    def _controls(self, controls: dict) -> dict:
        unknown = set(controls) - set(self.controls)
        if unknown:
            raise ValueError(f"{self.name} takes controls {self.controls}, got {sorted(unknown)}")
        return {n: check_finite(n, controls.get(n, 0.0)) for n in self.controls}

    def apex_map(self, apex: Apex, theta_td: float, terrain: Terrain = FLAT,
                 trajectory: bool = False, **controls) -> StrideResult:
        """One stride from ``apex`` with touchdown angle ``theta_td`` [rad] on ``terrain``."""
        apex = Apex(check_finite("apex.z", apex.z), check_finite("apex.ydot", apex.ydot, 0.0),
                    check_finite("apex.y", apex.y))
        theta_td = check_finite("theta_td", theta_td, -math.pi / 2, math.pi / 2)
        ctrl = self._controls(controls)
        t_d, y_td, z_td, yd_td, zd_td, y_toe, z_toe, fail = apex_to_touchdown(
            apex, theta_td, terrain)
        if fail:
            return StrideResult(False, fail)
        s, c = math.sin(theta_td), math.cos(theta_td)
        td = PolarState(1.0, theta_td, -yd_td * s + zd_td * c, -yd_td * c - zd_td * s)
        st = self.stance(td, **ctrl)
        res = StrideResult(False, st.failure, touchdown=td, liftoff=st.liftoff,
                           toe=(y_toe, z_toe), t_flight_down=t_d, t_stance=st.t_lo, work=st.work)
        if not st.failure and not isinstance(terrain, Flat):
            res.failure = _body_clearance(st, y_toe, z_toe, terrain)
        if not res.failure:
            res.failure, res.apex, res.t_flight_up = _ascend(st.liftoff, y_toe, z_toe)
        res.ok = not res.failure
        if trajectory and st.sample is not None:
            res.trajectory = _trajectory(apex, res, st)
        return res


def _ascend(lo: PolarState, y_toe: float, z_toe: float):
    dy, dz, yd, zd = polar_to_cartesian(lo.r, lo.theta, lo.rdot, lo.thetadot)
    if yd < 0.0:
        return Failure.FORWARD_REVERSAL, None, float("nan")
    if zd <= 0.0:
        return Failure.NO_FLIGHT, None, float("nan")
    nxt, t_up = liftoff_to_apex(y_toe + dy, z_toe + dz, yd, zd)
    return Failure.NONE, nxt, t_up


def _body_clearance(st: StanceOutcome, y_toe, z_toe, terrain: Terrain) -> Failure:
    t = np.linspace(0.0, st.t_lo, 129)
    r, th, _, _ = st.sample(t)
    y = y_toe - r * np.sin(th)
    z = z_toe + r * np.cos(th)
    return Failure.BODY_HIT_GROUND if np.any(z <= terrain.height(y)) else Failure.NONE


def _trajectory(apex: Apex, res: StrideResult, st: StanceOutcome, n: int = 60) -> dict:
    """Sampled body path of the stride: arrays t, y, z and phase (0 flight, 1 stance)."""
    t_d = np.linspace(0.0, res.t_flight_down, n)
    parts = [(t_d, apex.y + apex.ydot * t_d, apex.z - 0.5 * t_d**2, 0)]
    t_s = np.linspace(0.0, st.t_lo if math.isfinite(st.t_lo) else 0.0, 2 * n)
    r, th, _, _ = st.sample(t_s)
    y_toe, z_toe = res.toe
    parts.append((res.t_flight_down + t_s, y_toe - r * np.sin(th), z_toe + r * np.cos(th), 1))
    if res.apex is not None:
        t_u = np.linspace(0.0, res.t_flight_up, n)
        y0, z0 = parts[-1][1][-1], parts[-1][2][-1]
        zd_lo = res.t_flight_up  # liftoff vertical speed equals the ascent time (g = 1)
        parts.append((res.t_flight_down + st.t_lo + t_u, y0 + res.apex.ydot * t_u,
                      z0 + zd_lo * t_u - 0.5 * t_u**2, 0))
    return {"t": np.concatenate([p[0] for p in parts]),
            "y": np.concatenate([p[1] for p in parts]),
            "z": np.concatenate([p[2] for p in parts]),
            "phase": np.concatenate([np.full(p[0].size, p[3]) for p in parts]),
            "toe": res.toe}
