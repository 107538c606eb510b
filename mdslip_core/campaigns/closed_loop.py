"""Deadbeat closed loop over many hoppers (Sect. 5.2, Fig 13) and Table 7 (eqs 44-46)."""
from __future__ import annotations

import warnings

import numpy as np

from mdslip_core.analysis.deadbeat import DeadbeatPlanner, run_closed_loop
from mdslip_core.campaigns.common import DEADBEAT_TERRAINS, MODELS, _groups, campaign_terrain
from mdslip_core.models import PAPER_C, PAPER_K, paper_model
from mdslip_core.state import Apex

PLANNER_MODES = ("blind", "terrain")
PLAN_TOL = 1e-6    #: max relative apex error |e| of a converged plan (its own prediction)


def closed_loop(model, terr, z0, ydot0, target, n_strides: int, mode: str = "blind",
                mu: float | None = None):
    """Fig 13 loop for arrays of hoppers: each hopper has its own
    :class:`~mdslip_core.analysis.deadbeat.DeadbeatPlanner` (warm-started from its
    previous plan, tolerance :data:`PLAN_TOL`), and its strides run on the true map
    (:func:`~mdslip_core.analysis.deadbeat.run_closed_loop`).

    ``mode="blind"`` plans on flat ground at height 0 from (z, ydot, y = 0) as the
    paper's planner; ``"terrain"`` plans on ``terr`` itself at the true y.  Returns
    a dict: apex arrays ``z``, ``ydot``, ``y`` of shape (n, n_strides + 1) (column 0
    the start, nan after a failure), the applied controls ``u_<name>`` (n, n_strides),
    ``failure``, ``plan_residual`` (largest |e| of the plans) and ``unconverged`` (strides
    whose plan missed :data:`PLAN_TOL` of its own prediction; such a plan is the best the
    solver found and is applied, but the run is flagged).  A plan with no feasible stride
    at all (residual inf) is not applied: the run fails with ``INVALID_CONTROL``.
    ``mu``: friction of the unilateral contact, in the plans and the true strides.
    """
    if mode not in PLANNER_MODES:
        raise ValueError(f"mode must be one of {PLANNER_MODES}, got {mode!r}")
    n, steps = len(z0), int(n_strides)
    zd, ydd = (np.asarray(a, float) * np.ones(n) for a in target)
    hist = {key: np.full((n, steps + 1), np.nan) for key in ("z", "ydot", "y")}
    names = ("theta_td",) + tuple(model.controls)
    plans = {nm: np.full((n, steps), np.nan) for nm in names}
    fail, worst, unconv = np.zeros(n, int), np.zeros(n), np.zeros(n, int)
    for j in range(n):
        planner = DeadbeatPlanner(model, Apex(zd[j], ydd[j]), terrain=terr, mode=mode,
                                  tol=PLAN_TOL, mu=mu)
        run = run_closed_loop(model, planner, Apex(float(z0[j]), float(ydot0[j]), 0.0),
                              steps, terrain=terr, mu=mu)
        apexes = run.as_array()
        for col, key in enumerate(("z", "ydot", "y")):
            hist[key][j, :len(apexes)] = apexes[:, col]
        for i, p in enumerate(run.plans):
            for nm in names:
                plans[nm][j, i] = p.theta_td if nm == "theta_td" else p.controls[nm]
        fail[j] = int(run.failure)
        worst[j] = max((p.residual for p in run.plans), default=0.0)
        unconv[j] = run.unconverged
    return {**hist, **{f"u_{nm}": v for nm, v in plans.items()}, "failure": fail,
            "plan_residual": worst, "unconverged": unconv}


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
                  mode: str = "blind", family_seed: int = 0, mu: float | None = None,
                  centred: bool = False) -> dict:
    """Chunk task of Table 7: rows ``model``, ``terrain``, start ``z0``, ``ydot0`` and
    target ``zd``, ``ydd``.  Returns P_z, P_ydot, P_a (over apexes 1..n), failure,
    strides completed and the worst plan residual per row.  ``centred`` (an ablation):
    each paper terrain minus its mean height (:func:`common.zero_mean`)."""
    n = len(chunk["z0"])
    out = {key: np.full(n, np.nan) for key in ("P_z", "P_ydot", "P_a", "plan_residual")}
    out["failure"], out["strides"] = np.zeros(n, int), np.zeros(n, int)
    out["unconverged"] = np.zeros(n, int)
    fam = "realization" in chunk  # issue 9 terrain family (-1 = the fixed paper terrain)
    for key, idx in _groups(chunk):
        m, t = key[:2]
        terr = campaign_terrain(t, key[2], family_seed) if fam else \
            campaign_terrain(t, centred=centred)
        model = paper_model(MODELS[m], k, c)
        col = {key: np.asarray(chunk[key], float)[idx] for key in ("z0", "ydot0", "zd", "ydd")}
        run = closed_loop(model, terr, col["z0"], col["ydot0"],
                          (col["zd"], col["ydd"]), n_strides, mode, mu)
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
