"""Markdown tables of ``docs/ablations.md`` from the JSON summaries of ``mdslip ablations``
(``mdslip ablations --report [--json DIR]``): every variant beside the baseline run at the
same REDUCED size and beside the paper."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mdslip_core.campaigns.ablations import OPEN_LOOP
from mdslip_core.campaigns.family import PAPER_7_PA, PAPER_456

MODELS = ("SLIP", "TD-SLIP", "MD-SLIP")


def load(folder: Path) -> dict:
    """{name: summary} of every ``*.json`` in ``folder``."""
    return {p.stem: json.loads(p.read_text()) for p in sorted(Path(folder).glob("*.json"))}


def report(folder: Path) -> str:
    runs = load(folder)
    if "baseline" not in runs:
        return f"no baseline.json in {folder}: run `mdslip ablations --only baseline` first"
    parts = [_runs_table(runs), _gap_table(runs)]
    parts += [_open_loop(runs, key) for key in ("4", "5", "6")]
    parts += [_drift(runs), _table7(runs), _table3(runs)]
    return "\n\n".join(p for p in parts if p) + "\n"


def _cell(v) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{v:.2f}"


def _variants(runs: dict) -> list[str]:
    return [n for n in OPEN_LOOP if n in runs and n != "baseline"]


def _runs_table(runs: dict) -> str:
    size = runs["baseline"]["size"]
    lines = [f"**REDUCED runs**: {size['grid'][0]} x {size['grid'][1]} ICs (every "
             f"{size['step']}th point of the paper's 100 x 100 grid), {size['strides']} terrain "
             f"+ {size['flat_strides']} flat strides (Tables 4-6), {size['deadbeat_strides']} "
             "strides per Table 7 run; one worker, `nice -n 10`.", "",
             "| run | wall time [s] | date | load (1 min) |", "|---|---:|---|---:|"]
    for name, r in runs.items():
        m = r.get("machine", {})
        lines.append(f"| {name} | {r.get('seconds', float('nan')):.0f} | {m.get('date', '-')} "
                     f"| {m.get('load', float('nan')):.1f} |")
    return "\n".join(lines)


def _entry(run: dict, key: str, model: str, t: int):
    return run["tables"][key].get(model, {}).get(str(t))


def _gaps(run: dict, model=None) -> float:
    """Mean (ours - paper) over Tables 4-5 [points]; nan for "all" unless every model ran."""
    if model is None and any(not run["tables"]["4"].get(m) for m in MODELS):
        return float("nan")
    d = [_entry(run, k, m, t) - PAPER_456[k][m][t - 1] for k in ("4", "5")
         for m in (MODELS if model is None else (model,)) for t in range(1, 8)
         if _entry(run, k, m, t) is not None]
    return float(np.mean(d)) if d else float("nan")


def _gap_table(runs: dict) -> str:
    lines = ["Mean offset to the paper (ours - paper) over the Table 4 and 5 entries "
             "[points]; TD-SLIP T1: Table 4 on flat ground (paper 35.29); (e) runs TD-SLIP only:",
             "",
             "| run | all | SLIP | TD-SLIP | MD-SLIP | TD-SLIP T1 |",
             "|---|---:|---:|---:|---:|---:|"]
    for name in ["baseline", *_variants(runs)]:
        r = runs[name]
        cells = [_cell(_gaps(r))] + [_cell(_gaps(r, m)) for m in MODELS]
        cells.append(_cell(_entry(r, "4", "TD-SLIP", 1)))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _open_loop(runs: dict, key: str) -> str:
    names = ["baseline", *_variants(runs)]
    lines = [f"Table {key} [%] per model and terrain:", "",
             "| model | T | paper | " + " | ".join(names) + " |",
             "|---|---:|---:|" + "---:|" * len(names)]
    for m in MODELS:
        for t in range(1, 8):
            vals = [_cell(_entry(runs[n], key, m, t)) for n in names]
            lines.append(f"| {m} | {t} | {PAPER_456[key][m][t - 1]:.2f} | "
                         + " | ".join(vals) + " |")
    return "\n".join(lines)


def _drift(runs: dict) -> str:
    seeds = sorted(n for n in runs if n.startswith("slip_drift_s"))
    if not seeds:
        return ""
    lines = ["SLIP on flat ground (T1), IC moved by +-1e-8 (random sign per coordinate) [%]:",
             "", "| table | paper | baseline | " + " | ".join(seeds) + " | mean of seeds |",
             "|---|---:|---:|" + "---:|" * (len(seeds) + 1)]
    for key in ("4", "5", "6"):
        vals = [_entry(runs[s], key, "SLIP", 1) for s in seeds]
        lines.append(f"| {key} | {PAPER_456[key]['SLIP'][0]:.2f} | "
                     f"{_cell(_entry(runs['baseline'], key, 'SLIP', 1))} | "
                     + " | ".join(_cell(v) for v in vals) + f" | {_cell(np.mean(vals))} |")
    return "\n".join(lines)


def _table7(runs: dict) -> str:
    if "t7_blind" not in runs:
        return ""
    alt = runs.get("t7_blind_zero_mean")
    lines = ["Table 7, blind planner: mean P_a [%] of the clean runs (failed runs [%]):", "",
             "| model | T | paper | standard terrain | zero-mean terrain |",
             "|---|---:|---:|---:|---:|"]
    for m in MODELS:
        for j, t in enumerate(range(2, 8)):
            cells = []
            for r in (runs["t7_blind"], alt):
                v = None if r is None else r["P_a"][m].get(str(t))
                cells.append("-" if v is None else f"{v[0]:.3f} ({v[1]:.1f})")
            lines.append(f"| {m} | {t} | {PAPER_7_PA[m][j]:.3f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _table3(runs: dict) -> str:
    r = runs.get("table3_literal")
    if r is None:
        return ""
    from mdslip_core.terrain.family import SLOTS

    slots = [s for s in SLOTS if s in next(iter(r["windows"].values()))]
    lines = ["Terrain family (K = 8, seed 0), every 8 r0 window sampled literally at 800 "
             "points: windows missing a printed Table 3 digit / windows, per terrain:", "",
             "| slot | " + " | ".join(f"T{t}" for t in r["windows"]) + " | worst share |",
             "|---|" + "---:|" * (len(r["windows"]) + 1)]
    for s in slots:
        cells = [r["windows"][t][s] for t in r["windows"]]
        worst = max(b / a for a, b in cells)
        lines.append(f"| {s} | " + " | ".join(f"{b}/{a}" for a, b in cells)
                     + f" | {100 * worst:.0f} % |")
    return "\n".join(lines)
