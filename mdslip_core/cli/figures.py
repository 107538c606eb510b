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
