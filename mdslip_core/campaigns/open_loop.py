"""Open-loop campaign (Tables 4, 5, 6): 1000 strides on a terrain, then 1000 on flat
ground, from each IC's periodic gait controls."""
from __future__ import annotations

import numpy as np

from mdslip_core.campaigns.common import (
    CONTROL_NAMES,
    GAIT_TOL,
    MODELS,
    NO_FIXED_POINT,
    TERRAINS,
    _groups,
    _row_controls,
    apex_step,
    campaign_terrain,
    model_controls,
    simulate,
)
from mdslip_core.models import PAPER_C, PAPER_K, paper_model
from mdslip_core.terrain import FLAT, paper_terrain


def open_loop_task(chunk: dict, k: float = PAPER_K, c: float = PAPER_C, n_rough: int = 1000,
                   n_flat: int = 1000, family_seed: int = 0, mu: float | None = None,
                   above_ground: bool = False, box=None) -> dict:
    """Sect. 5.1 schedule for each row: ``n_rough`` strides on the row's terrain from
    y = 0, then ``n_flat`` on flat ground, with the row's fixed-point controls.

    Rows: ``model`` (index into MODELS), ``terrain`` (1-7), ``z0``, ``ydot0`` and the
    controls ``theta_td``, ``alpha``, ``C0``, ``C1`` (theta_td = nan: no fixed point).
    Returns per row: ``fail1``/``step1`` (failure code and stride of phase 1),
    ``fail2``/``step2`` (phase 2), final apex ``z_f``, ``ydot_f`` and
    ``dist`` = ||w_f - w_i|| (nan if failed).  With a ``realization`` column (issue 9
    terrain family, seed ``family_seed``; -1 = the fixed paper terrain) the terrain is that
    realization, and ``stride`` (length of the gait's first flat stride [r0]) and
    ``y_rough`` (distance covered on the terrain) are returned too.  ``mu``: the
    unilateral contact's friction coefficient in every stride (None: the paper's).

    Ablations (:mod:`mdslip_core.campaigns.ablations`; off by default): a ``y0`` column
    starts the row there instead of y = 0; ``above_ground``: z0 is the height above the
    ground under the body (start at z0 + h(y0), and the flat phase starts at the last
    apex's height above the ground under it); ``box``: :func:`simulate`'s IC-box rule.
    """
    n = len(chunk["z0"])
    out = {"fail1": np.zeros(n, int), "step1": np.zeros(n, int), "fail2": np.zeros(n, int),
           "step2": np.zeros(n, int), "z_f": np.full(n, np.nan), "ydot_f": np.full(n, np.nan)}
    fam = "realization" in chunk
    if fam:
        out["stride"], out["y_rough"] = np.full(n, np.nan), np.full(n, np.nan)
    for key, idx in _groups(chunk):
        m, t = key[:2]
        terr = campaign_terrain(t, key[2], family_seed) if fam else paper_terrain(t)
        model = paper_model(MODELS[m], k, c)
        th = np.asarray(chunk["theta_td"], float)[idx]
        has = np.isfinite(th)
        out["fail1"][idx[~has]] = NO_FIXED_POINT
        rows = idx[has]
        if rows.size == 0:
            continue
        ctrl = model_controls(model, _row_controls(chunk, rows))
        z0, yd0 = np.asarray(chunk["z0"], float)[rows], np.asarray(chunk["ydot0"], float)[rows]
        y0 = np.asarray(chunk["y0"], float)[rows] if "y0" in chunk else np.zeros(rows.size)
        z_start = z0 + terr.height(y0) if above_ground else z0
        z, yd, y, f1, s1 = simulate(model, terr, z_start, yd0, y0, th[has],
                                    ctrl, n_rough, mu=mu, box=box)
        if fam:
            _, _, y1, _ = apex_step(model, z0, yd0, np.zeros(rows.size), th[has], FLAT, ctrl)
            out["stride"][rows], out["y_rough"][rows] = y1, y
        out["fail1"][rows], out["step1"][rows] = f1, s1
        ok = f1 == 0
        ctrl_ok = {n_: v[ok] for n_, v in ctrl.items()}
        z_flat = z[ok] - terr.height(y[ok]) if above_ground else z[ok]
        z2, yd2, _, f2, s2 = simulate(model, FLAT, z_flat, yd[ok], y[ok], th[has][ok],
                                      ctrl_ok, n_flat, mu=mu, box=box)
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
