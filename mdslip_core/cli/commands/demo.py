"""``mdslip hop``: an MD-SLIP hopping run from the command line (apexes + plot)."""
from __future__ import annotations

import argparse
import os

import numpy as np

from mdslip_core.cli.plotting import pyplot, save
from mdslip_core.models.mdslip import MDSLIP
from mdslip_core.state import Apex
from mdslip_core.validate import check_finite


def add_commands(sub) -> None:
    p = sub.add_parser("hop", help="hop MD-SLIP on flat ground from an apex, print apexes, plot",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--z", type=float, default=1.2, help="initial apex height [r0]")
    p.add_argument("--ydot", type=float, default=1.5, help="initial apex speed [sqrt(g r0)]")
    p.add_argument("--k", type=float, default=36.0, help="dimensionless stiffness")
    p.add_argument("--c", type=float, default=0.96, help="dimensionless damping")
    p.add_argument("--C0", type=float, default=0.0, help="radial control parameter (eq 13)")
    p.add_argument("--C1", type=float, default=0.0, help="angular control parameter (eq 20)")
    p.add_argument("--theta-td", type=float, default=None,
                   help="touchdown angle [rad]; default: the symmetric gait (eqs 34-36)")
    p.add_argument("--strides", type=int, default=10, help="number of strides")
    p.add_argument("--out", default="out", help="directory for hop.png")
    p.set_defaults(func=run)


def run(args) -> int:
    if not 1 <= args.strides <= 10000:
        raise ValueError(f"--strides must be in [1, 10000], got {args.strides}")
    model = MDSLIP(args.k, args.c)
    apex = Apex(check_finite("--z", args.z, 0.0), check_finite("--ydot", args.ydot, 0.0))
    theta = model.symmetric_theta_td(apex) if args.theta_td is None else args.theta_td
    if not np.isfinite(theta):
        raise ValueError(f"no symmetric gait through apex z={apex.z}, ydot={apex.ydot}")
    print(f"MD-SLIP k={model.k} c={model.c} theta_td={theta:.6f} rad C0={args.C0} C1={args.C1}")
    print(f"{'stride':>6} {'z':>12} {'ydot':>12} {'y':>12} {'work_leg':>10} {'work_hip':>10}")
    print(f"{0:6d} {apex.z:12.8f} {apex.ydot:12.8f} {apex.y:12.6f}")
    paths = []
    for i in range(1, args.strides + 1):
        res = model.apex_map(apex, theta, trajectory=True, C0=args.C0, C1=args.C1)
        if not res.ok:
            print(f"stride {i}: failed ({res.failure.name})")
            return 1
        apex = res.apex
        paths.append(res.trajectory)
        print(f"{i:6d} {apex.z:12.8f} {apex.ydot:12.8f} {apex.y:12.6f} "
              f"{res.work['leg']:10.5f} {res.work['hip']:10.5f}")
    _plot(paths, os.path.join(args.out, "hop.png"))
    return 0


def _plot(paths, path) -> None:
    fig, ax = pyplot().subplots(figsize=(9, 3))
    for tr in paths:
        st = tr["phase"] == 1
        ax.plot(tr["y"], tr["z"], "k-", lw=1)
        ax.plot(tr["y"][st], tr["z"][st], "r-", lw=2)
        ax.plot(*tr["toe"], "b^")
    ax.axhline(0.0, color="0.5")
    ax.set(xlabel="y [r0]", ylabel="z [r0]", title="MD-SLIP body path (red: stance)")
    ax.set_aspect("equal")
    save(fig, path, dpi=120, announce=True)
