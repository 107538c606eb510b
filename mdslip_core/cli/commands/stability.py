"""``mdslip fixed-points | stability-map | optimize``: Sect. 4 of the paper (Figs 5-10)."""
from __future__ import annotations

import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from mdslip_core.analysis.fixed_points import fixed_point
from mdslip_core.analysis.optimize import SPAN, max_stable_theta, mdslip_family, optimise_gait
from mdslip_core.analysis.stability import gait_stability, stability_map
from mdslip_core.cli.args import Formatter, bounded
from mdslip_core.cli.plotting import pyplot, save
from mdslip_core.cli.progress import factory
from mdslip_core.models import PAPER_C, PAPER_K, PAPER_MODELS, paper_model
from mdslip_core.models.mdslip import MDSLIP
from mdslip_core.state import Apex

Z_RANGE, YDOT_RANGE = (1.0, 2.0), (0.0, 3.2)   # Sect. 4 grid
K_SWEEP = (15.0, 20.0, 30.0, 36.0, 50.0, 70.0, 100.0)
DEFAULT_OUT = os.path.join("docs", "figures")


def common_options(p, n_default, n_quick):
    p.add_argument("--k", type=bounded(float, 1.0, 1e4), default=PAPER_K,
                   help="dimensionless leg stiffness")
    p.add_argument("--c", type=bounded(float, 0.0, 100.0), default=PAPER_C,
                   help="dimensionless damping of TD-SLIP/MD-SLIP (SLIP gaits use c = 0)")
    p.add_argument("--n", type=bounded(int, 2, 400), default=None,
                   help=f"grid points per axis (default {n_default}; {n_quick} with --quick)")
    p.add_argument("--quick", action="store_true", help="coarse grid for a fast look / CI")
    p.add_argument("--workers", type=bounded(int, 1, 256), default=os.cpu_count() or 1,
                   help="processes for the grid (concurrent.futures)")
    p.add_argument("--out", metavar="DIR", default=DEFAULT_OUT, help="output directory")
    p.add_argument("--progress", action="store_true", help="tqdm progress bars")
    p.set_defaults(n_default=n_default, n_quick=n_quick)


def grid_size(args) -> int:
    """Points per axis: ``--n``, else the command's quick or default size."""
    return args.n or (args.n_quick if args.quick else args.n_default)


def _grid(args):
    n = grid_size(args)
    z = np.linspace(*Z_RANGE, n)
    yd = np.linspace(*YDOT_RANGE, n + 1)[1:]  # ydot = 0 has no forward gait
    return z, yd


def add_commands(sub) -> None:
    p = sub.add_parser("fixed-points", formatter_class=Formatter,
                       help="periodic gaits of SLIP/TD-SLIP/MD-SLIP and Fig 5",
                       description="Fixed point (eq 37) of each model through the apex "
                                   "(--z, --ydot) with forward (eq 39, h=1e-5) and central "
                                   "eigenvalues; Fig 5 (symmetric MD-SLIP theta_td) on a grid.")
    p.add_argument("--z", type=bounded(float, 0.0, 100.0), default=1.2, help="apex height")
    p.add_argument("--ydot", type=bounded(float, 0.0, 100.0), default=2.0, help="apex speed")
    p.add_argument("--model", choices=PAPER_MODELS + ("all",), default="all")
    common_options(p, 40, 10)
    p.set_defaults(func=run_fixed_points)

    p = sub.add_parser("stability-map", formatter_class=Formatter,
                       help="stability regions, Figs 6-7, and a k sweep",
                       description="Linear stability of each model's gait over z_a in [1, 2], "
                                   "ydot_a in (0, 3.2]: Fig 6 (SLIP vs MD-SLIP), Fig 7 "
                                   "(TD-SLIP vs MD-SLIP); --k-sweep adds the stable fraction "
                                   "for k in [15, 100].  TD-SLIP costs ~2 s per grid point.")
    p.add_argument("--models", choices=PAPER_MODELS, nargs="+", default=list(PAPER_MODELS),
                   help="models to map (Fig 6 needs SLIP and MD-SLIP, Fig 7 TD-SLIP and MD-SLIP)")
    p.add_argument("--k-sweep", action="store_true", help="also sweep k (coarser grid)")
    p.add_argument("--k-values", type=bounded(float, 1.0, 1e4), nargs="+", default=K_SWEEP)
    p.add_argument("--k-n", type=bounded(int, 2, 100), default=None,
                   help="grid per axis of the k sweep (default 8; 4 with --quick)")
    common_options(p, 20, 5)
    p.set_defaults(func=run_stability_map)

    p = sub.add_parser("optimize", formatter_class=Formatter,
                       help="eq 43 asymmetric MD-SLIP gaits, Figs 8-10",
                       description="Along the MD-SLIP family of gaits through an apex "
                                   "(theta_td free, C0, C1 solved), Fig 8 plots |lambda| vs "
                                   "theta_td; eq 43 minimises max|lambda|.  Figs 9-10: the "
                                   "largest stable theta_td and the td/lo angle bisector "
                                   "over the grid.")
    p.add_argument("--z", type=bounded(float, 0.0, 100.0), default=1.02, help="Fig 8 apex z")
    p.add_argument("--ydot", type=bounded(float, 0.0, 100.0), default=2.3,
                   help="Fig 8 apex speed")
    p.add_argument("--span", type=bounded(float, 0.01, 1.0), default=SPAN,
                   help="theta_td range above the symmetric angle searched [rad]")
    common_options(p, 16, 5)
    p.set_defaults(func=run_optimize)


# -- helpers --------------------------------------------------------------------------------
def _save(fig, out, name):
    return str(save(fig, os.path.join(out, name), announce=True))


def _pool_map(func, jobs, workers, desc, progress):
    from tqdm import tqdm
    bar = dict(total=len(jobs), desc=desc, disable=not progress)
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(min(workers, len(jobs))) as pool:
            return list(tqdm(pool.map(func, jobs), **bar))
    return [func(j) for j in tqdm(jobs, **bar)]


def _heat(ax, z, yd, values, label, **kw):
    m = ax.pcolormesh(yd, z, values, shading="nearest", **kw)
    ax.set_xlabel(r"apex speed $\dot y_a$")
    ax.set_ylabel(r"apex height $z_a$")
    ax.figure.colorbar(m, ax=ax, label=label)


# -- fixed-points ---------------------------------------------------------------------------
def _symmetric_row(job):
    k, z, ydots = job
    model = MDSLIP(k)
    return [model.symmetric_theta_td(Apex(z, yd)) for yd in ydots]


def run_fixed_points(args) -> int:
    apex = Apex(args.z, args.ydot)
    names = PAPER_MODELS if args.model == "all" else (args.model,)
    print(f"fixed points through apex z={apex.z:g}, ydot={apex.ydot:g} (k={args.k:g})")
    print(f"{'model':8s} {'theta_td[deg]':>13s} {'controls':30s} {'residual':>9s} "
          f"{'|lam| forward':>18s} {'|lam| central':>18s}")
    for name in names:
        model = paper_model(name, args.k, args.c)
        fp = fixed_point(model, apex)
        ctrl = ", ".join(f"{k}={v:.5g}" for k, v in fp.controls.items()) or "-"
        if not fp.ok:
            print(f"{name:8s} {'no fixed point':>13s} ({fp.message or fp.residual})")
            continue
        lam = [np.sort(np.abs(gait_stability(model, fp, m).eigenvalues))
               for m in ("forward", "central")]
        print(f"{name:8s} {math.degrees(fp.theta_td):13.5f} {ctrl:30s} {fp.residual:9.1e} "
              f"{lam[0][0]:8.5f} {lam[0][1]:9.5f} {lam[1][0]:8.5f} {lam[1][1]:9.5f}")
    z, yd = _grid(args)
    theta = np.array(_pool_map(_symmetric_row, [(args.k, float(v), list(yd)) for v in z],
                               args.workers, "Fig 5", args.progress))
    os.makedirs(args.out, exist_ok=True)
    np.savez(os.path.join(args.out, "fig05_symmetric_theta.npz"), z=z, ydot=yd, theta_td=theta)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4))
    _heat(ax, z, yd, np.degrees(theta), r"symmetric $\theta_{td}$ [deg]", cmap="viridis")
    ax.set_title(f"Fig 5: MD-SLIP symmetric gaits, C0 = C1 = 0, k = {args.k:g}")
    _save(fig, args.out, "fig05_symmetric_theta.png")
    return 0


# -- stability-map --------------------------------------------------------------------------
_CATS = ("both stable", "only MD-SLIP stable", "only {other} stable", "both unstable", "no gait")
_COLORS = ("#4caf50", "#2196f3", "#222222", "#e53935", "#ffffff")


def _categories(rho_other, rho_md):
    """Fig 6/7 classes (index into _CATS) per grid point; nan rho = no gait."""
    s_o, s_m = rho_other < 1.0, rho_md < 1.0  # nan compares False
    cat = np.full(rho_md.shape, 4)
    cat[np.isfinite(rho_other) | np.isfinite(rho_md)] = 3
    cat[s_o & s_m] = 0
    cat[s_m & ~s_o] = 1
    cat[s_o & ~s_m] = 2
    return cat


def _category_plot(z, yd, cat, other, title, out, name):
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.pcolormesh(yd, z, cat, shading="nearest", cmap=ListedColormap(_COLORS), vmin=-0.5,
                  vmax=4.5)
    ax.set_xlabel(r"apex speed $\dot y_a$")
    ax.set_ylabel(r"apex height $z_a$")
    ax.set_title(title)
    labels = [c.format(other=other) for c in _CATS]
    ax.legend([Patch(fc=c, ec="k") for c in _COLORS], labels, fontsize=7, loc="upper left",
              bbox_to_anchor=(1.01, 1.0))
    return _save(fig, out, name)


def _fractions(maps):
    return {n: float(np.mean(m["rho"] < 1.0)) for n, m in maps.items()}


def run_stability_map(args) -> int:
    z, yd = _grid(args)
    maps = {n: stability_map(n, z, yd, args.k, args.c, workers=args.workers,
                             progress=factory(args.progress)) for n in args.models}
    os.makedirs(args.out, exist_ok=True)
    np.savez(os.path.join(args.out, f"stability_map_k{args.k:g}.npz"), z=z, ydot=yd,
             **{f"rho_{n}": m["rho"] for n, m in maps.items()},
             **{f"theta_{n}": m["theta_td"] for n, m in maps.items()})
    for other, fig_no in (("SLIP", 6), ("TD-SLIP", 7)):
        if other not in maps or "MD-SLIP" not in maps:
            continue
        md = maps["MD-SLIP"]["rho"]
        cat = _categories(maps[other]["rho"], md)
        _category_plot(z, yd, cat, other, f"Fig {fig_no}: {other} vs MD-SLIP, k = {args.k:g}",
                       args.out, f"fig{fig_no:02d}_{other.lower().replace('-', '')}_vs_mdslip.png")
        counts = {c.format(other=other): int(np.sum(cat == i)) for i, c in enumerate(_CATS)}
        print(f"Fig {fig_no} ({z.size}x{yd.size} grid): {counts}")
    print("stable fraction of the grid:", {n: round(f, 3) for n, f in _fractions(maps).items()})
    print("grid points without a gait:",
          {n: int(np.isnan(m["rho"]).sum()) for n, m in maps.items()})
    if args.k_sweep:
        _k_sweep(args)
    return 0


def _k_sweep(args):
    n = args.k_n or (4 if args.quick else 8)
    z = np.linspace(*Z_RANGE, n)
    yd = np.linspace(*YDOT_RANGE, n + 1)[1:]
    rows = []
    for k in args.k_values:
        maps = {m: stability_map(m, z, yd, k, args.c, workers=args.workers,
                                 progress=factory(args.progress)) for m in args.models}
        rows.append([k] + [_fractions(maps)[m] for m in args.models])
        print(f"k={k:g}: stable fraction " + ", ".join(
            f"{m} {f:.3f}" for m, f in zip(args.models, rows[-1][1:], strict=True)))
    rows = np.array(rows)
    path = os.path.join(args.out, "stability_k_sweep.csv")
    np.savetxt(path, rows, delimiter=",", header="k," + ",".join(args.models), comments="")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for i, m in enumerate(args.models):
        ax.plot(rows[:, 0], rows[:, i + 1], "o-", label=m)
    ax.set_xlabel("dimensionless stiffness k")
    ax.set_ylabel(f"stable fraction of the {n}x{n} grid")
    ax.set_ylim(-0.02, 1.02)
    ax.legend()
    ax.set_title("Stability region size vs k")
    _save(fig, args.out, "fig06_k_sweep.png")


# -- optimize -------------------------------------------------------------------------------
def _max_theta_row(job):
    k, c, z, ydots, span = job
    model = MDSLIP(k, c)
    out = []
    for yd in ydots:
        apex = Apex(z, yd)
        g = max_stable_theta(model, apex, span=span)
        sym = model.symmetric_theta_td(apex)
        out.append((sym, g.theta_td if g else math.nan, g.bisector if g else math.nan))
    return out


def run_optimize(args) -> int:
    model = MDSLIP(args.k, args.c)
    apex = Apex(args.z, args.ydot)
    sym = model.symmetric_theta_td(apex)
    if not math.isfinite(sym):
        raise ValueError(f"no symmetric MD-SLIP gait through z={args.z}, ydot={args.ydot}")
    n8 = 25 if args.quick else 80
    thetas = np.linspace(max(sym - 0.1, 1e-3), sym + args.span, n8)
    fam = mdslip_family(model, apex, thetas)
    lam = np.array([np.sort(np.abs(g.stability.eigenvalues)) if g else [np.nan] * 2
                    for g in fam])
    best = optimise_gait(model, apex, span=args.span)
    top = max_stable_theta(model, apex, span=args.span)
    print(f"apex z={args.z:g}, ydot={args.ydot:g}: symmetric theta_td = "
          f"{math.degrees(sym):.4f} deg")
    if best is not None:
        print(f"eq 43 optimum: theta_td = {math.degrees(best.theta_td):.4f} deg, "
              + ", ".join(f"{k}={v:.6g}" for k, v in best.controls.items())
              + f", max|lambda| = {best.rho:.6f}")
    if top is not None:
        print(f"largest stable theta_td = {math.degrees(top.theta_td):.4f} deg "
              f"(+{math.degrees(top.theta_td - sym):.3f} deg), bisector = "
              f"{math.degrees(top.bisector):.4f} deg")
    os.makedirs(args.out, exist_ok=True)
    np.savetxt(os.path.join(args.out, "fig08_family.csv"),
               np.column_stack([thetas, lam]), delimiter=",",
               header="theta_td,abs_lambda_small,abs_lambda_large", comments="")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    deg = np.degrees(thetas)
    ax.plot(deg, lam[:, 1], "g-", label=r"$|\lambda_1|$")
    ax.plot(deg, lam[:, 0], "b-", label=r"$|\lambda_2|$")
    ax.axhline(1.0, color="r", ls=":", label="stability boundary")
    ax.axvline(math.degrees(sym), color="0.5", ls="--", lw=0.8, label="symmetric gait")
    if best is not None:
        ax.plot(math.degrees(best.theta_td), best.rho, "k*", label="eq 43 optimum")
    ax.set_xlabel(r"touchdown angle $\theta_{td}$ [deg]")
    ax.set_ylabel(r"$|\lambda|$")
    ax.set_ylim(0, 2)
    ax.legend(fontsize=7)
    ax.set_title(f"Fig 8: MD-SLIP gait family, z_a = {args.z:g}, ydot_a = {args.ydot:g}")
    _save(fig, args.out, "fig08_eigenvalues.png")
    _optimize_grid(args)
    return 0


def _optimize_grid(args):
    z, yd = _grid(args)
    rows = _pool_map(_max_theta_row, [(args.k, args.c, float(v), list(yd), args.span)
                                      for v in z], args.workers, "Figs 9-10", args.progress)
    arr = np.array(rows)  # (nz, nyd, 3): symmetric, max stable theta, bisector
    np.savez(os.path.join(args.out, "fig09_fig10_grid.npz"), z=z, ydot=yd,
             theta_sym=arr[..., 0], theta_max=arr[..., 1], bisector=arr[..., 2])
    gain = np.degrees(arr[..., 1] - arr[..., 0])
    print(f"largest stable theta_td above the symmetric one: max {np.nanmax(gain):.2f} deg, "
          f"median {np.nanmedian(gain):.2f} deg over {np.isfinite(gain).sum()} grid points")
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    _heat(axes[0], z, yd, np.degrees(arr[..., 1]), r"max stable $\theta_{td}$ [deg]")
    axes[0].set_title("Fig 9: largest stable touchdown angle")
    _heat(axes[1], z, yd, gain, r"$\theta_{max} - \theta_{sym}$ [deg]", cmap="magma")
    axes[1].set_title("gain over the symmetric gait (Fig 5)")
    _save(fig, args.out, "fig09_max_theta.png")
    fig, ax = plt.subplots(figsize=(5.5, 4))
    _heat(ax, z, yd, np.degrees(arr[..., 2]), r"$(\theta_{td} + \theta_{lo})/2$ [deg]",
          cmap="plasma")
    ax.set_title("Fig 10: angle bisector at the largest stable theta_td")
    _save(fig, args.out, "fig10_bisector.png")
