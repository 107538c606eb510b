"""The shared apex-to-apex driver (eq 31): F_a^a = F_lo^a o R_lo o F_td^lo o R_td o F_a^td.

Every model supplies only its stance phase (:meth:`HopperModel.stance`); flight,
coordinate changes, terrain contact and failure bookkeeping live here once.

Two paths, one validation: :meth:`HopperModel.apex_map` runs the stride on the compiled
engine (``mdslip_core.models.bridge.stride_result``) whenever the engine can run it (models
SLIP, TDSLIP, MDSLIP themselves, not subclasses; terrains ``engine.encode`` accepts; no
``trajectory``), so a scalar stride has exactly a batch's bits.  Otherwise, and always in
:meth:`HopperModel.apex_map_reference`, the Python path here runs (scipy ``solve_ivp`` /
the closed form): the engine's independent reference, which tests compare it against.
Both fill the same StrideResult fields (``trajectory`` only on the Python path).  The
first engine stride of a process imports the engine (loads its cached kernels, or
compiles them in a fresh environment).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

# Horizons and the valid input ranges of every public entry (issue 12): mdslip_core.limits
from mdslip_core.limits import (  # noqa: F401  (importable from here)
    APEX_Y_RANGE,
    APEX_YDOT_RANGE,
    APEX_Z_RANGE,
    C_RANGE,
    K_RANGE,
    LAW_T_RANGE,
    STANCE_HORIZON,
    TAU0_MAX,
    TD_R_RANGE,
    TD_RATE_RANGE,
    THETA_RANGE,
)
from mdslip_core.models.contact import check_mu, ground_slope, slips
from mdslip_core.models.flight import apex_to_touchdown, liftoff_to_apex
from mdslip_core.state import Apex, Failure, PolarState, StrideResult, polar_to_cartesian
from mdslip_core.terrain import FLAT, Flat, Terrain
from mdslip_core.validate import all_finite, check_finite, quiet


def check_apex(apex, name: str = "apex", ydot_lo: float = 0.0,
               lo_open: bool = False) -> Apex:
    """``apex`` validated: z in :data:`APEX_Z_RANGE`, ydot in :data:`APEX_YDOT_RANGE`
    (from ``ydot_lo``), y in :data:`APEX_Y_RANGE`; ValueError naming the field."""
    for f in ("z", "ydot", "y"):
        if not hasattr(apex, f):
            raise ValueError(f"{name} must be an Apex(z, ydot, y), got {apex!r}")
    return Apex(check_finite(f"{name}.z", apex.z, *APEX_Z_RANGE),
                check_finite(f"{name}.ydot", apex.ydot, ydot_lo, APEX_YDOT_RANGE[1],
                             lo_open=lo_open),
                check_finite(f"{name}.y", apex.y, *APEX_Y_RANGE))


def check_theta(name: str, theta) -> float:
    """An angle in the open interval :data:`THETA_RANGE`."""
    return check_finite(name, theta, *THETA_RANGE, lo_open=True, hi_open=True)


def check_touchdown(td, name: str = "touchdown") -> PolarState:
    """A measured polar leg state: r in [1e-6, 10], theta in (-pi/2, pi/2), rdot and
    thetadot in [-1e3, 1e3]; ValueError naming the field."""
    for f in ("r", "theta", "rdot", "thetadot"):
        if not hasattr(td, f):
            raise ValueError(f"{name} must be a PolarState(r, theta, rdot, thetadot), "
                             f"got {td!r}")
    return PolarState(check_finite(f"{name}.r", td.r, *TD_R_RANGE),
                      check_theta(f"{name}.theta", td.theta),
                      check_finite(f"{name}.rdot", td.rdot, *TD_RATE_RANGE),
                      check_finite(f"{name}.thetadot", td.thetadot, *TD_RATE_RANGE))


def check_state(x, name: str = "x") -> tuple:
    """A measured leg state (r, theta, rdot, thetadot) for a law's call: four finite
    reals, r in [1e-6, 10], |theta| <= pi, rates in [-1e3, 1e3]."""
    try:
        r, th, rd, thd = x
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (r, theta, rdot, thetadot), got {x!r}") from None
    return (check_finite(f"{name}.r", r, *TD_R_RANGE),
            check_finite(f"{name}.theta", th, -math.pi, math.pi),
            check_finite(f"{name}.rdot", rd, *TD_RATE_RANGE),
            check_finite(f"{name}.thetadot", thd, *TD_RATE_RANGE))


def check_law_time(t, name: str = "t"):
    """Stance time(s) ``t`` in :data:`LAW_T_RANGE` (a float or an array)."""
    if np.ndim(t) == 0:
        return check_finite(name, t, *LAW_T_RANGE)
    from mdslip_core.validate import check_array
    return check_array(name, t, *LAW_T_RANGE)


@dataclass
class StanceOutcome:
    """What a model's stance phase returns to the driver."""

    failure: Failure
    t_lo: float = float("nan")
    liftoff: PolarState | None = None
    work: dict = field(default_factory=dict)
    #: ``sample(t) -> (r, theta, rdot, thetadot)`` on arrays of stance times
    sample: Callable | None = None
    #: ``forces(t, x) -> (F, tau)``: leg force and hip torque at stance times t, states x
    forces: Callable | None = None


class HopperModel:
    """Base class: dimensionless stiffness ``k`` in [1e-3, 1e5] and damping ``c`` in
    [0, 1e3] (Table 1); ValueError outside."""

    name = "hopper"
    controls: tuple[str, ...] = ()
    #: valid range of each control (ValueError outside)
    control_bounds: dict = {}
    stance_horizon: float = STANCE_HORIZON  #: longest stance searched [sqrt(r0/g)]

    def __init__(self, k: float = 36.0, c: float = 0.0):
        self.k = check_finite("k", k, *K_RANGE)
        self.c = check_finite("c", c, *C_RANGE)
        self.omega = math.sqrt(self.k)

    def __repr__(self):
        return f"{type(self).__name__}(k={self.k}, c={self.c})"

    def stance(self, td: PolarState, **controls) -> StanceOutcome:  # pragma: no cover
        raise NotImplementedError

    def _controls(self, controls: dict) -> dict:
        unknown = set(controls) - set(self.controls)
        if unknown:
            raise ValueError(f"{self.name} takes controls {self.controls}, got {sorted(unknown)}")
        return {n: check_finite(n, controls.get(n, 0.0),
                                *self.control_bounds.get(n, (-math.inf, math.inf)))
                for n in self.controls}

    def apex_map(self, apex: Apex, theta_td: float, terrain: Terrain = FLAT,
                 trajectory: bool = False, mu: float | None = None,
                 **controls) -> StrideResult:
        """One stride from ``apex`` with touchdown angle ``theta_td`` [rad] on ``terrain``.

        Valid inputs (ValueError naming the field outside them): ``apex.z`` in
        [-1e3, 1e3], ``apex.ydot`` in [0, 100], ``apex.y`` in [-1e6, 1e6], ``theta_td``
        in (-pi/2, pi/2), each control in ``control_bounds``.  Inside them a stride that
        cannot complete returns ``ok=False`` with a :class:`Failure` code; an ``ok``
        result has only finite numbers, and no RuntimeWarning escapes.

        Runs on the compiled engine when it can (module doc): the bits of
        ``batch_apex_map``; the fields of :meth:`apex_map_reference`, which it matches
        to rounding (MD-SLIP ~1e-14, SLIP ~1e-12, TD-SLIP ~1e-8 relative).

        ``mu``: None (default) is the paper's bilateral, frictionless contact; a friction
        coefficient in [0, 1e3] makes the contact unilateral with Coulomb friction, and
        a stance that needs ``|T| > mu N`` fails with ``Failure.TOE_SLIP``
        (:mod:`mdslip_core.models.contact`).
        """
        return self._map(apex, theta_td, terrain, trajectory, controls, not trajectory, mu)

    def apex_map_reference(self, apex: Apex, theta_td: float, terrain: Terrain = FLAT,
                           trajectory: bool = False, mu: float | None = None,
                           **controls) -> StrideResult:
        """:meth:`apex_map` on the Python path (scipy / closed form), never the engine:
        the independent reference the engine is tested against.  Same inputs, checks
        and result fields."""
        return self._map(apex, theta_td, terrain, trajectory, controls, False, mu)

    def _map(self, apex, theta_td, terrain, trajectory, controls, engine, mu=None):
        apex = check_apex(apex)
        theta_td = check_theta("theta_td", theta_td)
        ctrl = self._controls(controls)
        mu = check_mu(mu)
        with quiet():
            if engine:
                from mdslip_core.models.bridge import stride_result

                res = stride_result(self, apex, theta_td, terrain, mu=mu, **ctrl)
            else:
                res = self._apex_map(apex, theta_td, terrain, trajectory, ctrl, mu)
        if res.ok and not all_finite(res.apex, res.liftoff, res.touchdown, res.toe,
                                     res.t_flight_down, res.t_stance, res.t_flight_up,
                                     res.work):
            res.ok, res.failure, res.apex = False, Failure.NO_LIFTOFF, None
        return res

    def _apex_map(self, apex, theta_td, terrain, trajectory, ctrl, mu=None) -> StrideResult:
        t_d, y_td, z_td, yd_td, zd_td, y_toe, z_toe, fail = apex_to_touchdown(
            apex, theta_td, terrain)
        if fail:
            return StrideResult(False, fail)
        s, c = math.sin(theta_td), math.cos(theta_td)
        td = PolarState(1.0, theta_td, -yd_td * s + zd_td * c, -yd_td * c - zd_td * s)
        try:
            st = self.stance(td, **ctrl)
        except ArithmeticError:  # overflow / division inside the stance: no valid liftoff
            st = StanceOutcome(Failure.NO_LIFTOFF)
        res = StrideResult(False, st.failure, touchdown=td, liftoff=st.liftoff,
                           toe=(y_toe, z_toe), t_flight_down=t_d, t_stance=st.t_lo, work=st.work)
        if not st.failure and mu is not None:
            if st.forces is None:
                raise ValueError(f"mu: {self.name} does not give its stance forces; the "
                                 "contact check runs for SLIP, TD-SLIP and MD-SLIP")
            if slips(st.forces, st.sample, st.t_lo, ground_slope(terrain, y_toe), mu):
                res.failure = Failure.TOE_SLIP
        if not res.failure and not isinstance(terrain, Flat):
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
