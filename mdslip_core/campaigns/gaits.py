"""Periodic gaits per IC for the campaigns: each IC apex (z, ydot) made a flat-ground fixed
point (eq 37) of each model by the analysis layer itself, one IC at a time.

* SLIP (c = 0) and TD-SLIP: :func:`mdslip_core.analysis.stability.stability_at`
  (``fixed_point`` then the central-difference Jacobian, eqs 38-39).
* MD-SLIP: the eq 43 gait, :func:`mdslip_core.analysis.optimize.optimise_gait` (the
  symmetric gait, C0 = C1 = 0, eqs 34-36, where no asymmetric member is more stable).

``rho`` is :attr:`GaitStability.rho`: for the conservative SLIP max|lambda| without its
neutral eigenvalue (energy is conserved); for MD-SLIP both eigenvalues count (eq 43), so
its symmetric gait has rho = 1 to rounding.  ``rho < 1`` means asymptotically stable.
"""
from __future__ import annotations

import numpy as np

from mdslip_core.analysis.optimize import optimise_gait
from mdslip_core.analysis.stability import stability_at
from mdslip_core.campaigns.common import MODELS
from mdslip_core.models import PAPER_C, PAPER_K, paper_model
from mdslip_core.models.mdslip import MDSLIP
from mdslip_core.state import Apex

GAIT_KEYS = ("theta_td", "alpha", "C0", "C1", "residual", "rho")


def gait(model, apex: Apex, mu: float | None = None) -> dict:
    """The campaign gait of ``model`` through ``apex``: ``theta_td`` [rad], ``alpha``,
    ``C0``, ``C1``, ``residual`` (max |F(w) - w|) and ``rho``; theta_td is nan (and rho
    nan) where there is no fixed point or its Jacobian cannot be taken.

    ``mu`` (None: the paper's bilateral contact): only contact-feasible gaits count
    (issue 19): MD-SLIP's most stable feasible family member (``optimise_gait(...,
    mu)``); SLIP's and TD-SLIP's one fixed point is excluded (theta_td nan) where its
    stride fails the map's contact check (``Failure.TOE_SLIP``)."""
    if isinstance(model, MDSLIP):
        best = optimise_gait(model, apex, mu=mu)
        st = None if best is None else best.stability
    else:
        st = stability_at(model, apex)
        if st is not None and mu is not None:
            fp = st.fixed_point
            if not model.apex_map(fp.apex, fp.theta_td, mu=mu, **fp.controls).ok:
                st = None
    out = dict.fromkeys(GAIT_KEYS, 0.0)
    if st is None:
        out.update(theta_td=np.nan, residual=np.inf, rho=np.nan)
        return out
    fp = st.fixed_point
    out.update(fp.controls, theta_td=fp.theta_td, residual=fp.residual, rho=st.rho)
    return out


def gait_controls(name: str, z, ydot, k: float = PAPER_K, c: float = PAPER_C,
                  mu: float | None = None) -> dict:
    """:func:`gait` of model ``name`` (``paper_model(name, k, c)``) at every apex
    (z[i], ydot[i]): a dict of arrays keyed by :data:`GAIT_KEYS`."""
    z, ydot = np.asarray(z, float).ravel(), np.asarray(ydot, float).ravel()
    model = paper_model(name, k, c)
    rows = [gait(model, Apex(float(a), float(b)), mu) for a, b in zip(z, ydot, strict=True)]
    return {key: np.array([r[key] for r in rows], float) for key in GAIT_KEYS}


def gait_controls_task(chunk: dict, k: float = PAPER_K, c: float = PAPER_C,
                       mu: float | None = None) -> dict:
    """Chunk task: :func:`gait_controls` for rows ``model`` (index), ``z0``, ``ydot0``."""
    n = len(chunk["z0"])
    out = {key: np.full(n, np.nan) for key in GAIT_KEYS}
    models = np.asarray(chunk["model"], int)
    for m in np.unique(models):
        idx = np.flatnonzero(models == m)
        g = gait_controls(MODELS[m], np.asarray(chunk["z0"], float)[idx],
                          np.asarray(chunk["ydot0"], float)[idx], k, c, mu)
        for key in GAIT_KEYS:
            out[key][idx] = g[key]
    return out
