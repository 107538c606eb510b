"""The report's figures: Fig 13 (block diagram), Fig 14 (deadbeat runs on terrain 3) and
the domain-of-attraction maps."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mdslip_core.campaigns.tasks import MODELS
from mdslip_core.cli.plotting import pyplot, save


def fig13(path: Path) -> Path:
    """Block diagram of the deadbeat loop (Fig 13)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 2.6))
    boxes = {"w_d": (0.02, "desired apex\n$w^d=(z_a^d,\\dot y_a^d)$"),
             "inv": (0.30, "inverse apex map\n$(F_a^a)^{-1}(w_i, w^d)$"),
             "plant": (0.60, "one stride of the model\non the terrain"),
             "out": (0.86, "apex\n$w_{i+1}$")}
    for x, text in boxes.values():
        ax.text(x + 0.06, 0.6, text, ha="center", va="center", fontsize=9,
                bbox={"boxstyle": "round", "fc": "w", "ec": "k"})
    arrow = {"arrowstyle": "->", "lw": 1.2}
    for a, b, label in ((0.155, 0.265, ""), (0.485, 0.555, "$u$"), (0.765, 0.835, "")):
        ax.annotate("", (b, 0.6), (a, 0.6), arrowprops=arrow)
        ax.text(0.5 * (a + b), 0.68, label, ha="center")
    ax.annotate("", (0.36, 0.45), (0.92, 0.45), arrowprops={**arrow, "connectionstyle":
                                                           "bar,fraction=-0.25"})
    ax.text(0.64, 0.08, "$w_i$ (next stride: $i \\leftarrow i+1$)", ha="center", fontsize=9)
    ax.text(0.22, 0.9, "SLIP: $u=\\theta_{td}$;  TD-SLIP: $(\\theta_{td},\\alpha)$;  "
            "MD-SLIP: $(C_0,C_1)$ with $\\theta_{td}$ = symmetric angle of $w_i$",
            ha="left", fontsize=8)
    ax.set_axis_off()
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    return save(fig, path)


def fig14(data_path: Path, path: Path) -> Path | None:
    """Fig 14: blind deadbeat runs of the three models on terrain 3, target (1.5, 3.2)."""
    if not data_path.exists():
        return None
    from mdslip_core.campaigns.tasks import FIG14, paper_terrain
    plt = pyplot()
    data = np.load(data_path)
    fig, ax = plt.subplots(figsize=(9, 3.4))
    style = {"SLIP": ("b-.", "bD"), "TD-SLIP": ("m:", "m*"), "MD-SLIP": ("r-", "rx")}
    y_max = 0.0
    for m in MODELS:
        key = m.replace("-", "")
        path_ = data[f"{key}_path"]
        apex = data[f"{key}_apex"]
        ax.plot(path_[0], path_[1], style[m][0], lw=1.2, label=m)
        ax.plot(apex[0], apex[1], style[m][1], ms=6)
        if path_.size:
            y_max = max(y_max, float(np.nanmax(path_[0])))
    yy = np.linspace(0, max(y_max, 1.0), 800)
    ax.plot(yy, paper_terrain(FIG14["terrain"]).height(yy), "k-", lw=1)
    ax.axhline(FIG14["target"][0], color="k", ls="--", lw=0.8)
    ax.set(xlabel="y [r0]", ylabel="z [r0]", title="Deadbeat control on terrain 3, desired "
           f"z = {FIG14['target'][0]}, ydot = {FIG14['target'][1]} (blind planner)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    return save(fig, path)


def doa_figure(out: Path, summary: dict, path: Path) -> Path | None:
    """Three panels: converged / survived only / fell, per model, over the apex grid."""
    plt = pyplot()
    files = [(m, out / f"doa_{m}.npz") for m in MODELS]
    if not any(f.exists() for _, f in files):
        return None
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4), sharey=True)
    for ax, (m, f) in zip(axes, files, strict=True):
        ax.set_title(m)
        ax.set_xlabel("apex speed ydot [sqrt(g r0)]")
        if not f.exists():
            ax.text(0.5, 0.5, "no gait", ha="center", transform=ax.transAxes)
            continue
        d = np.load(f)
        cls = np.where(d["converged"], 2, np.where(d["survived"], 1, 0))
        zs, ys = np.unique(d["z0"]), np.unique(d["ydot0"])
        img = cls.reshape(zs.size, ys.size)
        ax.pcolormesh(ys, zs, img, vmin=0, vmax=2, cmap="RdYlGn", shading="nearest")
        g = summary["models"][m]["gait"]
        ax.plot(g["ydot"], g["z"], "k*", ms=10)
    axes[0].set_ylabel("apex height z [r0]")
    fig.suptitle("Domain of attraction (green: converges to the gait *, yellow: keeps "
                 "hopping without converging, red: falls)", fontsize=9)
    return save(fig, path)


def family_figure(data: dict, path, bins: int = 24):
    """Issue 9: Table 4 failure rate per model against the terrain's dominant wavelength
    (one point per terrain and realization; the fixed terrains ringed) and against the
    ratio of each IC's stride length to the terrain period (periodic realizations)."""
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    per = data["per_terrain"]
    for m, name in enumerate(MODELS):
        sel = per[:, 0] == m
        fam, fixed = sel & (per[:, 2] >= 0), sel & (per[:, 2] < 0)
        a1.scatter(per[fam, 3], per[fam, 5], s=14, color=f"C{m}", alpha=0.7, label=name)
        a1.scatter(per[fixed, 3], per[fixed, 5], s=60, facecolors="none",
                   edgecolors=f"C{m}", lw=1.2)
        ok = data["periodic"] & (data["model"] == m) & np.isfinite(data["ratio"])
        if ok.any():
            r = data["ratio"][ok]
            edges = np.linspace(0.0, min(float(np.max(r)), 4.0) + 1e-9, bins + 1)
            idx = np.digitize(r, edges) - 1
            rate = [100 * np.mean(data["fail"][ok][idx == b]) if np.any(idx == b) else np.nan
                    for b in range(bins)]
            a2.plot(0.5 * (edges[1:] + edges[:-1]), rate, "o-", ms=3, color=f"C{m}",
                    label=name)
    a1.set_xscale("log")
    a1.set_xlabel("dominant wavelength of the terrain [r0]")
    a1.set_ylabel("Table 4 failures [%]")
    a1.set_title("per terrain 2-7 and realization (rings: fixed terrains)", fontsize=9)
    for k in range(1, 5):
        a2.axvline(k, color="0.6", ls=":", lw=0.8)
    a2.set_xlabel("stride length / terrain period (periodic realizations)")
    a2.set_ylabel("Table 4 failures [%] in the bin")
    a2.set_title("per IC, binned; dotted: integer ratios (stride locks onto the period)",
                 fontsize=9)
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return save(fig, path)
