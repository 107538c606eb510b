"""Periodic gaits per IC, vectorised: fixed points (eq 37), their Jacobians and spectral
radius, and the eq 43 optimum of MD-SLIP's gait family."""
from __future__ import annotations

import numpy as np

from mdslip_core.campaigns.batch_inverse import batch_plan
from mdslip_core.campaigns.common import MODELS, apex_step
from mdslip_core.models import PAPER_C, PAPER_K, paper_model
from mdslip_core.state import Apex
from mdslip_core.terrain import FLAT

FP_RTOL = 1e-9      #: max relative apex error |e| accepted as a fixed point
#: start-angle scan for the fixed-point solves [rad] (fine at small angles: slow gaits)
THETA_SCAN = np.concatenate([[0.004, 0.008, 0.015, 0.025, 0.035], np.linspace(0.05, 1.3, 26)])


def apex_jacobian(model, z, ydot, theta_td, controls: dict, h: float = 1e-6):
    """Central-difference Jacobian d(z1, ydot1)/d(z, ydot) of the flat-ground map (eq 39),
    shape (n, 2, 2); nan where a perturbed stride fails."""
    jac = np.full((len(z), 2, 2), np.nan)
    for j, (dz, dyd) in enumerate(((h, 0.0), (0.0, h))):
        zp, ydp, _, fp = apex_step(model, z + dz, ydot + dyd, 0 * z, theta_td, FLAT, controls)
        zm, ydm, _, fm = apex_step(model, z - dz, ydot - dyd, 0 * z, theta_td, FLAT, controls)
        col = np.stack([zp - zm, ydp - ydm], axis=-1) / (2 * h)
        col[(fp != 0) | (fm != 0)] = np.nan
        jac[:, :, j] = col
    return jac


def spectral_radius(jac):
    """max |lambda| of stacks of 2x2 matrices (nan where not finite)."""
    out = np.full(jac.shape[0], np.nan)
    ok = np.all(np.isfinite(jac), axis=(1, 2))
    if ok.any():
        out[ok] = np.abs(np.linalg.eigvals(jac[ok])).max(axis=1)
    return out


def _best_scan(model, z, ydot, fixed: dict):
    """Per row, the scan angle whose flat-ground stride lands closest (|e|) to its own
    apex with the other controls ``fixed`` (default 0)."""
    zd, ydd, y, terr = z, ydot, 0 * z, FLAT
    best, cost = np.full(len(z), np.nan), np.full(len(z), np.inf)
    ctrl = {n: _full(fixed.get(n, 0.0), len(z)) for n in model.controls}
    for th in THETA_SCAN:
        z1, yd1, _, f = apex_step(model, z, ydot, y, np.full(len(z), th), terr, ctrl)
        e = np.hypot((z1 - zd) / zd, (yd1 - ydd) / ydd)
        better = (f == 0) & (e < cost)
        best[better], cost[better] = th, e[better]
    return best


def _full(v, n):
    v = np.asarray(v, float)
    return v.copy() if v.ndim else np.full(n, float(v))


def solve_gait(model, z, ydot, names, guess: dict, fixed: dict | None = None):
    """Fixed points F(w) = w on flat ground for every row: unknowns ``names`` from
    ``guess``; returns (unknowns, relative residual |e|)."""
    return batch_plan(model, z, ydot, 0 * z, (z, ydot), guess, names, FLAT, iters=30,
                      fixed=fixed)


def _alpha_guess(model, z, ydot, theta):
    """TD-SLIP alpha replacing the passive stance's energy loss (hip work ~ alpha sweep)."""
    z1, yd1, _, f = apex_step(model, z, ydot, 0 * z, theta, FLAT, {"alpha": 0 * z})
    loss = (z + 0.5 * ydot**2) - (z1 + 0.5 * yd1**2)
    guess = np.clip(2.0 * loss / np.maximum(2.0 * theta, 1e-3), -5.0, 5.0)
    return np.where(f == 0, guess, 0.0)


def gait_controls(name: str, z, ydot, k: float = PAPER_K, c: float = PAPER_C) -> dict:
    """Fixed-point controls making each apex (z, ydot) a periodic gait of model ``name``.

    SLIP (c = 0): theta_td.  TD-SLIP: (theta_td, alpha).  MD-SLIP: the eq 43 gait
    (:func:`mdslip_eq43`).  Returns arrays ``theta_td``, ``alpha``, ``C0``, ``C1``,
    ``residual`` (relative |F(w) - w|) and ``rho`` (max |lambda|, eq 38-39);
    ``theta_td`` is nan where no fixed point was found (|e| > FP_RTOL).
    """
    z, ydot = np.asarray(z, float), np.asarray(ydot, float)
    model = paper_model(name, k, c)
    zero = np.zeros_like(z)
    out = {"alpha": zero.copy(), "C0": zero.copy(), "C1": zero.copy()}
    if name == "MD-SLIP":
        out.update(mdslip_eq43(model, z, ydot))
    else:
        th0 = _best_scan(model, z, ydot, {})
        names = ("theta_td",) + tuple(model.controls)
        guess = {"theta_td": th0}
        if name == "TD-SLIP":
            guess["alpha"] = _alpha_guess(model, z, ydot, np.where(np.isfinite(th0), th0, 0.5))
        u, res = solve_gait(model, z, ydot, names, guess)
        out.update(u)
        out["residual"] = res
    bad = ~(out["residual"] <= FP_RTOL)
    out["theta_td"] = np.where(bad, np.nan, out["theta_td"])
    if "rho" not in out:
        ctrl = {n: out[n] for n in model.controls}
        out["rho"] = spectral_radius(apex_jacobian(model, z, ydot, out["theta_td"], ctrl))
    return out


#: eq 43 search: touchdown-angle offsets from the symmetric gait [rad]
EQ43_OFFSETS = np.arange(0.0, 0.3501, 0.025)


def mdslip_eq43(model, z, ydot, refine: int = 3) -> dict:
    """MD-SLIP gait minimising max|lambda| (eq 43) along each apex's fixed-point family.

    The family is parameterised by theta_td = theta_sym + delta; for each delta the
    fixed-point condition is solved for (C0, C1) (continuation from the symmetric
    gait C0 = C1 = 0), max|lambda| is taken from the central-difference Jacobian, the
    best delta on :data:`EQ43_OFFSETS` is refined by ``refine`` halvings of a
    pattern search.  Rows without a symmetric gait get theta_td = nan.
    """
    n = len(z)
    sym, res = symmetric_gait(model, z, ydot)
    ok = np.isfinite(sym)
    best = {"theta_td": sym.copy(), "C0": np.zeros(n), "C1": np.zeros(n),
            "residual": np.where(ok, res, np.inf), "rho": np.full(n, np.inf), "delta": np.zeros(n)}
    best["rho"][ok] = spectral_radius(apex_jacobian(model, z[ok], ydot[ok], sym[ok],
                                                    {"C0": np.zeros(ok.sum()),
                                                     "C1": np.zeros(ok.sum())}))
    warm = {"C0": np.zeros(n), "C1": np.zeros(n)}
    for d in EQ43_OFFSETS[1:]:
        cand = _family_point(model, z, ydot, sym, np.full(n, d), warm)
        _keep_better(best, cand, np.full(n, d))
        good = cand["residual"] <= FP_RTOL
        for key in warm:
            warm[key] = np.where(good, cand[key], warm[key])
    step = 0.5 * (EQ43_OFFSETS[1] - EQ43_OFFSETS[0])
    for _ in range(int(refine)):
        centre = best["delta"].copy()
        for sign in (-1.0, 1.0):
            d = np.maximum(centre + sign * step, 0.0)
            cand = _family_point(model, z, ydot, sym, d, {"C0": best["C0"], "C1": best["C1"]})
            _keep_better(best, cand, d)
        step *= 0.5
    best.pop("delta")
    return best


def symmetric_gait(model, z, ydot):
    """MD-SLIP symmetric gait (C0 = C1 = 0) per row: ``(theta_td, relative residual |e|)``.

    First the exact root of theta(t_b) = 0 (eqs 34-36, ``MDSLIP.symmetric_theta_td``),
    checked by one flat stride; only rows where that has no root or misses FP_RTOL fall
    back to the angle scan and least-squares solve (which alone stalls at |e| ~ 1e-3 for
    slow apexes, issue 8 D1).  ``theta_td`` is nan where neither gives a fixed point.
    """
    z, ydot = np.asarray(z, float), np.asarray(ydot, float)
    n = len(z)
    zero = {"C0": np.zeros(n), "C1": np.zeros(n)}
    th = np.full(n, np.nan)
    for i in range(n):
        if np.isfinite(z[i]) and np.isfinite(ydot[i]) and z[i] > 0 and ydot[i] > 0:
            th[i] = model.symmetric_theta_td(Apex(float(z[i]), float(ydot[i])))
    res = _residual(model, z, ydot, th, zero)
    need = ~(res <= FP_RTOL)
    if need.any():
        r = np.flatnonzero(need)
        fixed = {"C0": 0.0, "C1": 0.0}
        th0 = _best_scan(model, z[r], ydot[r], fixed)
        u, res2 = solve_gait(model, z[r], ydot[r], ("theta_td",), {"theta_td": th0}, fixed)
        better = res2 < np.where(np.isfinite(res[r]), res[r], np.inf)
        th[r[better]], res[r[better]] = u["theta_td"][better], res2[better]
    sym = np.where(res <= FP_RTOL, th, np.nan)
    return sym, res


def _residual(model, z, ydot, theta_td, controls):
    """Relative apex error |e| of one flat stride from (z, ydot) (inf where it fails)."""
    out = np.full(len(z), np.inf)
    ok = np.isfinite(theta_td)
    if ok.any():
        z1, yd1, _, f = apex_step(model, z[ok], ydot[ok], 0 * z[ok], theta_td[ok], FLAT,
                                  {k: v[ok] for k, v in controls.items()})
        e = np.hypot((z1 - z[ok]) / z[ok], (yd1 - ydot[ok]) / ydot[ok])
        out[ok] = np.where(f == 0, e, np.inf)
    return out


def _family_point(model, z, ydot, sym, delta, warm):
    """Fixed point with theta_td = sym + delta: solve (C0, C1); max|lambda| there."""
    n = len(z)
    out = {"theta_td": sym + delta, "C0": np.full(n, np.nan), "C1": np.full(n, np.nan),
           "residual": np.full(n, np.inf), "rho": np.full(n, np.nan)}
    r = np.flatnonzero(np.isfinite(sym))
    if r.size == 0:
        return out
    th = out["theta_td"][r]
    v, res = solve_gait(model, z[r], ydot[r], ("C0", "C1"),
                        {"C0": warm["C0"][r], "C1": warm["C1"][r]}, {"theta_td": th})
    out["C0"][r], out["C1"][r], out["residual"][r] = v["C0"], v["C1"], res
    g = r[res <= FP_RTOL]
    if g.size:
        out["rho"][g] = spectral_radius(apex_jacobian(model, z[g], ydot[g], out["theta_td"][g],
                                                      {"C0": out["C0"][g], "C1": out["C1"][g]}))
    return out


def _keep_better(best, cand, delta):
    """Replace rows of ``best`` where ``cand`` is a fixed point with a smaller max|lambda|."""
    better = (cand["residual"] <= FP_RTOL) & (cand["rho"] < best["rho"])
    for key in ("theta_td", "C0", "C1", "residual", "rho"):
        best[key] = np.where(better, cand[key], best[key])
    best["delta"] = np.where(better, delta, best["delta"])


def gait_controls_task(chunk: dict, k: float = PAPER_K, c: float = PAPER_C) -> dict:
    """Chunk task: :func:`gait_controls` for rows ``model`` (index), ``z0``, ``ydot0``."""
    n = len(chunk["z0"])
    keys = ("theta_td", "alpha", "C0", "C1", "residual", "rho")
    out = {key: np.full(n, np.nan) for key in keys}
    models = np.asarray(chunk["model"], int)
    for m in np.unique(models):
        idx = np.flatnonzero(models == m)
        g = gait_controls(MODELS[m], np.asarray(chunk["z0"], float)[idx],
                          np.asarray(chunk["ydot0"], float)[idx], k, c)
        for key in keys:
            out[key][idx] = g[key]
    return out
