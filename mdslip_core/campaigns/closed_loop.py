"""Deadbeat closed loop over many hoppers (Sect. 5.2, Fig 13) and Table 7 (eqs 44-46)."""
from __future__ import annotations

import warnings

import numpy as np

from mdslip_core.campaigns.batch_inverse import batch_plan, planner_unknowns
from mdslip_core.campaigns.common import (
    DEADBEAT_TERRAINS,
    MODELS,
    _groups,
    apex_step,
    campaign_terrain,
)
from mdslip_core.campaigns.gaits import FP_RTOL, _alpha_guess, _best_scan, solve_gait
from mdslip_core.models import MDSLIP, PAPER_C, PAPER_K, paper_model
from mdslip_core.state import Apex, Failure
from mdslip_core.terrain import FLAT, paper_terrain

PLANNER_MODES = ("blind", "terrain")
PLAN_TOL = 1e-6    #: max relative apex error |e| of a converged plan (its own prediction)
SPARE_ITERS = 12   #: toe-ground (secant) iterations of the terrain-aware symmetric spare rule


def closed_loop(model, terr, z0, ydot0, target, n_strides: int, mode: str = "blind"):
    """Fig 13 loop for arrays of hoppers: plan with :func:`batch_plan`, step the true map.

    ``mode="blind"`` plans on flat ground at height 0 from (z, ydot, y = 0) as the
    paper's planner; ``"terrain"`` plans on ``terr`` itself at the true y.  Returns
    a dict: apex arrays ``z``, ``ydot``, ``y`` of shape (n, n_strides + 1) (column 0
    the start, nan after a failure), the applied controls ``u_<name>`` (n, n_strides),
    ``failure``, ``plan_residual`` (largest |e| of the plans) and ``unconverged`` (strides
    whose plan missed :data:`PLAN_TOL` of its own prediction; such a plan is the best the
    solver found and is applied, but the run is flagged).  A plan with no feasible stride
    at all (residual inf) is not applied: the run fails with ``INVALID_CONTROL``.
    """
    if mode not in PLANNER_MODES:
        raise ValueError(f"mode must be one of {PLANNER_MODES}, got {mode!r}")
    n, steps = len(z0), int(n_strides)
    zd, ydd = (np.asarray(a, float) * np.ones(n) for a in target)
    hist = {key: np.full((n, steps + 1), np.nan) for key in ("z", "ydot", "y")}
    hist["z"][:, 0], hist["ydot"][:, 0], hist["y"][:, 0] = z0, ydot0, 0.0
    names = ("theta_td",) + tuple(model.controls)
    plans = {nm: np.full((n, steps), np.nan) for nm in names}
    fail, worst, unconv = np.zeros(n, int), np.zeros(n), np.zeros(n, int)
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
        unconv[a] += np.isfinite(res) & (res > PLAN_TOL)  # applied, but flagged (D3)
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
            "plan_residual": worst, "unconverged": unconv}


def plan_stride(model, z, ydot, y, target, pred_terrain=FLAT, warm: dict | None = None):
    """Deadbeat plan of one stride for arrays of apexes: all controls (theta_td first)
    and the residual |e| (inf: no feasible stride).  ``warm`` = previous plan."""
    n = len(z)
    fixed = {}
    sym_ok = np.ones(n, bool)
    if isinstance(model, MDSLIP):  # spare DoF: symmetric angle over the ground at the toe
        fixed["theta_td"], sym_ok = symmetric_angle(
            model, z, ydot, None if warm is None else warm["theta_td"], pred_terrain, y)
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
    out = {nm: np.array(out[nm], float) for nm in ("theta_td",) + tuple(model.controls)}
    if isinstance(model, MDSLIP):  # spare rule failed: free theta_td (issue 8 D2)
        bad = np.flatnonzero(~sym_ok | ~(res <= PLAN_TOL))
        if bad.size:
            _global_fallback(model, z, ydot, y, target, pred_terrain, out, res, bad)
    return out, res


def _global_fallback(model, z, ydot, y, target, terr, out, res, rows):
    """MD-SLIP plan over (theta_td, C0, C1) together (minimum-norm Gauss-Newton) for
    ``rows``, from the spare-rule plan and from the best scanned angle; replaces rows
    of ``out``/``res`` (in place) where it lowers the residual."""
    names = ("theta_td", "C0", "C1")
    tgt = tuple(np.asarray(t, float)[rows] for t in target)
    zr, ydr, yr = z[rows], ydot[rows], y[rows]
    starts = [{nm: np.where(np.isfinite(out[nm][rows]), out[nm][rows], 0.0) for nm in names}]
    th = _best_scan(model, zr, ydr, {"C0": 0.0, "C1": 0.0}, tgt, yr, terr)
    starts.append({"theta_td": np.where(np.isfinite(th), th, 0.5), "C0": 0 * zr, "C1": 0 * zr})
    for g in starts:
        g["theta_td"] = np.where(np.isfinite(g["theta_td"]), g["theta_td"], 0.5)
        u, r2 = batch_plan(model, zr, ydr, yr, tgt, g, terr, iters=20, names=names)
        better = r2 < np.where(np.isfinite(res[rows]), res[rows], np.inf)
        for nm in names:
            out[nm][rows[better]] = u[nm][better]
        res[rows[better]] = r2[better]


def symmetric_angle(model, z, ydot, guess=None, terrain=FLAT, y=None, return_ground=False):
    """Symmetric-gait touchdown angle (C0 = C1 = 0 fixed point, eqs 34-36) of each apex,
    with z measured from the ground **where the toe lands** (on ``terrain`` from world
    position ``y``; iterated: toe position -> ground height -> angle).

    Returns ``(theta_td, converged)``: ``converged`` is False where the symmetric solve
    (least squares, then the exact root ``MDSLIP.symmetric_theta_td``) misses FP_RTOL or
    the toe-ground iteration has not settled to 1e-9; those angles are the last iterate
    and must not be trusted (issue 8 D2).  ``return_ground=True`` also returns the
    ground height under the toe that the angle assumes.
    """
    z, ydot = np.asarray(z, float), np.asarray(ydot, float)
    n = len(z)
    y = np.zeros(n) if y is None else np.asarray(y, float)
    th = None if guess is None else np.asarray(guess, float)
    if terrain is FLAT:
        th, ok = _symmetric_rel(model, z, ydot, th)
        return (th, ok, np.zeros(n)) if return_ground else (th, ok)

    def residual(h, th):  # ground under the toe minus the assumed ground, and the angle
        th, ok = _symmetric_rel(model, z - h, ydot, th)
        t_fall = np.sqrt(2.0 * np.maximum(z - h - np.cos(th), 0.0))
        g = terrain.height(y + ydot * t_fall + np.sin(th))
        return np.where(ok & np.isfinite(g), g - h, np.nan), th, ok

    h0 = terrain.height(y)
    f0, th, ok = residual(h0, th)
    h1 = h0 + np.where(np.isfinite(f0), f0, 0.0)
    for _ in range(SPARE_ITERS):  # secant on the toe's ground height (plain iteration
        f1, th, ok = residual(h1, th)   # oscillates on mound slopes)
        done = np.abs(f1) <= 1e-9
        if np.all(done | ~np.isfinite(f1)):
            break
        df = f1 - f0
        sec = np.where(np.isfinite(df) & (np.abs(df) > 1e-15),
                       h1 - f1 * (h1 - h0) / np.where(df == 0, 1.0, df), h1 + f1)
        h0, f0 = h1, f1
        h1 = np.where(done | ~np.isfinite(f1), h1, sec)
    ok = ok & (np.abs(f1) <= 1e-9)
    return (th, ok, h1) if return_ground else (th, ok)


def _symmetric_rel(model, zrel, ydot, guess):
    """Symmetric angle for apex heights ``zrel`` above flat ground: least squares from
    ``guess`` (or the scan), then the exact root where that misses FP_RTOL."""
    zero = {"C0": 0.0, "C1": 0.0}
    if guess is None or not np.all(np.isfinite(guess)):
        guess = _best_scan(model, zrel, ydot, zero)
    guess = np.where(np.isfinite(guess), guess, 0.3)
    u, res = solve_gait(model, zrel, ydot, ("theta_td",), {"theta_td": guess}, zero)
    th = np.array(u["theta_td"], float)
    ok = res <= FP_RTOL
    for i in np.flatnonzero(~ok):
        if zrel[i] > 0 and ydot[i] > 0:
            t = model.symmetric_theta_td(Apex(float(zrel[i]), float(ydot[i])))
            if np.isfinite(t):
                z1, yd1, _, f = apex_step(model, zrel[i:i + 1], ydot[i:i + 1], np.zeros(1),
                                          np.array([t]), FLAT, {"C0": np.zeros(1),
                                                                "C1": np.zeros(1)})
                e = np.hypot(z1 / zrel[i] - 1, yd1 / ydot[i] - 1)[0]
                if f[0] == 0 and e <= FP_RTOL:
                    th[i], ok[i] = t, True
    return th, ok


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
                  mode: str = "blind", family_seed: int = 0) -> dict:
    """Chunk task of Table 7: rows ``model``, ``terrain``, start ``z0``, ``ydot0`` and
    target ``zd``, ``ydd``.  Returns P_z, P_ydot, P_a (over apexes 1..n), failure,
    strides completed and the worst plan residual per row."""
    n = len(chunk["z0"])
    out = {key: np.full(n, np.nan) for key in ("P_z", "P_ydot", "P_a", "plan_residual")}
    out["failure"], out["strides"] = np.zeros(n, int), np.zeros(n, int)
    out["unconverged"] = np.zeros(n, int)
    fam = "realization" in chunk  # issue 9 terrain family (-1 = the fixed paper terrain)
    for key, idx in _groups(chunk):
        m, t = key[:2]
        terr = campaign_terrain(t, key[2], family_seed) if fam else paper_terrain(t)
        model = paper_model(MODELS[m], k, c)
        col = {key: np.asarray(chunk[key], float)[idx] for key in ("z0", "ydot0", "zd", "ydd")}
        run = closed_loop(model, terr, col["z0"], col["ydot0"],
                          (col["zd"], col["ydd"]), n_strides, mode)
        err = tracking_errors_rows(run["z"][:, 1:], run["ydot"][:, 1:], col["zd"], col["ydd"])
        for key in ("P_z", "P_ydot", "P_a"):
            out[key][idx] = err[key]
        out["failure"][idx] = run["failure"]
        out["strides"][idx] = np.isfinite(run["z"][:, 1:]).sum(axis=1)
        out["plan_residual"][idx] = run["plan_residual"]
        out["unconverged"][idx] = run["unconverged"]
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
    """Table 7: {model: {terrain: {P_z: (mean, std), P_z_median, ..., "failed": pct,
    "unconverged": pct}}}.  The statistics are over the *clean* runs: every stride
    completed and every plan converged (|e| <= PLAN_TOL).  Runs that completed with at
    least one unconverged plan are counted in ``unconverged`` [%] and summarised apart
    (``<key>_unconverged``), never averaged into the table (issue 8 D3)."""
    unconv = np.asarray(res.get("unconverged", np.zeros(len(table["model"]))), int)
    out = {}
    for m, name in enumerate(MODELS):
        out[name] = {}
        for t in np.unique(table["terrain"]):
            sel = (table["model"] == m) & (table["terrain"] == t)
            if not sel.any():
                continue
            done = sel & (res["failure"] == 0)
            clean, flagged = done & (unconv == 0), done & (unconv > 0)
            cell = {"failed": 100.0 * float(np.mean(res["failure"][sel] != 0)),
                    "unconverged": 100.0 * float(np.mean(flagged[sel])),
                    "n": int(clean.sum()), "n_unconverged": int(flagged.sum())}
            for key in ("P_z", "P_ydot", "P_a"):
                for suffix, rows in (("", clean), ("_unconverged", flagged)):
                    v = res[key][rows]
                    cell[key + suffix] = (float(np.mean(v)), float(np.std(v))) if v.size \
                        else (np.nan, np.nan)
                cell[key + "_median"] = float(np.median(res[key][clean])) if clean.any() \
                    else np.nan
            out[name][int(t)] = cell
    return out
