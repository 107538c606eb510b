"""Tables 4-7 over the issue 9 terrain family: the same campaigns on K seeded Table 3
realizations of each rough terrain (plus the fixed paper terrain as realization -1), and
the reductions: per table entry the paper's value, ours on the fixed terrain, the family's
median and 10-90 % range, and per realization whether the paper's qualitative claims hold.
"""
from __future__ import annotations

import numpy as np

from mdslip_core.campaigns.closed_loop import deadbeat_summary, deadbeat_table
from mdslip_core.campaigns.common import CONTROL_NAMES, DEADBEAT_TERRAINS, MODELS
from mdslip_core.campaigns.open_loop import open_loop_tables

FAMILY_TERRAINS = tuple(range(2, 8))
FIXED = -1  #: realization index of the fixed paper terrain

#: the paper's Tables 4-6 [%] (model: terrain 1..7)
PAPER_456 = {
    "4": {"SLIP": (77.67, 83.35, 90.58, 90.99, 95.81, 65.44, 77.24),
          "TD-SLIP": (35.29, 64.40, 71.20, 56.67, 68.37, 40.15, 48.19),
          "MD-SLIP": (2.74, 21.20, 37.50, 20.50, 36.21, 10.95, 20.03)},
    "5": {"SLIP": (78.38, 85.96, 91.70, 90.99, 95.81, 70.78, 82.69),
          "TD-SLIP": (35.37, 64.54, 71.28, 56.67, 68.41, 41.76, 50.11),
          "MD-SLIP": (2.79, 21.26, 37.58, 20.50, 36.21, 15.84, 26.00)},
    "6": {"SLIP": (22.08, 14.52, 8.86, 9.07, 4.20, 15.85, 10.21),
          "TD-SLIP": (17.80, 16.69, 15.16, 17.16, 16.21, 17.09, 16.16),
          "MD-SLIP": (95.18, 78.74, 62.42, 79.50, 63.79, 84.16, 74.00)},
}
#: the paper's Table 7 mean P_a [%] (model: terrains 2..7)
PAPER_7_PA = {"SLIP": (0.771, 1.37, 0.826, 1.47, 0.460, 0.820),
              "TD-SLIP": (2.24, 4.41, 2.64, 5.08, 1.40, 2.76),
              "MD-SLIP": (0.215, 0.414, 0.241, 0.438, 0.128, 0.246)}


def family_open_loop_table(controls: dict, K: int, terrains=FAMILY_TERRAINS) -> dict:
    """Open-loop rows for every (model, terrain, realization -1..K-1, IC)."""
    parts = []
    for m, name in enumerate(MODELS):
        g = controls[name]
        n = len(g["z0"])
        for t in terrains:
            for r in range(FIXED, int(K)):
                parts.append({"model": np.full(n, m), "terrain": np.full(n, int(t)),
                              "realization": np.full(n, r),
                              **{col: np.asarray(g[col], float) for col in
                                 ("z0", "ydot0") + CONTROL_NAMES}})
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def family_deadbeat_table(z0, ydot0, K: int, terrains=DEADBEAT_TERRAINS) -> dict:
    base = deadbeat_table(z0, ydot0, terrains)
    n = len(base["z0"])
    parts = [{**base, "realization": np.full(n, r)} for r in range(FIXED, int(K))]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _per_realization(table, res, reduce):
    """{realization: reduce(sub-table, sub-result)} for every realization in the table."""
    out = {}
    for r in np.unique(table["realization"]):
        sel = table["realization"] == r
        out[int(r)] = reduce({k: np.asarray(v)[sel] for k, v in table.items()},
                             {k: np.asarray(v)[sel] for k, v in res.items()})
    return out


def _band(values):
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if v.size == 0:
        return {"median": np.nan, "p10": np.nan, "p90": np.nan, "n": 0}
    return {"median": float(np.median(v)), "p10": float(np.percentile(v, 10)),
            "p90": float(np.percentile(v, 90)), "n": int(v.size)}


def family_open_loop_summary(table: dict, res: dict, K: int) -> dict:
    """Tables 4-6 over the family and the claims per realization.

    ``entries[table][model][terrain]``: paper, fixed (ours, paper terrain), median, p10,
    p90, inside (paper value within [p10, p90]).  ``claims``: per (terrain, realization)
    whether MD-SLIP < TD-SLIP < SLIP in Table 4 failures (``ordering``) and whether
    MD-SLIP returns most in Table 6 (``returns_most``); shares over realizations.
    """
    per = _per_realization(table, res, open_loop_tables)
    reals = [r for r in per if r != FIXED]
    entries = {}
    for key in ("4", "5", "6"):
        entries[key] = {}
        for name in MODELS:
            entries[key][name] = {}
            for t in FAMILY_TERRAINS:
                if t not in per[reals[0]][key][name]:
                    continue
                band = _band([per[r][key][name][t] for r in reals])
                paper = PAPER_456[key][name][t - 1]
                entries[key][name][t] = {
                    "paper": paper, "fixed": per[FIXED][key][name].get(t, np.nan), **band,
                    "inside": bool(band["p10"] <= paper <= band["p90"])}
    claims = {"ordering": {}, "returns_most": {}}
    for t in FAMILY_TERRAINS:
        if t not in per[reals[0]]["4"]["MD-SLIP"]:
            continue
        for label, fn in (("ordering", _ordering), ("returns_most", _returns_most)):
            claims[label][t] = {"fixed": fn(per[FIXED], t),
                                "per_realization": [fn(per[r], t) for r in reals]}
    return {"K": int(K), "entries": entries, "claims": _shares(claims),
            "per_realization": {str(r): per[r] for r in per}}


def _ordering(tabs, t):
    f = tabs["4"]
    return bool(f["MD-SLIP"][t] < f["TD-SLIP"][t] < f["SLIP"][t])


def _returns_most(tabs, t):
    g = tabs["6"]
    return bool(g["MD-SLIP"][t] > max(g["SLIP"][t], g["TD-SLIP"][t]))


def _tracks_best(cells, t, stat=lambda cell: cell["P_a"][0]):
    """MD-SLIP has the lowest P_a statistic (default the mean of the clean runs)."""
    v = {m: stat(cells[m][t]) for m in MODELS}
    v = {m: x if np.isfinite(x) else np.inf for m, x in v.items()}
    return bool(v["MD-SLIP"] < min(v["SLIP"], v["TD-SLIP"]))


def _shares(claims):
    for label, rows in claims.items():
        flat = [h for row in rows.values() for h in row["per_realization"]]
        for row in rows.values():
            row["share"] = float(np.mean(row["per_realization"])) if row["per_realization"] \
                else np.nan
        claims[label] = {"terrains": rows, "share": float(np.mean(flat)) if flat else np.nan,
                         "holds": int(np.sum(flat)), "cases": len(flat)}
    return claims


def family_deadbeat_summary(table: dict, res: dict, K: int) -> dict:
    """Table 7 (P_a etc.) over the family: entries per model/terrain/metric (mean of the
    clean runs), and per realization whether MD-SLIP tracks best: lowest mean P_a (the
    paper's statistic) and lowest median P_a (robust to the few slow targets where eq 45
    divides by ydot_d ~ 0.03)."""
    per = _per_realization(table, res, deadbeat_summary)
    reals = [r for r in per if r != FIXED]
    entries = {}
    for name in MODELS:
        entries[name] = {}
        for t in DEADBEAT_TERRAINS:
            if t not in per[reals[0]][name]:
                continue
            cell = {}
            for metric in ("P_z", "P_ydot", "P_a"):
                cell[metric] = {"fixed": per[FIXED][name][t][metric][0],
                                **_band([per[r][name][t][metric][0] for r in reals])}
            for extra in ("failed", "unconverged"):
                cell[extra] = {"fixed": per[FIXED][name][t][extra],
                               **_band([per[r][name][t][extra] for r in reals])}
            paper = PAPER_7_PA[name][t - 2]
            cell["P_a"]["paper"] = paper
            cell["P_a"]["inside"] = bool(cell["P_a"]["p10"] <= paper <= cell["P_a"]["p90"])
            entries[name][t] = cell
    stats = {"tracks_best": lambda cell: cell["P_a"][0],
             "tracks_best_median": lambda cell: cell["P_a_median"]}
    claims = {key: {} for key in stats}
    for t in DEADBEAT_TERRAINS:
        if t not in per[reals[0]]["MD-SLIP"]:
            continue
        for key, stat in stats.items():
            claims[key][t] = {"fixed": _tracks_best(per[FIXED], t, stat),
                              "per_realization": [_tracks_best(per[r], t, stat) for r in reals]}
    return {"K": int(K), "entries": entries, "claims": _shares(claims)}


def failure_vs_shape(table: dict, res: dict, terrain_info: dict) -> dict:
    """Data of the issue 9 figure: Table 4 failure rate per (model, terrain, realization)
    against the realization's dominant wavelength, and per IC against the ratio of its
    gait's stride length to the terrain period (periodic realizations only).

    ``terrain_info[(t, r)] = (dominant_wavelength, period)``.
    """
    fail = np.asarray(res["fail1"]) != 0
    rows = []
    for (t, r), (lam, period) in terrain_info.items():
        for m in range(len(MODELS)):
            sel = (table["terrain"] == t) & (table["realization"] == r) & (table["model"] == m)
            if sel.any():
                rows.append((m, t, r, lam, period, 100.0 * float(np.mean(fail[sel]))))
    per = np.array(rows, float).reshape(-1, 6)
    period = np.array([terrain_info.get((int(t), int(r)), (np.nan, np.nan))[1]
                       for t, r in zip(table["terrain"], table["realization"], strict=True)])
    ratio = np.asarray(res["stride"], float) / period
    return {"per_terrain": per, "ratio": ratio, "fail": fail,
            "model": np.asarray(table["model"], int), "periodic": period < 1000.0}
