"""Deadbeat closed loop over many hoppers (Sect. 5.2, Fig 13) and Table 7 (eqs 44-46)."""
from __future__ import annotations

import warnings

import numpy as np

from mdslip_core.campaigns.batch_inverse import batch_plan, planner_unknowns
from mdslip_core.campaigns.common import DEADBEAT_TERRAINS, MODELS, _groups, apex_step
from mdslip_core.campaigns.gaits import _alpha_guess, _best_scan, solve_gait
from mdslip_core.models import MDSLIP, PAPER_C, PAPER_K, paper_model
from mdslip_core.state import Failure
from mdslip_core.terrain import FLAT, paper_terrain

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
