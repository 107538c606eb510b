"""Section 5 campaigns: open loop (Tables 4-6), deadbeat (Table 7, Fig 14), DoA, energy.

Everything is dimensionless (Table 1).  Models are named ``SLIP`` (conservative,
c = 0, as the paper's SLIP), ``TD-SLIP`` and ``MD-SLIP`` (both k = 36, c = 0.96).
Each campaign is a picklable *task* on a chunk of an initial-condition table,
run by :func:`mdslip_core.campaigns.runner.run_chunked`; this module holds the tasks,
the tables they run on and the reductions into the paper's tables.

Failure codes are :class:`mdslip_core.state.Failure` values, plus
:data:`NO_FIXED_POINT` (-1) for an initial condition whose model has no
fixed-point controls (counted as a failure in Tables 4-6).
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from mdslip_core.batch import batch_apex_map
from mdslip_core.models import MDSLIP, PAPER_C, PAPER_K, PAPER_MODELS, paper_model
from mdslip_core.state import Apex, Failure
from mdslip_core.terrain import FLAT, paper_terrain

MODELS = PAPER_MODELS
TERRAINS = tuple(range(1, 8))            #: Tables 4-6
DEADBEAT_TERRAINS = tuple(range(2, 8))   #: Table 7
Z_RANGE, YDOT_RANGE = (1.01, 2.0), (0.032, 3.2)
GAIT_TOL = 1e-4                          #: ||w_i - w_f|| threshold of Table 6
NO_FIXED_POINT = -1
CONTROL_NAMES = ("theta_td", "alpha", "C0", "C1")


# -- building blocks ----------------------------------------------------------
def ic_grid(nz: int = 100, nydot: int = 100, z_range=Z_RANGE, ydot_range=YDOT_RANGE):
    """Flattened (z, ydot) arrays of the paper's linearly spaced IC grid (z major)."""
    for name, n in (("nz", nz), ("nydot", nydot)):
        if int(n) != n or n < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {n!r}")
    zz, yy = np.meshgrid(np.linspace(*z_range, int(nz)), np.linspace(*ydot_range, int(nydot)),
                         indexing="ij")
    return zz.ravel(), yy.ravel()


def apex_step(model, z, ydot, y, theta_td, terr, controls):
    """One stride for arrays of hoppers: (z, ydot, y, failure) via the batch engine.

    Rows with a non-finite input or theta_td outside [-pi/2, pi/2] fail with
    ``Failure.INVALID_CONTROL`` instead of reaching the engine.
    """
    z, ydot, y, theta_td = (np.asarray(a, float) for a in (z, ydot, y, theta_td))
    ctrl = {n: np.asarray(v, float) for n, v in controls.items()}
    ok = np.isfinite(z) & np.isfinite(ydot) & (ydot >= 0) & np.isfinite(y) & \
        np.isfinite(theta_td) & (np.abs(theta_td) <= math.pi / 2)
    for v in ctrl.values():
        ok &= np.isfinite(v)
    out = np.full((3,) + z.shape, np.nan)
    fail = np.full(z.shape, int(Failure.INVALID_CONTROL))
    if ok.any():
        res = batch_apex_map(model, z[ok], ydot[ok], theta_td[ok], terrain=terr, y=y[ok],
                             **{n: v[ok] for n, v in ctrl.items()})
        out[:, ok] = res.z, res.ydot, res.y
        fail[ok] = np.asarray(res.failure).astype(int)
    return out[0], out[1], out[2], fail


def model_controls(model, row_controls: dict) -> dict:
    """The subset of the campaign control columns that ``model`` takes."""
    return {n: row_controls[n] for n in model.controls}


def simulate(model, terr, z, ydot, y, theta_td, controls: dict, n_strides: int):
    """``n_strides`` open-loop strides with fixed controls per hopper.

    Returns final (z, ydot, y) (nan where failed), the failure code and the index
    (1-based) of the failing stride (0 = none).
    """
    z, ydot, y = (np.array(a, float) for a in (z, ydot, y))
    fail = np.zeros(z.shape, int)
    step = np.zeros(z.shape, int)
    alive = np.ones(z.shape, bool)
    for i in range(1, int(n_strides) + 1):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        ctrl = {n: v[idx] for n, v in controls.items()}
        z1, yd1, y1, f = apex_step(model, z[idx], ydot[idx], y[idx], theta_td[idx], terr, ctrl)
        bad = f != 0
        fail[idx[bad]], step[idx[bad]] = f[bad], i
        alive[idx[bad]] = False
        good = idx[~bad]
        z[good], ydot[good], y[good] = z1[~bad], yd1[~bad], y1[~bad]
    z[~alive] = ydot[~alive] = y[~alive] = np.nan
    return z, ydot, y, fail, step


def _groups(chunk: dict, keys=("model", "terrain")):
    """Yield (key values, row indices) for the distinct (model, terrain) pairs of a chunk."""
    cols = np.stack([np.asarray(chunk[k], int) for k in keys], axis=1)
    for key in np.unique(cols, axis=0):
        yield tuple(int(v) for v in key), np.flatnonzero(np.all(cols == key, axis=1))


def _row_controls(chunk: dict, idx) -> dict:
    return {n: np.asarray(chunk[n], float)[idx] for n in CONTROL_NAMES[1:]}


# -- open loop: Tables 4, 5, 6 ------------------------------------------------
def open_loop_task(chunk: dict, k: float = PAPER_K, c: float = PAPER_C, n_rough: int = 1000,
                   n_flat: int = 1000) -> dict:
    """Sect. 5.1 schedule for each row: ``n_rough`` strides on the row's terrain from
    y = 0, then ``n_flat`` on flat ground, with the row's fixed-point controls.

    Rows: ``model`` (index into MODELS), ``terrain`` (1-7), ``z0``, ``ydot0`` and the
    controls ``theta_td``, ``alpha``, ``C0``, ``C1`` (theta_td = nan: no fixed point).
    Returns per row: ``fail1``/``step1`` (failure code and stride of phase 1),
    ``fail2``/``step2`` (phase 2), final apex ``z_f``, ``ydot_f`` and
    ``dist`` = ||w_f - w_i|| (nan if failed).
    """
    n = len(chunk["z0"])
    out = {"fail1": np.zeros(n, int), "step1": np.zeros(n, int), "fail2": np.zeros(n, int),
           "step2": np.zeros(n, int), "z_f": np.full(n, np.nan), "ydot_f": np.full(n, np.nan)}
    for (m, t), idx in _groups(chunk):
        model = paper_model(MODELS[m], k, c)
        th = np.asarray(chunk["theta_td"], float)[idx]
        has = np.isfinite(th)
        out["fail1"][idx[~has]] = NO_FIXED_POINT
        rows = idx[has]
        if rows.size == 0:
            continue
        ctrl = model_controls(model, _row_controls(chunk, rows))
        z0, yd0 = np.asarray(chunk["z0"], float)[rows], np.asarray(chunk["ydot0"], float)[rows]
        z, yd, y, f1, s1 = simulate(model, paper_terrain(t), z0, yd0, np.zeros(rows.size), th[has],
                                    ctrl, n_rough)
        out["fail1"][rows], out["step1"][rows] = f1, s1
        ok = f1 == 0
        ctrl_ok = {n_: v[ok] for n_, v in ctrl.items()}
        z2, yd2, _, f2, s2 = simulate(model, FLAT, z[ok], yd[ok], y[ok], th[has][ok], ctrl_ok,
                                      n_flat)
        sel = rows[ok]
        out["fail2"][sel], out["step2"][sel] = f2, s2
        out["z_f"][sel], out["ydot_f"][sel] = z2, yd2
    out["dist"] = np.hypot(out["z_f"] - np.asarray(chunk["z0"], float),
                           out["ydot_f"] - np.asarray(chunk["ydot0"], float))
    return out


def open_loop_table(controls: dict, terrains=TERRAINS) -> dict:
    """Campaign rows: every (model, terrain, IC) with the IC's fixed-point controls.

    ``controls[model]`` holds arrays ``z0``, ``ydot0``, ``theta_td``, ``alpha``,
    ``C0``, ``C1`` (see :func:`gait_controls_task`).
    """
    parts = []
    for m, name in enumerate(MODELS):
        g = controls[name]
        for t in terrains:
            n = len(g["z0"])
            parts.append({"model": np.full(n, m), "terrain": np.full(n, int(t)),
                          **{col: np.asarray(g[col], float) for col in
                             ("z0", "ydot0") + CONTROL_NAMES}})
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def open_loop_tables(table: dict, res: dict, tol: float = GAIT_TOL) -> dict:
    """Tables 4, 5, 6 [%]: ``{"4": {model: {terrain: pct}}, "5": ..., "6": ...}``."""
    fail1 = res["fail1"] != 0
    fail12 = fail1 | (res["fail2"] != 0)
    gait = ~fail12 & (res["dist"] < tol)
    tables = {"4": {}, "5": {}, "6": {}}
    for m, name in enumerate(MODELS):
        for key in tables:
            tables[key][name] = {}
        for t in np.unique(table["terrain"]):
            sel = (table["model"] == m) & (table["terrain"] == t)
            if not sel.any():
                continue
            for key, flag in (("4", fail1), ("5", fail12), ("6", gait)):
                tables[key][name][int(t)] = 100.0 * float(np.mean(flag[sel]))
    return tables


# -- deadbeat closed loop: Table 7, Fig 14 -------------------------------------
def planner_unknowns(model) -> tuple[str, ...]:
    """Unknowns of the deadbeat inverse: SLIP theta_td, TD-SLIP (theta_td, alpha),
    MD-SLIP (C0, C1) with theta_td the symmetric-gait angle of the current apex (the
    spare-DoF rule "symmetric", default of
    :class:`mdslip_core.analysis.deadbeat.DeadbeatPlanner`)."""
    if isinstance(model, MDSLIP):
        return ("C0", "C1")
    return ("theta_td",) + tuple(model.controls)


def batch_plan(model, z, ydot, y, target, guess: dict, pred_terrain=FLAT, iters: int = 10,
               tol: float = 1e-12, fd_step: float = 1e-7, names=None, fixed=None):
    """Vectorised deadbeat inverse of the apex map: Gauss-Newton with a forward-difference
    Jacobian and per-row step halving, started from ``guess`` (dict of arrays).

    ``target`` = (z_d, ydot_d) arrays.  Minimises |e|,
    e = ((z1 - z_d)/z_d, (ydot1 - ydot_d)/ydot_d), as :class:`deadbeat.DeadbeatPlanner`
    does, over the unknowns ``names`` (default :func:`planner_unknowns`) boxed by
    ``inverse.DEFAULT_BOUNDS``; ``fixed`` holds the other controls (default 0).
    Returns (unknowns dict of arrays, residual |e|; inf where the guess stride fails).
    """
    from mdslip_core.analysis.inverse import DEFAULT_BOUNDS
    names = tuple(names or planner_unknowns(model))
    zd, ydd = (np.asarray(a, float) for a in target)
    lo = np.array([DEFAULT_BOUNDS[n][0] for n in names])
    hi = np.array([DEFAULT_BOUNDS[n][1] for n in names])
    x = np.clip(np.stack([np.asarray(guess[n], float) for n in names], axis=-1), lo, hi)
    prob = _Inverse(model, pred_terrain, z, ydot, y, zd, ydd, names, fixed or {})
    e = prob.error(x, np.arange(x.shape[0]))
    res = np.linalg.norm(e, axis=-1)
    res[~np.isfinite(res)] = np.inf
    active = np.isfinite(res) & (res > tol)
    for _ in range(int(iters)):
        r = np.flatnonzero(active)
        if r.size == 0:
            break
        jac = np.empty((r.size, 2, len(names)))
        for j in range(len(names)):
            xp = x[r].copy()
            h = np.where(xp[:, j] + fd_step < hi[j], fd_step, -fd_step)
            xp[:, j] += h
            jac[:, :, j] = (prob.error(xp, r) - e[r]) / h[:, None]
        moved = _line_search(prob, x, e, res, r, -_lstsq(jac, e[r]), lo, hi)
        active[r] = moved & (res[r] > tol)
    return {n: x[:, j] for j, n in enumerate(names)}, res


class _Inverse:
    """Relative apex error of predicted strides for rows of a planning problem."""

    def __init__(self, model, terr, z, ydot, y, zd, ydd, names, fixed):
        self.model, self.terr, self.names, self.fixed = model, terr, names, fixed
        self.z, self.ydot, self.y, self.zd, self.ydd = z, ydot, y, zd, ydd

    def error(self, x, rows):
        u = {n: x[:, j] for j, n in enumerate(self.names)}
        ctrl = {n: u[n] if n in u else _take(self.fixed.get(n, 0.0), rows)
                for n in self.model.controls}
        th = u["theta_td"] if "theta_td" in u else _take(self.fixed["theta_td"], rows)
        z1, yd1, _, f = apex_step(self.model, self.z[rows], self.ydot[rows], self.y[rows],
                                  th, self.terr, ctrl)
        e = np.stack([(z1 - self.zd[rows]) / self.zd[rows],
                      (yd1 - self.ydd[rows]) / self.ydd[rows]], axis=-1)
        e[f != 0] = np.nan
        return e


def _take(v, rows):
    v = np.asarray(v, float)
    return v[rows] if v.ndim else np.full(len(rows), float(v))


def _lstsq(jac, e):
    """Gauss-Newton steps J^+ e for stacks of small systems (0 where J is unusable)."""
    out = np.zeros((jac.shape[0], jac.shape[2]))
    jt = np.swapaxes(jac, 1, 2)
    a = jt @ jac
    b = (jt @ e[..., None])[..., 0]
    ok = np.all(np.isfinite(a), axis=(1, 2)) & np.all(np.isfinite(b), axis=1)
    ok[ok] = np.abs(np.linalg.det(a[ok])) > 1e-300
    out[ok] = np.linalg.solve(a[ok], b[ok][..., None])[..., 0]
    return out


def _line_search(prob, x, e, res, r, step, lo, hi, halvings: int = 6):
    """Per row, accept the first of step, step/2, ... that lowers |e| (in place).

    Returns a mask over ``r``: True where a step was accepted.
    """
    moved = np.zeros(r.size, bool)
    pending = np.arange(r.size)
    scale = 1.0
    for _ in range(halvings):
        rows = r[pending]
        xt = np.clip(x[rows] + scale * step[pending], lo, hi)
        et = prob.error(xt, rows)
        rt = np.linalg.norm(et, axis=-1)
        better = np.isfinite(rt) & (rt < res[rows])
        acc = rows[better]
        x[acc], e[acc], res[acc] = xt[better], et[better], rt[better]
        moved[pending[better]] = True
        pending = pending[~better]
        if pending.size == 0:
            break
        scale *= 0.5
    return moved


# -- periodic gaits per IC (vectorised fixed points, eq 37; eq 43) ---------------
FP_RTOL = 1e-9      #: max relative apex error |e| accepted as a fixed point
#: start-angle scan for the fixed-point solves [rad] (fine at small angles: slow gaits)
THETA_SCAN = np.concatenate([[0.004, 0.008, 0.015, 0.025, 0.035], np.linspace(0.05, 1.3, 26)])


def apex_jacobian(model, z, ydot, theta_td, controls: dict, h: float = 1e-6):
    """Central-difference Jacobian d(z1, ydot1)/d(z, ydot) of the flat-ground map (eq 39),
    shape (n, 2, 2); nan where a perturbed stride fails."""
    jac = np.full((len(z), 2, 2), np.nan)
    for j, (dz, dyd) in enumerate(((h, 0.0), (0.0, h))):
        zp, ydp, _, fp = apex_step(model, z + dz, ydot + dyd, 0 * z, theta_td, FLAT, controls)
        zm, ydm, _, fm = apex_step(model, z - dz, ydot - dyd, 0 * z, theta_td, FLAT, controls)
        col = np.stack([zp - zm, ydp - ydm], axis=-1) / (2 * h)
        col[(fp != 0) | (fm != 0)] = np.nan
        jac[:, :, j] = col
    return jac


def spectral_radius(jac):
    """max |lambda| of stacks of 2x2 matrices (nan where not finite)."""
    out = np.full(jac.shape[0], np.nan)
    ok = np.all(np.isfinite(jac), axis=(1, 2))
    if ok.any():
        out[ok] = np.abs(np.linalg.eigvals(jac[ok])).max(axis=1)
    return out


def _best_scan(model, z, ydot, fixed: dict, target=None, y=None, terr=FLAT):
    """Per row, the scan angle whose stride lands closest (|e|) to ``target``
    (default: its own apex) with the other controls ``fixed`` (default 0)."""
    zd, ydd = (z, ydot) if target is None else target
    y = 0 * z if y is None else y
    best, cost = np.full(len(z), np.nan), np.full(len(z), np.inf)
    ctrl = {n: _full(fixed.get(n, 0.0), len(z)) for n in model.controls}
    for th in THETA_SCAN:
        z1, yd1, _, f = apex_step(model, z, ydot, y, np.full(len(z), th), terr, ctrl)
        e = np.hypot((z1 - zd) / zd, (yd1 - ydd) / ydd)
        better = (f == 0) & (e < cost)
        best[better], cost[better] = th, e[better]
    return best


def _full(v, n):
    v = np.asarray(v, float)
    return v.copy() if v.ndim else np.full(n, float(v))


def solve_gait(model, z, ydot, names, guess: dict, fixed: dict | None = None):
    """Fixed points F(w) = w on flat ground for every row: unknowns ``names`` from
    ``guess``; returns (unknowns, relative residual |e|)."""
    return batch_plan(model, z, ydot, 0 * z, (z, ydot), guess, FLAT, iters=30,
                      names=names, fixed=fixed)


def _alpha_guess(model, z, ydot, theta):
    """TD-SLIP alpha replacing the passive stance's energy loss (hip work ~ alpha sweep)."""
    z1, yd1, _, f = apex_step(model, z, ydot, 0 * z, theta, FLAT, {"alpha": 0 * z})
    loss = (z + 0.5 * ydot**2) - (z1 + 0.5 * yd1**2)
    guess = np.clip(2.0 * loss / np.maximum(2.0 * theta, 1e-3), -5.0, 5.0)
    return np.where(f == 0, guess, 0.0)


def gait_controls(name: str, z, ydot, k: float = PAPER_K, c: float = PAPER_C) -> dict:
    """Fixed-point controls making each apex (z, ydot) a periodic gait of model ``name``.

    SLIP (c = 0): theta_td.  TD-SLIP: (theta_td, alpha).  MD-SLIP: the eq 43 gait
    (:func:`mdslip_eq43`).  Returns arrays ``theta_td``, ``alpha``, ``C0``, ``C1``,
    ``residual`` (relative |F(w) - w|) and ``rho`` (max |lambda|, eq 38-39);
    ``theta_td`` is nan where no fixed point was found (|e| > FP_RTOL).
    """
    z, ydot = np.asarray(z, float), np.asarray(ydot, float)
    model = paper_model(name, k, c)
    zero = np.zeros_like(z)
    out = {"alpha": zero.copy(), "C0": zero.copy(), "C1": zero.copy()}
    if name == "MD-SLIP":
        out.update(mdslip_eq43(model, z, ydot))
    else:
        th0 = _best_scan(model, z, ydot, {})
        names = ("theta_td",) + tuple(model.controls)
        guess = {"theta_td": th0}
        if name == "TD-SLIP":
            guess["alpha"] = _alpha_guess(model, z, ydot, np.where(np.isfinite(th0), th0, 0.5))
        u, res = solve_gait(model, z, ydot, names, guess)
        out.update(u)
        out["residual"] = res
    bad = ~(out["residual"] <= FP_RTOL)
    out["theta_td"] = np.where(bad, np.nan, out["theta_td"])
    if "rho" not in out:
        ctrl = {n: out[n] for n in model.controls}
        out["rho"] = spectral_radius(apex_jacobian(model, z, ydot, out["theta_td"], ctrl))
    return out


#: eq 43 search: touchdown-angle offsets from the symmetric gait [rad]
EQ43_OFFSETS = np.arange(0.0, 0.3501, 0.025)


def mdslip_eq43(model, z, ydot, refine: int = 3) -> dict:
    """MD-SLIP gait minimising max|lambda| (eq 43) along each apex's fixed-point family.

    The family is parameterised by theta_td = theta_sym + delta; for each delta the
    fixed-point condition is solved for (C0, C1) (continuation from the symmetric
    gait C0 = C1 = 0), max|lambda| is taken from the central-difference Jacobian, the
    best delta on :data:`EQ43_OFFSETS` is refined by ``refine`` halvings of a
    pattern search.  Rows without a symmetric gait get theta_td = nan.
    """
    n = len(z)
    th0 = _best_scan(model, z, ydot, {"C0": 0.0, "C1": 0.0})
    u, res = solve_gait(model, z, ydot, ("theta_td",), {"theta_td": th0}, {"C0": 0.0, "C1": 0.0})
    sym = np.where(res <= FP_RTOL, u["theta_td"], np.nan)
    ok = np.isfinite(sym)
    best = {"theta_td": sym.copy(), "C0": np.zeros(n), "C1": np.zeros(n),
            "residual": np.where(ok, res, np.inf), "rho": np.full(n, np.inf), "delta": np.zeros(n)}
    best["rho"][ok] = spectral_radius(apex_jacobian(model, z[ok], ydot[ok], sym[ok],
                                                    {"C0": np.zeros(ok.sum()),
                                                     "C1": np.zeros(ok.sum())}))
    warm = {"C0": np.zeros(n), "C1": np.zeros(n)}
    for d in EQ43_OFFSETS[1:]:
        cand = _family_point(model, z, ydot, sym, np.full(n, d), warm)
        _keep_better(best, cand, np.full(n, d))
        good = cand["residual"] <= FP_RTOL
        for key in warm:
            warm[key] = np.where(good, cand[key], warm[key])
    step = 0.5 * (EQ43_OFFSETS[1] - EQ43_OFFSETS[0])
    for _ in range(int(refine)):
        centre = best["delta"].copy()
        for sign in (-1.0, 1.0):
            d = np.maximum(centre + sign * step, 0.0)
            cand = _family_point(model, z, ydot, sym, d, {"C0": best["C0"], "C1": best["C1"]})
            _keep_better(best, cand, d)
        step *= 0.5
    best.pop("delta")
    return best


def _family_point(model, z, ydot, sym, delta, warm):
    """Fixed point with theta_td = sym + delta: solve (C0, C1); max|lambda| there."""
    n = len(z)
    out = {"theta_td": sym + delta, "C0": np.full(n, np.nan), "C1": np.full(n, np.nan),
           "residual": np.full(n, np.inf), "rho": np.full(n, np.nan)}
    r = np.flatnonzero(np.isfinite(sym))
    if r.size == 0:
        return out
    th = out["theta_td"][r]
    v, res = solve_gait(model, z[r], ydot[r], ("C0", "C1"),
                        {"C0": warm["C0"][r], "C1": warm["C1"][r]}, {"theta_td": th})
    out["C0"][r], out["C1"][r], out["residual"][r] = v["C0"], v["C1"], res
    g = r[res <= FP_RTOL]
    if g.size:
        out["rho"][g] = spectral_radius(apex_jacobian(model, z[g], ydot[g], out["theta_td"][g],
                                                      {"C0": out["C0"][g], "C1": out["C1"][g]}))
    return out


def _keep_better(best, cand, delta):
    """Replace rows of ``best`` where ``cand`` is a fixed point with a smaller max|lambda|."""
    better = (cand["residual"] <= FP_RTOL) & (cand["rho"] < best["rho"])
    for key in ("theta_td", "C0", "C1", "residual", "rho"):
        best[key] = np.where(better, cand[key], best[key])
    best["delta"] = np.where(better, delta, best["delta"])


def gait_controls_task(chunk: dict, k: float = PAPER_K, c: float = PAPER_C) -> dict:
    """Chunk task: :func:`gait_controls` for rows ``model`` (index), ``z0``, ``ydot0``."""
    n = len(chunk["z0"])
    keys = ("theta_td", "alpha", "C0", "C1", "residual", "rho")
    out = {key: np.full(n, np.nan) for key in keys}
    models = np.asarray(chunk["model"], int)
    for m in np.unique(models):
        idx = np.flatnonzero(models == m)
        g = gait_controls(MODELS[m], np.asarray(chunk["z0"], float)[idx],
                          np.asarray(chunk["ydot0"], float)[idx], k, c)
        for key in keys:
            out[key][idx] = g[key]
    return out


# -- deadbeat closed loop (Sect. 5.2) -------------------------------------------
PLANNER_MODES = ("blind", "terrain")


def closed_loop(model, terr, z0, ydot0, target, n_strides: int, mode: str = "blind"):
    """Fig 13 loop for arrays of hoppers: plan with :func:`batch_plan`, step the true map.

    ``mode="blind"`` plans on flat ground at height 0 from (z, ydot, y = 0) as the
    paper's planner; ``"terrain"`` plans on ``terr`` itself at the true y.  Returns
    a dict: apex arrays ``z``, ``ydot``, ``y`` of shape (n, n_strides + 1) (column 0
    the start, nan after a failure), the applied controls ``u_<name>`` (n, n_strides),
    ``failure`` and ``plan_residual`` (largest |e| of the plans).
    """
    if mode not in PLANNER_MODES:
        raise ValueError(f"mode must be one of {PLANNER_MODES}, got {mode!r}")
    n, steps = len(z0), int(n_strides)
    zd, ydd = (np.asarray(a, float) * np.ones(n) for a in target)
    hist = {key: np.full((n, steps + 1), np.nan) for key in ("z", "ydot", "y")}
    hist["z"][:, 0], hist["ydot"][:, 0], hist["y"][:, 0] = z0, ydot0, 0.0
    names = ("theta_td",) + tuple(model.controls)
    plans = {nm: np.full((n, steps), np.nan) for nm in names}
    fail, worst = np.zeros(n, int), np.zeros(n)
    pred = terr if mode == "terrain" else FLAT
    prev = None
    for i in range(steps):
        a = np.flatnonzero(fail == 0)
        if a.size == 0:
            break
        z, yd, y = (hist[key][a, i] for key in ("z", "ydot", "y"))
        y_pred = y if mode == "terrain" else 0 * y
        warm = None if prev is None else {nm: v[a] for nm, v in prev.items()}
        u, res = plan_stride(model, z, yd, y_pred, (zd[a], ydd[a]), pred, warm)
        worst[a] = np.maximum(worst[a], res)
        z1, yd1, y1, f = apex_step(model, z, yd, y, u["theta_td"], terr,
                                   {nm: u[nm] for nm in model.controls})
        f[~np.isfinite(res) & (f == 0)] = Failure.INVALID_CONTROL
        fail[a] = f
        for key, v in (("z", z1), ("ydot", yd1), ("y", y1)):
            hist[key][a, i + 1] = np.where(f == 0, v, np.nan)
        for nm in names:
            plans[nm][a, i] = u[nm]
        prev = {nm: v[:, i] for nm, v in plans.items()}
    return {**hist, **{f"u_{nm}": v for nm, v in plans.items()}, "failure": fail,
            "plan_residual": worst}


def plan_stride(model, z, ydot, y, target, pred_terrain=FLAT, warm: dict | None = None):
    """Deadbeat plan of one stride for arrays of apexes: all controls (theta_td first)
    and the residual |e| (inf: no feasible stride).  ``warm`` = previous plan."""
    n = len(z)
    fixed = {}
    if isinstance(model, MDSLIP):  # spare DoF: symmetric angle of the apex over its ground
        h = pred_terrain.height(y) if pred_terrain is not FLAT else 0.0
        fixed["theta_td"] = symmetric_angle(model, z - h, ydot,
                                            None if warm is None else warm["theta_td"])
    names = planner_unknowns(model)
    guess = {nm: np.zeros(n) for nm in names}
    if warm is not None:
        guess = {nm: warm[nm] for nm in names}
    elif "theta_td" in names:
        guess = _plan_guess(model, z, ydot, y, target, pred_terrain)
    u, res = batch_plan(model, z, ydot, y, target, guess, pred_terrain, names=names, fixed=fixed)
    lost = ~np.isfinite(res)
    if lost.any() and "theta_td" in names and warm is not None:  # warm start failed: rescan
        g = _plan_guess(model, z[lost], ydot[lost], y[lost],
                        tuple(t[lost] for t in target), pred_terrain)
        u2, res2 = batch_plan(model, z[lost], ydot[lost], y[lost],
                              tuple(t[lost] for t in target), g, pred_terrain)
        for nm in names:
            u[nm][lost] = u2[nm]
        res[lost] = res2
    out = {**{nm: np.zeros(n) for nm in model.controls}, **fixed, **u}
    return {nm: out[nm] for nm in ("theta_td",) + tuple(model.controls)}, res


def symmetric_angle(model, z, ydot, guess=None):
    """Symmetric-gait touchdown angle (C0 = C1 = 0 fixed point, eqs 34-36) of each apex
    (z measured from its ground); the best scanned angle where the solve fails."""
    zero = {"C0": 0.0, "C1": 0.0}
    if guess is None or not np.all(np.isfinite(guess)):
        guess = _best_scan(model, z, ydot, zero)
    guess = np.where(np.isfinite(guess), guess, 0.3)
    u, res = solve_gait(model, z, ydot, ("theta_td",), {"theta_td": guess}, zero)
    return u["theta_td"]


def _plan_guess(model, z, ydot, y, target, terr):
    """Start for a first plan: best scanned angle toward the target, controls 0
    (TD-SLIP: alpha replacing the passive damping loss)."""
    th = _best_scan(model, z, ydot, {}, target, y, terr)
    th = np.where(np.isfinite(th), th, 0.3)
    guess = {"theta_td": th, **{nm: np.zeros(len(z)) for nm in model.controls}}
    if "alpha" in guess:
        guess["alpha"] = _alpha_guess(model, z, ydot, th)
    return {nm: guess[nm] for nm in planner_unknowns(model)}


def tracking_errors_rows(z, ydot, zd, ydd) -> dict:
    """Eqs 44-46 [%] per row of apex arrays (n, m) against targets (n,), over the
    finite entries of each row (nan where a row has none)."""
    ez = (np.asarray(z, float) - np.asarray(zd, float)[:, None]) / np.asarray(zd, float)[:, None]
    ey = (np.asarray(ydot, float) - np.asarray(ydd, float)[:, None]) / \
        np.asarray(ydd, float)[:, None]
    with warnings.catch_warnings():  # rows without any apex give nan, by design
        warnings.simplefilter("ignore", RuntimeWarning)
        mz, my = np.nanmean(ez**2, axis=1), np.nanmean(ey**2, axis=1)
    return {"P_z": 100 * np.sqrt(mz), "P_ydot": 100 * np.sqrt(my), "P_a": 100 * np.sqrt(mz + my)}


def deadbeat_task(chunk: dict, k: float = PAPER_K, c: float = PAPER_C, n_strides: int = 10,
                  mode: str = "blind") -> dict:
    """Chunk task of Table 7: rows ``model``, ``terrain``, start ``z0``, ``ydot0`` and
    target ``zd``, ``ydd``.  Returns P_z, P_ydot, P_a (over apexes 1..n), failure,
    strides completed and the worst plan residual per row."""
    n = len(chunk["z0"])
    out = {key: np.full(n, np.nan) for key in ("P_z", "P_ydot", "P_a", "plan_residual")}
    out["failure"], out["strides"] = np.zeros(n, int), np.zeros(n, int)
    for (m, t), idx in _groups(chunk):
        model = paper_model(MODELS[m], k, c)
        col = {key: np.asarray(chunk[key], float)[idx] for key in ("z0", "ydot0", "zd", "ydd")}
        run = closed_loop(model, paper_terrain(t), col["z0"], col["ydot0"],
                          (col["zd"], col["ydd"]), n_strides, mode)
        err = tracking_errors_rows(run["z"][:, 1:], run["ydot"][:, 1:], col["zd"], col["ydd"])
        for key in ("P_z", "P_ydot", "P_a"):
            out[key][idx] = err[key]
        out["failure"][idx] = run["failure"]
        out["strides"][idx] = np.isfinite(run["z"][:, 1:]).sum(axis=1)
        out["plan_residual"][idx] = run["plan_residual"]
    return out


def deadbeat_table(z0, ydot0, terrains=DEADBEAT_TERRAINS, target=None) -> dict:
    """Rows of the Table 7 campaign; the target of each IC is the IC itself unless a
    fixed ``target`` (z_d, ydot_d) is given."""
    parts = []
    for m in range(len(MODELS)):
        for t in terrains:
            zd = z0 if target is None else np.full(len(z0), float(target[0]))
            ydd = ydot0 if target is None else np.full(len(z0), float(target[1]))
            parts.append({"model": np.full(len(z0), m), "terrain": np.full(len(z0), int(t)),
                          "z0": np.asarray(z0, float), "ydot0": np.asarray(ydot0, float),
                          "zd": np.asarray(zd, float), "ydd": np.asarray(ydd, float)})
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def deadbeat_summary(table: dict, res: dict) -> dict:
    """Table 7: {model: {terrain: {P_z: (mean, std), ..., "failed": pct}}} over the
    runs that completed every stride."""
    out = {}
    for m, name in enumerate(MODELS):
        out[name] = {}
        for t in np.unique(table["terrain"]):
            sel = (table["model"] == m) & (table["terrain"] == t)
            done = sel & (res["failure"] == 0)
            cell = {"failed": 100.0 * float(np.mean(res["failure"][sel] != 0)),
                    "n": int(done.sum())}
            for key in ("P_z", "P_ydot", "P_a"):
                v = res[key][done]
                cell[key] = (float(np.mean(v)), float(np.std(v))) if v.size else (np.nan, np.nan)
            out[name][int(t)] = cell
    return out


# -- beyond the paper: domain of attraction, energy ------------------------------
DOA_GAIT = (1.5, 3.0)   #: DoA gait apex (z*, ydot*): TD-SLIP, MD-SLIP stable, SLIP neutral


def doa_task(chunk: dict, model_name: str, gait: dict, k: float = PAPER_K, c: float = PAPER_C,
             n_strides: int = 200, tol: float = GAIT_TOL) -> dict:
    """Chunk task: open-loop strides on flat ground from apexes ``z0``, ``ydot0`` with the
    fixed controls of ``gait`` (scalars ``z``, ``ydot``, ``theta_td``, ``alpha``, ``C0``,
    ``C1``).  Returns ``survived`` (no failure), ``converged`` (||w_n - w*|| < tol),
    ``dist`` and the failure code."""
    model = paper_model(model_name, k, c)
    z0, yd0 = np.asarray(chunk["z0"], float), np.asarray(chunk["ydot0"], float)
    n = len(z0)
    ctrl = {nm: np.full(n, float(gait[nm])) for nm in model.controls}
    z, yd, _, fail, _ = simulate(model, FLAT, z0, yd0, np.zeros(n), np.full(n, gait["theta_td"]),
                                 ctrl, n_strides)
    dist = np.hypot(z - gait["z"], yd - gait["ydot"])
    return {"survived": fail == 0, "converged": (fail == 0) & (dist < tol), "dist": dist,
            "failure": fail}


def gait_at(model_name: str, apex=DOA_GAIT, k: float = PAPER_K, c: float = PAPER_C) -> dict:
    """The campaign gait of ``model_name`` through one apex, as scalars (see doa_task)."""
    g = gait_controls(model_name, np.array([apex[0]]), np.array([apex[1]]), k, c)
    if not np.isfinite(g["theta_td"][0]):
        raise ValueError(f"{model_name} has no periodic gait through apex {tuple(apex)}")
    return {"z": float(apex[0]), "ydot": float(apex[1]),
            **{key: float(g[key][0]) for key in CONTROL_NAMES + ("rho",)}}


def energy_task(chunk: dict, k: float = PAPER_K, c: float = PAPER_C) -> dict:
    """Chunk task: work terms of one stride of each row's periodic gait on flat ground.

    Rows: ``model``, ``z0``, ``ydot0`` and the gait controls.  Returns ``leg``, ``hip``,
    ``damping``, ``unload``, ``positive`` (work per stride, m g r0), ``stride`` (distance
    travelled, r0), ``cot`` = positive / stride (cost of transport, W / (m g d)) and
    ``balance`` = leg + hip - damping - unload - (E_next - E), zero up to rounding.
    """
    n = len(chunk["z0"])
    keys = ("leg", "hip", "damping", "unload", "positive", "stride", "cot", "balance")
    out = {key: np.full(n, np.nan) for key in keys}
    models = np.asarray(chunk["model"], int)
    for m in np.unique(models):
        model = paper_model(MODELS[m], k, c)
        idx = np.flatnonzero((models == m) & np.isfinite(np.asarray(chunk["theta_td"], float)))
        if idx.size == 0:
            continue
        col = {key: np.asarray(chunk[key], float)[idx] for key in ("z0", "ydot0") + CONTROL_NAMES}
        res = batch_apex_map(model, col["z0"], col["ydot0"], col["theta_td"], work=True,
                             **{nm: col[nm] for nm in model.controls})
        good = res.failure == 0
        for key in ("leg", "hip", "damping", "unload", "positive"):
            out[key][idx[good]] = np.asarray(res.work[key])[good]
        out["stride"][idx[good]] = res.y[good]
        gain = (res.z + 0.5 * res.ydot**2) - (col["z0"] + 0.5 * col["ydot0"]**2)
        out["balance"][idx[good]] = gain[good]
    out["balance"] = out["leg"] + out["hip"] - out["damping"] - out["unload"] - out["balance"]
    out["cot"] = out["positive"] / out["stride"]
    return out


# -- Fig 14 ------------------------------------------------------------------
FIG14 = {"terrain": 3, "target": (1.5, 3.2), "strides": 5}  #: the paper's Fig 14 run


def fig14_paths(k, c) -> dict:
    """Fig 14 data: blind deadbeat runs of the three models on terrain 3 toward
    (z, ydot) = (1.5, 3.2) from that apex, with the body paths of each stride."""
    out = {}
    terr = paper_terrain(FIG14["terrain"])
    zd, ydd = FIG14["target"]
    for name in MODELS:
        model = paper_model(name, k, c)
        run = closed_loop(model, terr, np.array([zd]), np.array([ydd]),
                             (np.array([zd]), np.array([ydd])), FIG14["strides"], "blind")
        ys, zs = [], []
        for i in range(FIG14["strides"]):
            if not np.isfinite(run["z"][0, i + 1]):
                break
            apex = Apex(run["z"][0, i], run["ydot"][0, i], run["y"][0, i])
            ctrl = {nm: float(run[f"u_{nm}"][0, i]) for nm in model.controls}
            th = float(run["u_theta_td"][0, i])
            res = model.apex_map(apex, th, terrain=terr, trajectory=True, **ctrl)
            ys.append(res.trajectory["y"])
            zs.append(res.trajectory["z"])
        key = name.replace("-", "")
        out[f"{key}_apex"] = np.stack([run["y"][0], run["z"][0], run["ydot"][0]])
        out[f"{key}_path"] = np.stack([np.concatenate(ys), np.concatenate(zs)]) if ys \
            else np.zeros((2, 0))
    return out
