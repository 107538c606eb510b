"""Apex deadbeat planner: a numeric inverse of the apex return map (Sect. 5.2, Fig 13).

At each apex ``w_i`` the planner picks the controls ``u`` so that the predicted next
apex ``F(w_i; u)`` equals the target ``w_d``.  The error it drives to zero is the
relative apex error of eqs 44-45,

    e(u) = ((z1 - z_d)/z_d, (ydot1 - ydot_d)/ydot_d),   residual = |e|.

Unknowns per model (``model.controls`` decides):

* SLIP: ``theta_td`` only - one unknown, two targets, so the plan is the
  least-squares minimiser of |e| (exact only if the target is reachable, e.g.
  same energy for the conservative SLIP).
* TD-SLIP: ``theta_td, alpha`` - a 2x2 root.
* MD-SLIP: ``theta_td, C0, C1`` - one spare degree of freedom, resolved by
  ``spare``:

  - ``"symmetric"`` (default): theta_td is the symmetric-gait angle of the
    *current* apex (t_b = t_theta0, eqs 34-36, measured from the expected
    ground) and (C0, C1) are solved.  The rule is memoryless, the 2x2 system is
    well conditioned (C0 mainly sets the energy, C1 the split between z and
    ydot), and at the target it returns the symmetric periodic gait C0 = C1 = 0.
  - ``"C0=0"``: hold C0 = 0 and solve (theta_td, C1).
  - ``"C1=0"``: hold C1 = 0 and solve (theta_td, C0).  Poorly conditioned:
    theta_td and C0 both mostly change the energy (condition number up to ~18
    at the symmetric gait, against <= 6.5 for (C0, C1)); kept for study.
  - ``"min-change"``: all three unknowns, Gauss-Newton from the warm start
    (the least change of the controls from the previous plan).

  If the chosen rule finds no exact plan, the planner solves all unknowns
  together (``message`` then says "fallback").

A target that is not reached to ``tol`` gives the best feasible plan with
``ok=False``; if no trial stride succeeds at all, ``theta_td`` is nan.

``mode="blind"`` predicts on flat ground at height 0 (the paper's planner);
``mode="terrain"`` predicts on the terrain object given (the true map).

``mu`` (a friction coefficient in [0, 1e3]; None: the paper's bilateral contact): every
predicted stride runs with the unilateral contact check (``models.contact``), so a trial
whose predicted stance needs N < 0 or |T| > mu N fails like any failing stride and only
contact-feasible plans are returned; where none reaches the target, the closest feasible
plan comes back with ``ok=False`` (``message`` names mu).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mdslip_core.analysis.inverse import DEFAULT_BOUNDS, ApexError, solve_inverse
from mdslip_core.engine.terrain import encode_or_none
from mdslip_core.models.bridge import stride_result, supports
from mdslip_core.models.contact import check_mu
from mdslip_core.models.hopper import HopperModel, check_apex
from mdslip_core.models.mdslip import MDSLIP
from mdslip_core.state import Apex, Failure
from mdslip_core.terrain import FLAT, Terrain
from mdslip_core.validate import check_finite, quiet

MODES = ("blind", "terrain")
SPARE_RULES = ("symmetric", "C0=0", "C1=0", "min-change")
SPARE_ITERS = 12  #: secant rounds on the toe's ground (terrain-aware spare rule)
TOL = 1e-8            #: residual below which a plan counts as exact (ok=True)


@dataclass
class Plan:
    """Controls for one stride: ``theta_td`` [rad], ``controls`` (model keywords),
    ``predicted`` next apex (None if the best plan still fails), ``ok`` (target
    reached to ``TOL``), ``residual`` (|e|, see module doc), ``message``."""

    theta_td: float
    controls: dict
    predicted: Apex | None
    ok: bool
    residual: float
    message: str = ""


def _check_apex(name: str, apex: Apex, need_speed: bool) -> Apex:
    """z in [-1e3, 1e3], ydot in [0, 100] ([1e-12, 100] if ``need_speed``), y in
    [-1e6, 1e6] (the apex_map ranges, ValueError naming the field outside)."""
    return check_apex(apex, name, 1e-12 if need_speed else 0.0)


class DeadbeatPlanner:
    """Numeric inverse of ``model.apex_map`` toward ``target`` (see module doc).

    ``bounds`` overrides entries of :data:`DEFAULT_BOUNDS`; ``terrain`` is used
    for prediction only in ``mode="terrain"`` (default flat ground).

    Valid inputs (ValueError naming the field outside): ``model`` a HopperModel;
    ``target`` z in (0, 1e3], ydot in [1e-12, 100], y in [-1e6, 1e6]; ``tol`` in [0, 1];
    ``bounds`` finite lo < hi, theta_td within (-pi/2, pi/2) and controls within the
    model's ``control_bounds``.  :meth:`plan` takes an apex in the apex_map ranges and
    never raises on unreachable targets (``Plan.ok`` False).
    """

    def __init__(self, model, target: Apex, terrain: Terrain | None = None, mode: str = "blind",
                 bounds: dict | None = None, spare: str = "symmetric", tol: float = TOL,
                 mu: float | None = None):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if spare not in SPARE_RULES:
            raise ValueError(f"spare must be one of {SPARE_RULES}, got {spare!r}")
        if not isinstance(model, HopperModel):
            raise ValueError(f"model must be a HopperModel, got {model!r}")
        self.model, self.mode, self.spare = model, mode, spare
        self.target = _check_apex("target", target, need_speed=True)
        if self.target.z <= 0.0:
            raise ValueError(f"target.z must be > 0, got {target.z!r}")
        self.set_terrain(terrain)
        self.tol = check_finite("tol", tol, 0.0, 1.0)
        self.mu = check_mu(mu)
        self.names = ("theta_td",) + tuple(model.controls)
        self.bounds = dict(DEFAULT_BOUNDS)
        for key, val in (bounds or {}).items():
            if key not in self.names:
                raise ValueError(f"bounds key must be one of {self.names}, got {key!r}")
            try:
                lo, hi = val
            except (TypeError, ValueError):
                raise ValueError(f"bounds[{key}] must be (lo, hi), got {val!r}") from None
            rng = ((-math.pi / 2, math.pi / 2) if key == "theta_td"
                   else model.control_bounds.get(key, (-math.inf, math.inf)))
            lo, hi = (check_finite(f"bounds[{key}]", v, *rng) for v in (lo, hi))
            if not lo < hi:
                raise ValueError(f"bounds[{key}] needs lo < hi, got {val!r}")
            self.bounds[key] = (lo, hi)
        self._last: dict | None = None  # warm start: previous plan's unknowns
        self._spare_memo: tuple | None = None  # (apex, spare angle) of the plan in progress
        self._symmetric = MDSLIP(model.k, model.c)

    def set_terrain(self, terrain: Terrain | None):
        """Use ``terrain`` (None: flat) from the next plan on; the warm start is kept, so a
        blind planner's plans do not depend on when a terrain arrives."""
        self.terrain = terrain if terrain is not None else FLAT
        self.predict_terrain = self.terrain if self.mode == "terrain" else FLAT
        code = encode_or_none(self.predict_terrain) if supports(self.model) else None
        self._predict_on = code if code is not None else self.predict_terrain  # engine pair

    # -- prediction ----------------------------------------------------------
    def _observed(self, apex: Apex) -> Apex:
        return apex if self.mode == "terrain" else Apex(apex.z, apex.ydot, 0.0)

    def predict(self, apex: Apex, values: dict, work: bool = True):
        """Predicted stride under the planner's terrain assumption (a StrideResult; its
        work terms only with ``work``)."""
        ctrl = {n: values[n] for n in self.model.controls}
        return stride_result(self.model, self._observed(apex), values["theta_td"],
                             self._predict_on, work, self.mu, **ctrl)

    def error(self, apex: Apex, values: dict) -> np.ndarray | None:
        """Relative apex error e(u) of the prediction, or None if the stride fails."""
        return self._error_of(apex)(values)

    def _error_of(self, apex: Apex) -> ApexError:
        return ApexError(self.model, self._observed(apex), self.target, self._predict_on,
                         self.mu)

    # -- planning ------------------------------------------------------------
    def plan(self, apex: Apex) -> Plan:
        """Controls for the stride starting at ``apex`` (never raises on unreachable targets)."""
        apex = _check_apex("apex", apex, need_speed=False)
        with quiet():
            return self._plan(apex)

    def _plan(self, apex: Apex) -> Plan:
        try:
            return self._plan_once(apex)
        finally:
            self._spare_memo = None  # the spare angle is kept within one plan only

    def _plan_once(self, apex: Apex) -> Plan:
        start = self._initial_guess(apex)
        if start is None:
            return Plan(float("nan"), {n: 0.0 for n in self.model.controls}, None, False,
                        math.inf, "no feasible stride found from this apex")
        free, fixed = self._unknowns(apex, start)
        if fixed and self.error(apex, {**start, **fixed}) is None:  # warm start unusable here
            start = {**start, **{n: 0.0 for n in self.model.controls}, **fixed}
        best = self.solve(apex, start, free, fixed)
        note = ""
        if best[1] > self.tol and len(free) < len(self.names):  # free every unknown, from
            for begin in (best[0], self._scan(apex)):  # the spare rule's plan, then the scan
                alt = self.solve(apex, begin, self.names, {}) if begin else (None, math.inf)
                if alt[1] < best[1]:
                    best = alt
                    note = f" (fallback: spare rule {self.spare!r} failed, all unknowns solved)"
                if best[1] <= self.tol:
                    break
        values, resid = best
        res = self.predict(apex, values, work=False)
        ok = res.ok and resid <= self.tol
        if res.ok:
            self._last = values
        msg = ("target reached" if ok else (
            f"target not reachable exactly; best feasible plan has residual {resid:.3g}"
            if res.ok else f"every trial stride failed ({Failure(res.failure).name})")) + note
        if self.mu is not None:
            msg += f" (contact-feasible plans only, mu = {self.mu:g})"
        return Plan(values["theta_td"], {n: values[n] for n in self.model.controls},
                    res.apex if res.ok else None, ok, resid if res.ok else math.inf, msg)

    def reset(self):
        """Forget the warm start."""
        self._last = None

    def _unknowns(self, apex: Apex, start: dict):
        if not isinstance(self.model, MDSLIP) or self.spare == "min-change":
            return self.names, {}
        if self.spare in ("C0=0", "C1=0"):
            held = self.spare[:2]
            return tuple(n for n in self.names if n != held), {held: 0.0}
        th = self._symmetric_angle(apex)
        lo, hi = self.bounds["theta_td"]
        if not (math.isfinite(th) and lo <= th <= hi):
            return self.names, {}
        return ("C0", "C1"), {"theta_td": th}

    def _symmetric_angle(self, apex: Apex) -> float:
        """The spare rule's angle (:meth:`spare_angle`), nan where there is none; computed
        once per plan (the initial guess and the unknowns both ask for it)."""
        memo = self._spare_memo
        if memo is None or memo[0] is not apex:
            memo = self._spare_memo = (apex, self.spare_angle(apex)[0])
        return memo[1]

    def spare_angle(self, apex: Apex) -> tuple[float, float]:
        """(theta_td, h): the symmetric-gait touchdown angle of ``apex`` (eqs 34-36) above
        the ground height ``h`` where the toe lands (blind mode: flat ground, h = 0).

        Terrain mode solves h = ground(toe(h)) by the secant on h (a plain iteration
        oscillates on mound slopes), the toe landing after the ballistic fall from z to
        h + cos theta (issue 8 D2).  (nan, nan) if there is no symmetric angle or the
        toe's ground does not settle to 1e-9 in :data:`SPARE_ITERS` rounds: the caller
        then frees theta_td."""
        if self.mode == "blind":
            return self._symmetric_over(apex, 0.0), 0.0

        def residual(h):
            th = self._symmetric_over(apex, h)
            if not math.isfinite(th):
                return math.nan, th
            t_fall = math.sqrt(2.0 * max(apex.z - h - math.cos(th), 0.0))
            g = float(self.terrain.height(apex.y + apex.ydot * t_fall + math.sin(th)))
            return g - h, th

        h0 = float(self.terrain.height(apex.y))
        f0, th = residual(h0)
        h1 = h0 + f0
        for _ in range(SPARE_ITERS):
            if not math.isfinite(h1):
                break
            f1, th = residual(h1)
            if not math.isfinite(f1):
                break
            if abs(f1) <= 1e-9:
                return th, h1
            df = f1 - f0
            h0, f0, h1 = h1, f1, (h1 - f1 * (h1 - h0) / df if abs(df) > 1e-15 else h1 + f1)
        return math.nan, math.nan

    def _symmetric_over(self, apex: Apex, h: float) -> float:
        """Symmetric angle of ``apex`` at height z - h above flat ground (nan: none)."""
        if not apex.z - h > 0.0:
            return math.nan
        return self._symmetric.symmetric_theta_td(Apex(apex.z - h, apex.ydot), n_scan=120)

    def _initial_guess(self, apex: Apex) -> dict | None:
        """Warm start if its stride is feasible, else the symmetric angle, else a scan."""
        zero = {n: 0.0 for n in self.model.controls}
        for cand in (self._last, "symmetric"):
            if cand == "symmetric":
                th = self._symmetric_angle(apex)
                cand = {"theta_td": th, **zero} if math.isfinite(th) else None
            if cand is None:
                continue
            cand = {**cand, "theta_td": float(np.clip(cand["theta_td"], *self.bounds["theta_td"]))}
            if self.error(apex, cand) is not None:
                return cand
        return self._scan(apex)

    def _scan(self, apex: Apex) -> dict | None:
        """The best of 25 touchdown angles across the box with the controls at 0 (None:
        every stride fails)."""
        zero = {n: 0.0 for n in self.model.controls}
        best, cost = None, math.inf
        for th in np.linspace(*self.bounds["theta_td"], 25):
            cand = {"theta_td": float(th), **zero}
            e = self.error(apex, cand)
            if e is not None and e @ e < cost:
                best, cost = cand, float(e @ e)
        return best

    def solve(self, apex: Apex, start: dict, free, fixed):
        """Minimise |e(u)| over the unknowns named in ``free`` (others from ``fixed``, then
        ``start``), inside ``bounds``, starting at ``start``; returns (values, |e|)."""
        return solve_inverse(self._error_of(apex), start, free, fixed, self.bounds)


def tracking_errors(apexes, target: Apex) -> dict:
    """P_z, P_ydot, P_a of eqs 44-46 [%] over the given apexes (list of Apex)."""
    z = np.array([a.z for a in apexes], float)
    yd = np.array([a.ydot for a in apexes], float)
    if z.size == 0:
        return {"P_z": math.nan, "P_ydot": math.nan, "P_a": math.nan}
    ez = (z - target.z) / target.z
    ey = (yd - target.ydot) / target.ydot
    return {"P_z": 100 * math.sqrt(np.mean(ez**2)), "P_ydot": 100 * math.sqrt(np.mean(ey**2)),
            "P_a": 100 * math.sqrt(np.mean(ez**2 + ey**2))}


@dataclass
class ClosedLoopRun:
    """Result of :func:`run_closed_loop`: ``apexes[0]`` is the initial apex, ``plans[i]``
    the plan applied from ``apexes[i]``; ``failure`` is the failure of the last stride
    (Failure.NONE if all ``n_strides`` completed)."""

    target: Apex
    apexes: list = field(default_factory=list)
    plans: list = field(default_factory=list)
    failure: Failure = Failure.NONE

    @property
    def ok(self) -> bool:
        return self.failure == Failure.NONE

    @property
    def unconverged(self) -> int:
        """Plans applied although they missed the planner's tolerance (flagged, D3)."""
        return sum(1 for p in self.plans if math.isfinite(p.theta_td) and not p.ok)

    @property
    def errors(self) -> dict:
        """eqs 44-46 over the apexes reached by the controller (apexes[1:])."""
        return tracking_errors(self.apexes[1:], self.target)

    @property
    def P_z(self) -> float:
        return self.errors["P_z"]

    @property
    def P_ydot(self) -> float:
        return self.errors["P_ydot"]

    @property
    def P_a(self) -> float:
        return self.errors["P_a"]

    def as_array(self) -> np.ndarray:
        """Apexes as an (n, 3) array of (z, ydot, y)."""
        return np.array([(a.z, a.ydot, a.y) for a in self.apexes], float).reshape(-1, 3)


def run_closed_loop(model, planner: DeadbeatPlanner, apex0: Apex, n_strides: int,
                    terrain: Terrain | None = None, mu: float | None = None) -> ClosedLoopRun:
    """Fig 13 loop: plan at each apex, simulate the true stride on ``terrain`` (with the
    unilateral contact of friction ``mu`` unless None)."""
    if int(n_strides) != n_strides or n_strides < 0:
        raise ValueError(f"n_strides must be a non-negative integer, got {n_strides!r}")
    terrain = terrain if terrain is not None else FLAT
    run = ClosedLoopRun(planner.target, [apex0])
    apex = apex0
    for _ in range(int(n_strides)):
        plan = planner.plan(apex)
        run.plans.append(plan)
        if not math.isfinite(plan.theta_td):
            run.failure = Failure.INVALID_CONTROL
            break
        res = model.apex_map(apex, plan.theta_td, terrain=terrain, mu=mu, **plan.controls)
        if not res.ok:
            run.failure = Failure(res.failure)
            break
        apex = res.apex
        run.apexes.append(apex)
    return run
