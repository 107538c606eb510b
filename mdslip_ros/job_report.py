"""The main job's report: the apex table and the eqs 44-46 tracking errors printed,
``apexes.csv``, ``apex_tracking.png`` (apex height and speed per stride, ground height at
each touchdown) and ``body_path.png`` (Fig 14 style) written (used by ``stack``)."""
from __future__ import annotations

import os

import numpy as np

from mdslip_core.analysis.deadbeat import tracking_errors
from mdslip_core.state import Apex

from . import conversions as cv


def report(apexes, target: Apex, p, out: str, trail=None) -> dict:
    """Print the apex table and the eqs 44-46 errors; write CSV and PNGs to ``out``."""
    err = tracking_errors(apexes[1:], target)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "apexes.csv"), "w") as f:
        f.write("stride,x_m,z_m,xdot_mps\n")
        for i, a in enumerate(apexes):
            f.write(f"{i},{cv.si(a.y, 'length', p):.9g},{cv.si(a.z, 'length', p):.9g},"
                    f"{cv.si(a.ydot, 'velocity', p):.9g}\n")
    print(f"{'stride':>6} {'x [m]':>10} {'z [m]':>9} {'xdot [m/s]':>11}")
    for i, a in enumerate(apexes):
        print(f"{i:6d} {cv.si(a.y, 'length', p):10.4f} {cv.si(a.z, 'length', p):9.5f} "
              f"{cv.si(a.ydot, 'velocity', p):11.5f}")
    print("P_z = {P_z:.4f} %, P_ydot = {P_ydot:.4f} %, P_a = {P_a:.4f} %".format(**err))
    toes = trail.toes(p.gravity) if trail is not None else []
    if toes:
        zs = [cv.si(a.z, "length", p) for a in apexes]
        print(f"touchdowns on ground from {min(t[1] for t in toes):.3f} to "
              f"{max(t[1] for t in toes):.3f} m; apex heights {min(zs):.4f} to {max(zs):.4f} m")
    _plot(apexes, target, p, err, os.path.join(out, "apex_tracking.png"), toes)
    if trail is not None and trail.path and trail.profile:
        _plot_path(apexes, trail, toes, p, os.path.join(out, "body_path.png"))
    return err


def _plot(apexes, target, p, err, path, toes=()):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = range(len(apexes))
    rows = 3 if toes else 2
    fig, ax = plt.subplots(rows, 1, sharex=True, figsize=(7, 2.4 * rows + 0.4))
    for axis, vals, ref, label in (
            (ax[0], [cv.si(a.z, "length", p) for a in apexes], cv.si(target.z, "length", p),
             "apex height z [m]"),
            (ax[1], [cv.si(a.ydot, "velocity", p) for a in apexes],
             cv.si(target.ydot, "velocity", p), "apex speed xdot [m/s]")):
        axis.plot(n, vals, "o-", label="ROS stack")
        axis.axhline(ref, ls="--", color="k", label="target")
        axis.set_ylabel(label)
        axis.legend()
    if toes:  # the ground each stride met: touchdown k comes before apex k + 1
        k = [i + 1 for i in range(len(toes)) if i + 1 < len(apexes)]
        ax[2].bar(k, [toes[i - 1][1] for i in k], color="0.6")
        ax[2].axhline(0.0, color="k", lw=0.8)
        ax[2].set_ylabel("ground at touchdown [m]")
    ax[-1].set_xlabel("stride")
    ax[0].set_title("P_z = {P_z:.3g} %, P_ydot = {P_ydot:.3g} %, P_a = {P_a:.3g} %".format(**err))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_path(apexes, trail, toes, p, path):
    """Fig 14 style: the body path (from hopper/odom) over the ground (terrain/profile),
    apexes and touchdown points marked; vertical scale exaggerated."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x = [q[1] for q in trail.path]
    z = [q[2] for q in trail.path]
    lo, hi = min(x) - 0.5, max(x) + 0.5
    px, pz = [q[0] for q in trail.profile], [q[1] for q in trail.profile]
    gx = [lo, *(v for v in px if lo < v < hi), hi]  # the window's ends too (level profiles)
    gz = [float(v) for v in np.interp(gx, px, pz)]
    base = min(gz) - 0.1 * p.rest_length
    fig, ax = plt.subplots(figsize=(12, 3.6))
    ax.fill_between(gx, gz, base, color="0.85", label="ground (terrain/profile)")
    ax.plot(gx, gz, color="0.3", lw=1)
    ax.plot(x, z, color="C0", lw=1.2, label="body (hopper/odom)")
    ax.plot([cv.si(a.y, "length", p) for a in apexes], [cv.si(a.z, "length", p) for a in apexes],
            "v", color="C3", ms=5, label="apexes (hopper/apex)")
    if toes:
        ax.plot([t[0] for t in toes], [t[1] for t in toes], "^", color="C2", ms=5,
                label="touchdowns (toe)")
    ax.set_ylim(base, max(z) + 0.15 * p.rest_length)
    ax.set_xlim(lo, hi)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m] (exaggerated)")
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), fontsize=8, ncol=4,
              frameon=False, title=f"body path over the ground, {len(apexes) - 1} strides")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
