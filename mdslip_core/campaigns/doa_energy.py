"""Beyond the paper: domains of attraction of a gait, and energy / cost of transport."""
from __future__ import annotations

import numpy as np

from mdslip_core.batch import batch_apex_map
from mdslip_core.campaigns.common import CONTROL_NAMES, GAIT_TOL, MODELS, simulate
from mdslip_core.campaigns.gaits import gait_controls
from mdslip_core.models import PAPER_C, PAPER_K, paper_model
from mdslip_core.terrain import FLAT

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
