"""Sect. 3.4's torque-off option against the paper's law: stability and cost of transport.

For an apex w* the paper's eq 43 gait (:func:`mdslip_core.analysis.optimize.optimise_gait`)
is compared with the gaits of :class:`mdslip_core.models.torque_off.MDSLIPTorqueOff`
through the same apex: the member at the same theta_td ((C0, C1) re-solved so that w* stays
a fixed point) and the most stable member on the grid theta_sym + span * j / n, j = 0..n
(continuation from the first) or the first.  Cost of transport = positive actuator work
per stride / stride length (m g r0 per r0).
"""
from __future__ import annotations

import numpy as np

from mdslip_core.analysis.fixed_points import mdslip_fixed_point
from mdslip_core.analysis.optimize import (
    SPAN,
    FamilyGait,
    family_gait,
    mdslip_family,
    optimise_gait,
)
from mdslip_core.models.mdslip import MDSLIP, touchdown_state
from mdslip_core.models.torque_off import MDSLIPTorqueOff
from mdslip_core.state import Apex

N_THETA = 12  #: torque-off family grid intervals over ``SPAN``


def gait_row(model, apex: Apex, gait: FamilyGait) -> dict:
    """theta_td, C0, C1, max|lambda|, work terms, negative hip work and cost of transport
    of one gait (flat ground)."""
    res = model.apex_map(apex, gait.theta_td, **gait.controls)
    w = res.work
    return {"theta_td": gait.theta_td, **gait.controls, "rho": gait.rho,
            "hip": w["hip"], "positive": w["positive"], "stride": res.apex.y - apex.y,
            "cot": w["positive"] / (res.apex.y - apex.y),
            "hip_negative": _hip_negative(model, apex, gait)}


def _hip_negative(model, apex, gait, n: int = 4000) -> float:
    """Negative hip work of the paper's law over the stance (0 for the torque-off model)."""
    if isinstance(model, MDSLIPTorqueOff):
        return 0.0
    law = model.stance_law(touchdown_state(apex, gait.theta_td), **gait.controls)
    t = np.linspace(0.0, law.t_liftoff, n + 1)
    return float(np.trapezoid(np.minimum(law.power(t)[1], 0.0), t))


def compare_torque_off(apex: Apex, k: float, c: float, span: float = SPAN,
                       n: int = N_THETA) -> dict | None:
    """{'paper': eq 43 gait, 'off_same_theta': torque-off gait at its theta_td,
    'off_best': most stable torque-off gait on the grid or at that theta_td} as
    :func:`gait_row` dicts (None where that gait is not found)."""
    paper, off = MDSLIP(k, c), MDSLIPTorqueOff(k, c)
    on = optimise_gait(paper, apex, span)
    if on is None:
        return None
    out = {"paper": gait_row(paper, apex, on), "off_same_theta": None, "off_best": None}
    seed = mdslip_fixed_point(off, apex, theta_td=on.theta_td, guess=on.controls)
    if not seed.ok:
        return out
    same = family_gait(off, apex, on.theta_td, dict(seed.controls))
    out["off_same_theta"] = gait_row(off, apex, same) if same is not None else None
    thetas = paper.symmetric_theta_td(apex) + span * np.arange(n + 1) / n
    fam = [g for g in mdslip_family(off, apex, thetas, seed=seed) if g is not None]
    fam += [same] if same is not None else []
    if fam:
        out["off_best"] = gait_row(off, apex, min(fam, key=lambda g: g.rho))
    return out
