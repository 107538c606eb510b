"""``mdslip terrains``: Table 3 statistics of terrains 1-7 beside the paper's; Figs 11-12."""
from __future__ import annotations

import argparse
import math
import os

import numpy as np

from mdslip_core.cli.args import Formatter
from mdslip_core.cli.plotting import pyplot, save
from mdslip_core.terrain import (
    PAPER_SAMPLES,
    PAPER_TABLE3,
    CsvTerrain,
    paper_terrain,
    terrain_psd,
    terrain_stats,
)

EPILOG = """\
The variance column of Table 3 carries Bessel's correction N/(N-1) (N samples per
period, as MATLAB's var does): with exact population statistics row 3 is impossible
(variance + mean^2 would exceed the printed power).  'var' below is that corrected
value with N = --samples; 'pop.var' is the exact population variance.  Mean, power and
both variances are computed in closed form over one period.  See docs/terrains.md.
"""


def _int_at_least(lo):
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo}, got {v}")
        return v
    return parse


def _terrain_number(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"terrain must be an integer 1..7, got {text!r}") from None
    if not 1 <= v <= 7:
        raise argparse.ArgumentTypeError(f"terrain must be an integer 1..7, got {v}")
    return v


def add_commands(sub) -> None:
    p = sub.add_parser(
        "terrains", help="terrain statistics (Table 3) and Figs 11-12",
        description="Print Table 3 (mean, variance, average power of terrains 1-7) for our "
                    "terrains beside the paper's values; optionally draw Fig 11 (profiles) "
                    "and Fig 12 (Welch PSD).",
        epilog=EPILOG, formatter_class=Formatter)
    p.add_argument("--plot", metavar="DIR", default=None,
                   help="write fig11_terrains.png and fig12_psd.png into DIR")
    p.add_argument("--quick", action="store_true",
                   help="coarser profile and PSD sampling (for tests / a fast look)")
    p.add_argument("--terrain", type=_terrain_number, nargs="+", default=list(range(1, 8)),
                   metavar="N", help="paper terrains to report (1..7)")
    p.add_argument("--samples", type=_int_at_least(2), default=PAPER_SAMPLES,
                   help="N of the Bessel-corrected variance (samples per period)")
    p.add_argument("--csv", metavar="FILE", default=None,
                   help="also report the statistics of a user terrain file (y,z columns)")
    p.add_argument("--outside", choices=("hold", "periodic"), default="hold",
                   help="behaviour of --csv beyond its sampled range")
    p.add_argument("--family", type=_int_at_least(1), default=None, metavar="K",
                   help="also report K seeded realizations of each rough terrain (issue 9): "
                        "statistics beside the paper's; with --plot, their profiles and PSDs")
    p.add_argument("--seed", type=_int_at_least(0), default=0,
                   help="seed of the --family realizations")
    p.set_defaults(func=run)


def _match(ours, paper):
    return round(ours + 0.0, 5) + 0.0 == paper


def table_rows(numbers, samples=PAPER_SAMPLES):
    """Rows ``(n, name, stats, paper)`` for the given paper terrain numbers."""
    rows = []
    for n in numbers:
        t = paper_terrain(n)
        rows.append((n, getattr(t, "name", "flat"), terrain_stats(t, samples), PAPER_TABLE3[n]))
    return rows


def format_table(rows) -> str:
    head = (f"{'terrain':<26} {'mean':>9} {'paper':>9}  {'var':>8} {'paper':>8}  "
            f"{'power':>8} {'paper':>8}  {'pop.var':>8}  match")
    lines = [head, "-" * len(head)]
    n_ok = 0
    for n, name, s, (pm, pv, pp) in rows:
        ok = [_match(s.mean, pm), _match(s.sample_variance, pv), _match(s.power, pp)]
        n_ok += all(ok)
        flag = "yes" if all(ok) else "NO (" + ",".join(
            k for k, o in zip(("mean", "var", "power"), ok, strict=True) if not o) + ")"
        lines.append(f"{f'{n} {name}':<26} {s.mean:9.5f} {pm:9.5f}  {s.sample_variance:8.5f} "
                     f"{pv:8.5f}  {s.power:8.5f} {pp:8.5f}  {s.variance:8.5f}  {flag}")
    lines.append(f"{n_ok}/{len(rows)} rows match Table 3 to all 5 printed decimals "
                 f"(var: Bessel-corrected, N = {rows[0][2].samples if rows else PAPER_SAMPLES})")
    return "\n".join(lines)


def run(args) -> int:
    if args.plot is not None and os.path.exists(args.plot) and not os.path.isdir(args.plot):
        raise ValueError(f"--plot {args.plot!r} exists and is not a directory")
    if args.csv is None and args.outside != "hold":
        raise ValueError("--outside applies only with --csv")
    user = None if args.csv is None else CsvTerrain.from_file(args.csv, outside=args.outside)
    numbers = sorted(set(args.terrain))
    rows = table_rows(numbers, args.samples)
    print("Table 3: properties of the terrains, exact over one period (ours) vs the paper")
    print(format_table(rows))
    if user is not None:
        t = user
        s = terrain_stats(t, args.samples)
        span = "one period" if args.outside == "periodic" else "the sampled range"
        print(f"\n{args.csv} ({t.y.size} points, over {span}): mean {s.mean:.5f}  "
              f"variance {s.variance:.5f} (pop.) {s.sample_variance:.5f} (N={s.samples})  "
              f"power {s.power:.5f}  z in [{t.zmin:.5f}, {t.zmax:.5f}]")
    if args.family is not None:
        print()
        print(format_family(family_rows(numbers, args.family, args.seed, args.samples)))
        if args.plot is not None:
            os.makedirs(args.plot, exist_ok=True)
            for f in plot_family(args.plot, numbers, args.family, args.seed, quick=args.quick):
                print(f"wrote {f}")
    if args.plot is not None:
        os.makedirs(args.plot, exist_ok=True)
        f11 = plot_fig11(os.path.join(args.plot, "fig11_terrains.png"), quick=args.quick)
        f12 = plot_fig12(os.path.join(args.plot, "fig12_psd.png"), quick=args.quick)
        print(f"\nwrote {f11}\nwrote {f12}")
    return 0


def family_rows(numbers, K, seed, samples=PAPER_SAMPLES):
    """Rows ``(n, realization, stats, windows matching, windows, paper)`` of the family."""
    from mdslip_core.terrain.family import terrain_family, window_stats
    rows = []
    for n in numbers:
        if n == 1:
            continue
        pm, pv, pp = PAPER_TABLE3[n]
        for t in terrain_family(n, K, seed):
            m, p = window_stats(t)
            v = (p - m * m) * samples / (samples - 1)
            win_ok = int(np.sum([_match(a, pm) and _match(b, pv) and _match(c, pp)
                                 for a, b, c in zip(m, v, p, strict=True)]))
            rows.append((n, t, terrain_stats(t, samples), win_ok, m.size, PAPER_TABLE3[n]))
    return rows


def format_family(rows) -> str:
    head = (f"{'realization':<46} {'period':>8} {'lambda*':>7} {'mean':>9} {'var':>8} "
            f"{'power':>8}  {'paper (mean, var, power)':<26} match  windows")
    lines = ["Terrain family (issue 9): every realization against Table 3 (var: "
             "Bessel-corrected, N per 8 r0 window)", head, "-" * len(head)]
    n_ok = 0
    for _n, t, s, win_ok, n_win, (pm, pv, pp) in rows:
        ok = _match(s.mean, pm) and _match(s.sample_variance, pv) and _match(s.power, pp)
        n_ok += ok and win_ok == n_win
        period = "non-per." if t.period > 10000 else f"{t.period:.3g}"
        lines.append(f"{t.name:<46} {period:>8} {t.dominant_wavelength:7.3f} {s.mean:9.5f} "
                     f"{s.sample_variance:8.5f} {s.power:8.5f}  "
                     f"{pm:8.5f} {pv:7.5f} {pp:7.5f}   {'yes' if ok else 'NO':5s} "
                     f"{win_ok}/{n_win}")
    lines.append(f"{n_ok}/{len(rows)} realizations match Table 3 to all printed digits, over "
                 "the whole period and in every 8 r0 window (lambda*: dominant wavelength "
                 "[r0]; non-per.: period 16384 r0, longer than any run)")
    return "\n".join(lines)


def plot_family(folder, numbers, K, seed, quick=False, span=32.0):
    """Profiles (first ``span`` r0) and Welch PSDs of every family realization."""
    from mdslip_core.terrain.family import terrain_family
    plt = pyplot()
    rough = [n for n in numbers if n != 1]
    y = np.linspace(0.0, span, 801 if quick else 6401)
    fig, axes = plt.subplots(len(rough), 1, figsize=(9, 1.9 * len(rough) + 1), sharex=True,
                             squeeze=False)
    fig2, axes2 = plt.subplots(len(rough), 1, figsize=(8, 1.9 * len(rough) + 1), sharex=True,
                               squeeze=False)
    fs = 25.0 if quick else 100.0
    for ax, ax2, n in zip(axes[:, 0], axes2[:, 0], rough, strict=True):
        fam = terrain_family(n, K, seed)
        for i, t in enumerate(fam):
            ax.plot(y, t.height(y) - 0.25 * i * (1 + (n % 2 == 1)), lw=0.8,
                    label=f"#{i} {t.kind}" if n % 2 == 0 or len(rough) == 1 else None)
            length = 64.0 * max(t.period, 8.0) if t.period < 100 else 2048.0
            f, S = terrain_psd(t, fs=fs, length=length)
            keep = (f > 0) & (f <= 3.0)
            ax2.semilogy(f[keep], np.maximum(S[keep], 1e-12), lw=0.7)
        ax.set_ylabel(f"T{n}\nz [r0]\n(offset)", fontsize=8)
        ax2.set_ylabel(f"T{n} PSD\n[r0^2/(cyc/r0)]", fontsize=8)
        ax.grid(alpha=0.3)
        ax2.grid(alpha=0.3)
        ax2.set_ylim(1e-10, None)
    axes[0, 0].legend(fontsize=6, ncol=4, loc="upper right")
    axes[-1, 0].set_xlabel("y [r0]")
    axes2[-1, 0].set_xlabel("spatial frequency [cycles / r0]")
    fig.suptitle(f"Terrain family: K = {K} realizations per terrain (seed {seed}), each "
                 "offset by -0.25 (x2 for 3, 5, 7)", fontsize=9)
    fig2.suptitle(f"Terrain family PSDs (Welch, Hann, {fs:g} samples/r0), K = {K}, "
                  f"seed {seed}", fontsize=9)
    p1 = save(fig, os.path.join(folder, "family_terrains.png"))
    p2 = save(fig2, os.path.join(folder, "family_psd.png"))
    return [p1, p2]


def plot_fig11(path, quick=False, span=16.0):
    """Fig 11: profiles of terrains 1-7 over ``span`` r0 (two periods), on common axes."""
    plt = pyplot()
    y = np.linspace(0.0, span, 801 if quick else 8001)
    fig, axes = plt.subplots(7, 1, figsize=(8, 10), sharex=True, sharey=True)
    for n, ax in zip(range(1, 8), axes, strict=True):
        t = paper_terrain(n)
        z = t.height(y)
        ax.fill_between(y, z, -0.4, color="0.85", lw=0)
        ax.plot(y, z, "k", lw=1.0)
        s = terrain_stats(t)
        ax.set_ylabel(f"T{n}\nz [r0]", rotation=0, ha="right", va="center", fontsize=8)
        ax.text(0.995, 0.92, f"{getattr(t, 'name', 'flat')}: mean {s.mean:+.4f}, "
                f"std {math.sqrt(s.variance):.4f}", transform=ax.transAxes, ha="right",
                va="top", fontsize=7)
        ax.set_ylim(-0.4, 0.45)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("y [r0]")
    fig.suptitle("Fig 11: terrains 1-7 (dimensionless, lengths in leg rest lengths r0)")
    fig.tight_layout()
    save(fig, path, tight=False)
    return path


def plot_fig12(path, quick=False, f_max=3.0, floor_db=-100.0):
    """Fig 12: Welch PSD of terrains 2-7 (scipy.signal.welch, Hann, 4-period segments).

    One panel per family: the base terrain (solid) and its 2x version (dashed, +6.02 dB).
    The terrains are periodic, so the spectra are lines at harmonics of 1/8 cycles/r0;
    dotted verticals mark the designed wavelengths.
    """
    plt = pyplot()
    fs, n_per, seg = (25.0, 16, 2) if quick else (100.0, 64, 4)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True, sharey=True)
    for ax, base, col in zip(axes, (2, 4, 6), ("C0", "C1", "C2"), strict=True):
        for n, ls in ((base, "-"), (base + 1, "--")):
            t = paper_terrain(n)
            f, S = terrain_psd(t, fs=fs, n_periods=n_per, seg_periods=seg)
            keep = (f > 0) & (f <= f_max)
            ax.plot(f[keep], np.maximum(10 * np.log10(np.maximum(S[keep], 1e-300)), floor_db),
                    color=col, ls=ls, lw=1.0, label=f"terrain {n} ({t.name})")
        for lam in paper_terrain(base).design_wavelengths:
            ax.axvline(1.0 / lam, color="0.4", ls=":", lw=0.8)
            ax.text(1.0 / lam, 2.0, f" {lam:.3g} r0", fontsize=7, color="0.3", va="bottom")
        ax.set_ylabel("PSD [dB re r0$^2$/(cyc/r0)]", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlim(0.0, f_max)
    axes[-1].set_ylim(floor_db, 15.0)
    axes[-1].set_xlabel("spatial frequency [cycles / r0]")
    fig.suptitle(f"Fig 12: PSD of terrains 2-7 (Welch, Hann, {fs:g} samples/r0, "
                 f"{seg}-period segments)")
    fig.tight_layout()
    save(fig, path, tight=False)
    return path
