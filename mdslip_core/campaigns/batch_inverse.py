"""Batched inverse of the apex map for the campaigns' fixed-point solves (``gaits``): a
vectorised damped Gauss-Newton over many hoppers at once.  (Table 7's deadbeat plans
use :class:`mdslip_core.analysis.deadbeat.DeadbeatPlanner` itself.)"""
from __future__ import annotations

import numpy as np

from mdslip_core.campaigns.common import apex_step
from mdslip_core.terrain import FLAT


def batch_plan(model, z, ydot, y, target, guess: dict, names, pred_terrain=FLAT,
               iters: int = 10, tol: float = 1e-12, fd_step: float = 1e-7, fixed=None):
    """Vectorised deadbeat inverse of the apex map: Gauss-Newton with a forward-difference
    Jacobian and per-row step halving, started from ``guess`` (dict of arrays).

    ``target`` = (z_d, ydot_d) arrays.  Minimises |e|,
    e = ((z1 - z_d)/z_d, (ydot1 - ydot_d)/ydot_d), as :class:`deadbeat.DeadbeatPlanner`
    does, over the unknowns ``names`` boxed by
    ``inverse.DEFAULT_BOUNDS``; ``fixed`` holds the other controls (default 0).
    Returns (unknowns dict of arrays, residual |e|; inf where the guess stride fails).
    """
    from mdslip_core.analysis.inverse import DEFAULT_BOUNDS
    names = tuple(names)
    zd, ydd = (np.asarray(a, float) for a in target)
    lo = np.array([DEFAULT_BOUNDS[n][0] for n in names])
    hi = np.array([DEFAULT_BOUNDS[n][1] for n in names])
    x = np.clip(np.stack([np.asarray(guess[n], float) for n in names], axis=-1), lo, hi)
    prob = _Inverse(model, pred_terrain, z, ydot, y, zd, ydd, names, fixed or {})
    e = prob.error(x, np.arange(x.shape[0]))
    res = np.linalg.norm(e, axis=-1)
    res[~np.isfinite(res)] = np.inf
    active = np.isfinite(res) & (res > tol)
    for _ in range(int(iters)):
        r = np.flatnonzero(active)
        if r.size == 0:
            break
        jac = np.empty((r.size, 2, len(names)))
        for j in range(len(names)):
            xp = x[r].copy()
            h = np.where(xp[:, j] + fd_step < hi[j], fd_step, -fd_step)
            xp[:, j] += h
            jac[:, :, j] = (prob.error(xp, r) - e[r]) / h[:, None]
        moved = _line_search(prob, x, e, res, r, -_lstsq(jac, e[r]), lo, hi)
        active[r] = moved & (res[r] > tol)
    return {n: x[:, j] for j, n in enumerate(names)}, res


class _Inverse:
    """Relative apex error of predicted strides for rows of a planning problem."""

    def __init__(self, model, terr, z, ydot, y, zd, ydd, names, fixed):
        self.model, self.terr, self.names, self.fixed = model, terr, names, fixed
        self.z, self.ydot, self.y, self.zd, self.ydd = z, ydot, y, zd, ydd

    def error(self, x, rows):
        u = {n: x[:, j] for j, n in enumerate(self.names)}
        ctrl = {n: u[n] if n in u else _take(self.fixed.get(n, 0.0), rows)
                for n in self.model.controls}
        th = u["theta_td"] if "theta_td" in u else _take(self.fixed["theta_td"], rows)
        z1, yd1, _, f = apex_step(self.model, self.z[rows], self.ydot[rows], self.y[rows],
                                  th, self.terr, ctrl)
        e = np.stack([(z1 - self.zd[rows]) / self.zd[rows],
                      (yd1 - self.ydd[rows]) / self.ydd[rows]], axis=-1)
        e[f != 0] = np.nan
        return e


def _take(v, rows):
    v = np.asarray(v, float)
    return v[rows] if v.ndim else np.full(len(rows), float(v))


def _lstsq(jac, e):
    """Gauss-Newton steps J^+ e for stacks of small systems (0 where J is unusable);
    minimum-norm J^T (J J^T)^-1 e when there are more unknowns than equations."""
    out = np.zeros((jac.shape[0], jac.shape[2]))
    jt = np.swapaxes(jac, 1, 2)
    if jac.shape[2] > jac.shape[1]:
        a = jac @ jt
        ok = np.all(np.isfinite(a), axis=(1, 2)) & np.all(np.isfinite(e), axis=1)
        ok[ok] = np.abs(np.linalg.det(a[ok])) > 1e-300
        out[ok] = (jt[ok] @ np.linalg.solve(a[ok], e[ok][..., None]))[..., 0]
        return out
    a = jt @ jac
    b = (jt @ e[..., None])[..., 0]
    ok = np.all(np.isfinite(a), axis=(1, 2)) & np.all(np.isfinite(b), axis=1)
    ok[ok] = np.abs(np.linalg.det(a[ok])) > 1e-300
    out[ok] = np.linalg.solve(a[ok], b[ok][..., None])[..., 0]
    return out


def _line_search(prob, x, e, res, r, step, lo, hi, halvings: int = 6):
    """Per row, accept the first of step, step/2, ... that lowers |e| (in place).

    Returns a mask over ``r``: True where a step was accepted.
    """
    moved = np.zeros(r.size, bool)
    pending = np.arange(r.size)
    scale = 1.0
    for _ in range(halvings):
        rows = r[pending]
        xt = np.clip(x[rows] + scale * step[pending], lo, hi)
        et = prob.error(xt, rows)
        rt = np.linalg.norm(et, axis=-1)
        better = np.isfinite(rt) & (rt < res[rows])
        acc = rows[better]
        x[acc], e[acc], res[acc] = xt[better], et[better], rt[better]
        moved[pending[better]] = True
        pending = pending[~better]
        if pending.size == 0:
            break
        scale *= 0.5
    return moved
