"""Markdown tables of the contact campaigns (issue 19) from their saved summaries.

``python -m mdslip_core.cli.contact_report FOLDER`` reads ``FOLDER/<run>/open_loop.json``
and ``deadbeat.json`` for the runs ``bilateral`` (no ``mu``) and ``mu<value>`` (``mdslip
campaign ... --mu <value> --out FOLDER/mu<value>``) and prints Tables 4-7 beside the
paper's values, and the share of ICs with a contact-feasible gait per model and mu.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from mdslip_core.campaigns.family import PAPER_7_PA, PAPER_456

MODELS = ("SLIP", "TD-SLIP", "MD-SLIP")


def _runs(folder: Path, name: str) -> dict:
    """{label: summary} of ``name`` (open_loop.json / deadbeat.json), bilateral first."""
    runs = {}
    dirs = sorted(folder.iterdir(), key=lambda p: (p.name != "bilateral", p.name))
    for d in dirs:
        f = d / name
        if f.is_file():
            runs["bilateral" if d.name == "bilateral" else d.name.replace("mu", "mu = ")] = \
                json.loads(f.read_text())
    return runs


def _digits(runs: dict) -> int:
    """Decimals of the percentages: 0 for reduced runs (100 ICs), 2 at the paper's size."""
    return 0 if any(r["settings"].get("quick") for r in runs.values()) else 2


def open_loop_markdown(folder: Path) -> str:
    runs = _runs(folder, "open_loop.json")
    d = _digits(runs)
    out = []
    for key in ("4", "5", "6"):
        out += [f"**Table {key}** [%] (paper | " + " | ".join(runs) + ")", "",
                "| model | terrain | paper | " + " | ".join(runs) + " |",
                "|---|---|---|" + "---|" * len(runs)]
        for m in MODELS:
            for t in range(1, 8):
                cells = [f"{r['tables'][key][m][str(t)]:.{d}f}" for r in runs.values()]
                out.append(f"| {m} | T{t} | {PAPER_456[key][m][t - 1]:.2f} | "
                           + " | ".join(cells) + " |")
        out.append("")
    out += ["**ICs with a (contact-feasible) periodic gait** [%]", "",
            "| model | " + " | ".join(runs) + " |", "|---|" + "---|" * len(runs)]
    for m in MODELS:
        out.append(f"| {m} | " + " | ".join(f"{r['fixed_points'][m]['found']:.{d}f}"
                                            for r in runs.values()) + " |")
    return "\n".join(out)


def deadbeat_markdown(folder: Path) -> str:
    """Table 7 per planner (blind first, then terrain-aware where a run has it)."""
    runs = _runs(folder, "deadbeat.json")
    if not runs:
        return ""
    d = max(_digits(runs), 1)
    blocks = []
    for planner in ("blind", "terrain"):
        have = {k: r for k, r in runs.items() if planner in r["tables"]}
        if not have:
            continue
        out = [f"**Table 7** ({planner} planner): mean P_a [%] of clean runs, (failed %)", "",
               "| model | terrain | paper | " + " | ".join(have) + " |",
               "|---|---|---|" + "---|" * len(have)]
        for m in MODELS:
            for j, t in enumerate(range(2, 8)):
                cells = []
                for r in have.values():
                    c = r["tables"][planner][m][str(t)]
                    cells.append(f"{c['P_a'][0]:.3g} ({c['failed']:.{d - 1}f})")
                out.append(f"| {m} | T{t} | {PAPER_7_PA[m][j]:.3g} | " + " | ".join(cells)
                           + " |")
        blocks.append("\n".join(out))
    return "\n\n".join(blocks)


if __name__ == "__main__":  # pragma: no cover
    folder = Path(sys.argv[1])
    print(open_loop_markdown(folder))
    print()
    print(deadbeat_markdown(folder))
