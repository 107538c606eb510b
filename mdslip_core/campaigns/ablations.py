"""Ablations of the Sect. 5 campaigns (issue 19 item 5): named variants of the open-loop
campaign (Tables 4-6) and of the blind Table 7 run, each one convention changed, to test
what does and does not explain our offset to the paper.  Every variant is off by default
in the campaign code; these runs are REDUCED (a sub-grid of the paper's IC grid).

The variants reuse :func:`~mdslip_core.campaigns.open_loop.open_loop_task` and
:func:`~mdslip_core.campaigns.closed_loop.deadbeat_task` through their ablation inputs
(a ``y0`` column, ``above_ground``, ``box``, ``centred``) or through changed table
columns (perturbed ICs and controls, TD-SLIP controls with theta_td held).
"""
from __future__ import annotations

import math

import numpy as np

from mdslip_core.analysis.fixed_points import FP_TOL, _alpha_guess, _solve_fixed
from mdslip_core.campaigns.closed_loop import deadbeat_summary
from mdslip_core.campaigns.common import MODELS, ic_grid
from mdslip_core.campaigns.open_loop import open_loop_tables
from mdslip_core.models import PAPER_C, PAPER_K, paper_model
from mdslip_core.state import Apex

STEP = 5                              #: every STEP-th point of the paper's 100 x 100 grid
BOX = (1.0, 2.0, 0.0, 3.2, 0.01)      #: (f): [1, 2] x [0, 3.2] in (z_a, ydot_a), margin
DRIFT = 1e-8                          #: item 4: size of the rounding-drift perturbation
DRIFT_SEEDS = (0, 1, 2, 3, 4)
START_Y = (2.0, 4.0)                  #: (a): start positions [r0] besides y = 0
IC_COLUMNS, CONTROL_COLUMNS = ("z0", "ydot0"), ("theta_td", "alpha", "C0", "C1")

#: Open-loop variants: name -> one-sentence meaning (docs/ablations.md prints these).
OPEN_LOOP = {
    "baseline": "our default convention (start at y = 0, the toe's ground, absolute apex "
                "heights, exact fixed points, TD-SLIP (theta_td, alpha) solved, no box rule)",
    **{f"start_y{y:g}": f"(a) every terrain run starts at y = {y:g} r0 instead of y = 0"
       for y in START_Y},
    "body_ground": "(b) the ground under the body at touchdown, not under the toe, decides "
                   "touchdown (and the apex-below-touchdown failure): for fixed controls "
                   "this is exactly a start at y = -sin(theta_td) (the body-clearance check "
                   "then sees the ground shifted by the same amount)",
    "apex_above_ground": "(c) z_a is the apex height above the ground under the body: the "
                         "run starts at z_a + h(0), and the flat phase starts at the last "
                         "terrain apex's height above the ground under it",
    "inexact_fp": f"(d) every IC coordinate and gait control is moved by +-{FP_TOL:g} "
                  "(random sign, seed 0), the fixed-point solver's residual tolerance",
    "tdslip_theta_held": "(e) TD-SLIP with theta_td held at SLIP's fixed-point angle of the "
                         "IC (c = 0: the symmetric angle) and only alpha solved, least squares "
                         "of F(w) - w (as ref [20], fixed touchdown angles)",
    "box_rule": "(f) NOT the paper's stated rule: an apex leaving the IC box [1, 2] x "
                "[0, 3.2] (z_a, ydot_a) by more than 0.01 counts as a failure",
}
DRIFT_VARIANT = "slip_drift_s{seed}"  #: item 4: SLIP on flat ground, IC +-DRIFT (random sign)


def subgrid(step: int = STEP):
    """(z, ydot) of every ``step``-th point of the paper's 100 x 100 IC grid along each axis
    (exactly the paper grid's points: 20 x 20 for step 5), flattened z major."""
    if isinstance(step, bool) or not isinstance(step, int) or not 1 <= step <= 100:
        raise ValueError(f"step must be an integer in [1, 100], got {step!r}")
    z, yd = (a.reshape(100, 100)[::step, ::step].ravel() for a in ic_grid())
    return z, yd


def perturb(table: dict, eps: float, seed: int, columns) -> dict:
    """``table`` with each entry of ``columns`` moved by ``eps`` with a random sign (numpy
    ``default_rng(seed)``); ``eps = 0`` returns the columns bit for bit."""
    out = {k: np.array(v) for k, v in table.items()}
    if eps == 0.0:
        return out
    rng = np.random.default_rng(seed)
    for col in columns:
        out[col] = out[col] + eps * rng.choice((-1.0, 1.0), size=out[col].shape)
    return out


def held_tdslip_gait(apex: Apex, theta_td: float, k: float = PAPER_K,
                     c: float = PAPER_C) -> tuple[float, float]:
    """(alpha, residual max|F(w) - w|) of TD-SLIP at ``apex`` with ``theta_td`` held:
    alpha solved alone (least squares, the fixed-point solver's own inverse); alpha nan
    where theta_td is not finite or no stride completes."""
    if not math.isfinite(theta_td):
        return math.nan, math.inf
    model = paper_model("TD-SLIP", k, c)
    start = {"theta_td": float(theta_td), "alpha": _alpha_guess(model, apex, theta_td)}
    fp = _solve_fixed(model, apex, start, ("alpha",))
    if not math.isfinite(fp.residual):
        return math.nan, math.inf
    return float(fp.controls["alpha"]), float(fp.residual)


def held_task(chunk: dict, k: float = PAPER_K, c: float = PAPER_C) -> dict:
    """Chunk task of (e): rows ``z0``, ``ydot0``, ``theta_td``; returns alpha, residual."""
    rows = [held_tdslip_gait(Apex(float(z), float(yd)), float(th), k, c) for z, yd, th in
            zip(chunk["z0"], chunk["ydot0"], chunk["theta_td"], strict=True)]
    return {"alpha": np.array([r[0] for r in rows]),
            "residual": np.array([r[1] for r in rows])}


def gait_table(z, ydot) -> dict:
    """Rows of the gait stage (every model at every IC) for ``gait_controls_task``."""
    n = len(MODELS)
    return {"model": np.repeat(np.arange(n), len(z)), "z0": np.tile(z, n),
            "ydot0": np.tile(ydot, n)}


def controls_by_model(table: dict, res: dict) -> dict:
    """``open_loop_table``'s input from the gait stage's rows and results."""
    return {name: {"z0": table["z0"][table["model"] == m],
                   "ydot0": table["ydot0"][table["model"] == m],
                   **{key: v[table["model"] == m] for key, v in res.items()}}
            for m, name in enumerate(MODELS)}


def variant(name: str, base: dict, held=None) -> tuple[dict, dict]:
    """(rows, extra ``open_loop_task`` keywords) of open-loop variant ``name``.

    ``base``: the baseline rows (:func:`open_loop_table`); ``held`` (only for
    ``tdslip_theta_held``): :func:`held_task`'s result on the TD-SLIP rows."""
    if name == "baseline":
        return base, {}
    if name.startswith("start_y"):
        return {**base, "y0": np.full(len(base["z0"]), float(name[len("start_y"):]))}, {}
    if name == "body_ground":
        return {**base, "y0": -np.sin(base["theta_td"])}, {}
    if name == "apex_above_ground":
        return base, {"above_ground": True}
    if name == "inexact_fp":
        return perturb(base, FP_TOL, 0, IC_COLUMNS + CONTROL_COLUMNS), {}
    if name == "tdslip_theta_held":
        return tdslip_held_rows(base, held), {}
    if name == "box_rule":
        return base, {"box": BOX}
    if name.startswith("slip_drift_s"):
        return drift_rows(base, int(name[len("slip_drift_s"):])), {}
    raise ValueError(f"unknown ablation {name!r}; known: {sorted(OPEN_LOOP)} and "
                     f"{DRIFT_VARIANT}")


def tdslip_theta_rows(base: dict) -> dict:
    """TD-SLIP rows of ``base`` with theta_td replaced by SLIP's angle at the same IC and
    terrain (the rows of each model come in the same order, see open_loop_table)."""
    td, slip = base["model"] == MODELS.index("TD-SLIP"), base["model"] == MODELS.index("SLIP")
    rows = {k: np.array(v)[td] for k, v in base.items()}
    rows["theta_td"] = np.array(base["theta_td"])[slip]
    return rows


def tdslip_held_rows(base: dict, held: dict) -> dict:
    """:func:`tdslip_theta_rows` with (e)'s alpha (``held``: :func:`held_task` on the ICs in
    grid order; theta_td nan where alpha is nan)."""
    rows = tdslip_theta_rows(base)
    alpha = np.asarray(held["alpha"], float)  # per IC of terrain 1's rows: one per terrain
    rows["alpha"] = np.tile(alpha, len(rows["z0"]) // max(alpha.size, 1))
    rows["theta_td"] = np.where(np.isfinite(rows["alpha"]), rows["theta_td"], np.nan)
    return rows


def drift_rows(base: dict, seed: int) -> dict:
    """Item 4: SLIP rows on flat ground (terrain 1) with the IC moved by +-DRIFT."""
    sel = (base["model"] == MODELS.index("SLIP")) & (base["terrain"] == 1)
    return perturb({k: np.array(v)[sel] for k, v in base.items()}, DRIFT, seed, IC_COLUMNS)


def open_loop_summary(rows: dict, res: dict, paper: dict) -> dict:
    """Tables 4-6 of a run, and its mean gap (ours - paper) over the Table 4-5 entries."""
    tables = open_loop_tables(rows, res)
    gaps = [tables[key][m][t] - paper[key][m][t - 1] for key in ("4", "5")
            for m in MODELS for t in tables[key][m]]
    codes = {MODELS[m]: int(np.sum(res["fail1"][rows["model"] == m] < -1) +
                            np.sum(res["fail2"][rows["model"] == m] < -1))
             for m in np.unique(rows["model"])}
    return {"tables": tables, "mean_gap_45": float(np.mean(gaps)) if gaps else math.nan,
            "box_failures": codes, "rows": int(len(rows["z0"]))}


def deadbeat_pa(rows: dict, res: dict) -> dict:
    """{model: {terrain: (mean P_a, failed %, n clean)}} of a blind Table 7 run."""
    summ = deadbeat_summary(rows, res)
    return {m: {t: (cell["P_a"][0], cell["failed"], cell["n"]) for t, cell in per.items()}
            for m, per in summ.items()}


def literal_window_stats(terrain, samples: int = 800, window: float = 8.0):
    """(mean, Bessel-corrected variance, power) of every ``window`` r0 window of one
    period, each from ``samples`` point samples y = 8 j + i window / samples (Table 3's
    "800 samples per 8 r0" taken literally, not the exact moments)."""
    W = max(1, round(terrain.period / window))
    y = (np.arange(W)[:, None] * window + np.arange(samples)[None, :] * (window / samples))
    z = terrain.height(y.ravel()).reshape(W, samples)
    return z.mean(axis=1), z.var(axis=1, ddof=1), (z * z).mean(axis=1)


def literal_table3(K: int = 8, seed: int = 0, numbers=range(2, 8)) -> dict:
    """Item 3: {terrain: {slot: [windows, windows missing a printed Table 3 digit]}} of
    the issue 9 family under :func:`literal_window_stats` (a window misses when any of
    mean, variance, power rounded to 5 decimals differs from the printed value)."""
    from mdslip_core.terrain.family import SLOTS, family_realization
    from mdslip_core.terrain.paper import PAPER_TABLE3

    out = {}
    for n in numbers:
        out[int(n)] = {}
        for i in range(K):
            t = family_realization(int(n), i, seed)
            stats = literal_window_stats(t)
            miss = np.zeros(stats[0].shape, bool)
            for got, want in zip(stats, PAPER_TABLE3[int(n)], strict=True):
                miss |= np.round(got + 0.0, 5) + 0.0 != want
            out[int(n)][SLOTS[i % len(SLOTS)]] = [int(miss.size), int(miss.sum())]
    return out
