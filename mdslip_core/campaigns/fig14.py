"""Fig 14: blind deadbeat runs of the three models on terrain 3."""
from __future__ import annotations

import numpy as np

from mdslip_core.campaigns.closed_loop import closed_loop
from mdslip_core.campaigns.common import MODELS
from mdslip_core.models import paper_model
from mdslip_core.state import Apex
from mdslip_core.terrain import paper_terrain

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
