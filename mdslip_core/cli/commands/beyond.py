"""Beyond the paper, on MD-SLIP gaits:

* ``mdslip friction``: the friction and normal force the gaits need.  For every apex of the
  paper's IC box the eq 43 gait (``campaigns.gaits.gait_controls``) and the symmetric gait
  are evaluated with :func:`mdslip_core.analysis.contact.gait_friction`;
* ``mdslip torque-off``: Sect. 3.4's "turn the torque off to avoid negative work" against the
  paper's law, stability and cost of transport
  (:func:`mdslip_core.analysis.torque_off.compare_torque_off`).
"""
from __future__ import annotations

import json
import os

import numpy as np

from mdslip_core.analysis.contact import gait_friction
from mdslip_core.analysis.torque_off import compare_torque_off
from mdslip_core.campaigns.common import YDOT_RANGE, Z_RANGE
from mdslip_core.campaigns.gaits import gait_controls
from mdslip_core.cli.args import Formatter
from mdslip_core.cli.commands.stability import (
    _heat,
    _pool_map,
    _save,
    common_options,
    grid_size,
)
from mdslip_core.cli.plotting import pyplot
from mdslip_core.models import PAPER_C, PAPER_K, paper_model
from mdslip_core.state import Apex

FIELDS = ("mu_liftoff", "n_liftoff", "tau_liftoff", "n_min", "tensile_fraction", "mu_max")


def add_commands(sub) -> None:
    p = sub.add_parser("friction", formatter_class=Formatter,
                       help="friction and normal force needed by the eq 43 gaits",
                       description="Ground reaction (N, T) along the stance of the MD-SLIP "
                                   "eq 43 gait and of the symmetric gait through each apex of "
                                   "the IC box: |T/N| at liftoff, where the leg force is zero "
                                   "but the hip torque is not, and whether N turns negative "
                                   "(a contact that would have to pull the toe).")
    common_options(p, 20, 5)
    p.set_defaults(func=run_friction)

    p = sub.add_parser("torque-off", formatter_class=Formatter,
                       help="Sect. 3.4 option: hip torque off when it would do negative work",
                       description="For apexes on an n x n grid of the IC box: the paper's "
                                   "eq 43 gait against the torque-off model's gait at the same "
                                   "theta_td and its most stable gait, with max|lambda|, hip "
                                   "work and cost of transport.  About 15-30 s per apex.")
    common_options(p, 3, 2)
    p.set_defaults(func=run_torque_off)


def _friction_row(job):
    """{'eq43' | 'symmetric': {field: array over yd}} at apex height z."""
    z, yd, k, c = job
    model = paper_model("MD-SLIP", k, c)
    gait = gait_controls("MD-SLIP", np.full(len(yd), z), yd, k, c)
    out = {g: {f: np.full(len(yd), np.nan) for f in FIELDS} for g in ("eq43", "symmetric")}
    for i, v in enumerate(yd):
        apex = Apex(float(z), float(v))
        cases = {"symmetric": (model.symmetric_theta_td(apex), 0.0, 0.0),
                 "eq43": (gait["theta_td"][i], gait["C0"][i], gait["C1"][i])}
        for name, (th, c0, c1) in cases.items():
            d = gait_friction(model, apex, th, c0, c1) if np.isfinite(th) else None
            for f in FIELDS if d is not None else ():
                out[name][f][i] = getattr(d, f)
    return out


def friction_grid(z, yd, k: float = PAPER_K, c: float = PAPER_C, workers: int = 1,
                  progress: bool = False):
    """{'eq43' | 'symmetric': {field: (len(z), len(yd)) array}} (nan where no gait); rows
    of equal z run on ``workers`` processes."""
    jobs = [(float(v), np.asarray(yd, float), k, c) for v in z]
    rows = _pool_map(_friction_row, jobs, workers, "friction", progress)
    return {g: {f: np.stack([r[g][f] for r in rows]) for f in FIELDS} for g in rows[0]}


def summary(grid: dict) -> dict:
    """Per gait kind: gaits, tensile share, quantiles of mu_liftoff and n_liftoff."""
    out = {}
    for name, d in grid.items():
        ok = np.isfinite(d["mu_liftoff"])
        mu, n = d["mu_liftoff"][ok], d["n_liftoff"][ok]
        out[name] = {"gaits": int(ok.sum()), "tensile_share": float(np.mean(d["n_min"][ok] < 0)),
                     "mu_liftoff_p10_50_90": [float(x) for x in np.percentile(mu, [10, 50, 90])],
                     "mu_liftoff_max": float(mu.max()),
                     "n_liftoff_min": float(n.min()),
                     "tensile_fraction_max": float(d["tensile_fraction"][ok].max()),
                     "mu_max_p50_finite": float(np.median(d["mu_max"][ok][
                         np.isfinite(d["mu_max"][ok])])) if np.isfinite(d["mu_max"][ok]).any()
                     else float("nan")}
    return out


def run_friction(args) -> int:
    z = np.linspace(*Z_RANGE, grid_size(args))
    yd = np.linspace(*YDOT_RANGE, grid_size(args))
    grid = friction_grid(z, yd, args.k, args.c, args.workers, args.progress)
    s = summary(grid)
    for name, row in s.items():
        p10, p50, p90 = row["mu_liftoff_p10_50_90"]
        print(f"{name:9s} gaits {row['gaits']:5d}  tensile (N < 0 before liftoff) "
              f"{100 * row['tensile_share']:5.1f} %  |T/N| at liftoff p10/50/90 "
              f"{p10:.3g}/{p50:.3g}/{p90:.3g} (max {row['mu_liftoff_max']:.3g})  "
              f"min N_lo {row['n_liftoff_min']:.3g} m g")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "friction.json"), "w") as fh:
        json.dump({"k": args.k, "c": args.c, "z": z.tolist(), "ydot": yd.tolist(),
                   "summary": s, **{g: {f: v.tolist() for f, v in d.items()}
                                    for g, d in grid.items()}}, fh, allow_nan=True)
    _figure(z, yd, grid, args.out)
    return 0


def _figure(z, yd, grid, out):
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    _heat(ax[0], z, yd, np.log10(grid["eq43"]["mu_liftoff"]),
          r"$\log_{10}|T/N|$ at liftoff, eq 43 gait", cmap="viridis")
    lim = np.nanmax(np.abs(grid["eq43"]["n_liftoff"]))
    _heat(ax[1], z, yd, grid["eq43"]["n_liftoff"], r"$N$ at liftoff [m g], eq 43 gait "
          "(< 0: tensile)", cmap="RdBu", vmin=-lim, vmax=lim)
    _heat(ax[2], z, yd, np.log10(grid["symmetric"]["mu_max"]),
          r"$\log_{10}\max|T/N|$ over the stance, symmetric gait", cmap="viridis")
    return _save(fig, out, "friction.png")


# -- torque-off -----------------------------------------------------------------------------
TORQUE_OFF_BOX = ((1.2, 1.8), (1.0, 3.0))  #: apex grid (z, ydot) of ``mdslip torque-off``


def _compare(job):
    z, yd, k, c = job
    return compare_torque_off(Apex(z, yd), k, c)


def run_torque_off(args) -> int:
    (z0, z1), (y0, y1) = TORQUE_OFF_BOX
    n = grid_size(args)
    jobs = [(float(z), float(yd), args.k, args.c) for z in np.linspace(z0, z1, n)
            for yd in np.linspace(y0, y1, n)]
    rows = _pool_map(_compare, jobs, args.workers, "torque-off", args.progress)
    print(f"{'z':>5s} {'ydot':>5s} | {'gait':14s} {'theta_td':>8s} {'C0':>8s} {'C1':>8s} "
          f"{'max|lam|':>8s} {'hip W':>7s} {'neg hip':>7s} {'CoT':>7s}")
    for (z, yd, _, _), r in zip(jobs, rows, strict=True):
        for name, g in (r or {}).items():
            if g is None:
                print(f"{z:5.2f} {yd:5.2f} | {name:14s} not found")
                continue
            print(f"{z:5.2f} {yd:5.2f} | {name:14s} {g['theta_td']:8.4f} {g['C0']:8.4f} "
                  f"{g['C1']:8.4f} {g['rho']:8.4f} {g['hip']:7.4f} {g['hip_negative']:7.4f} "
                  f"{g['cot']:7.4f}")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "torque_off.json"), "w") as fh:
        json.dump({"k": args.k, "c": args.c, "apexes": [j[:2] for j in jobs], "gaits": rows},
                  fh, allow_nan=True)
    _torque_off_figure(jobs, rows, args.out)
    return 0


def _torque_off_figure(jobs, rows, out):
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    kinds = (("paper", "eq 43 (paper law)", "o"), ("off_same_theta", "torque off, same "
             r"$\theta_{td}$", "s"), ("off_best", "torque off, most stable", "^"))
    x = np.arange(len(jobs))
    for key, label, marker in kinds:
        for a, field in zip(ax, ("rho", "cot"), strict=True):
            v = [r[key][field] if r and r.get(key) else np.nan for r in rows]
            a.plot(x, v, marker, label=label)
    for a, label in zip(ax, (r"max$|\lambda|$", "cost of transport"), strict=True):
        a.set_xticks(x, [f"{j[0]:.2g},{j[1]:.2g}" for j in jobs], rotation=60, fontsize=7)
        a.set_xlabel(r"apex ($z_a$, $\dot y_a$)")
        a.set_ylabel(label)
    ax[0].axhline(1.0, color="k", lw=0.6)
    ax[0].legend(fontsize=8)
    return _save(fig, out, "torque_off.png")
