"""``docs/reproduction.md``: our campaign numbers beside the paper's (Tables 4-7), figures.

:func:`write_report` reads the JSON/NPZ results that ``mdslip campaign``, ``mdslip doa``
and ``mdslip energy`` save, draws Figs 13-14 and the DoA maps, checks the paper's
qualitative claims on our own numbers and writes the Markdown report.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from mdslip_core.campaigns.closed_loop import PLAN_TOL
from mdslip_core.campaigns.family import PAPER_456
from mdslip_core.campaigns.tasks import DEADBEAT_TERRAINS, MODELS, NO_FIXED_POINT, TERRAINS
from mdslip_core.cli.figures import doa_figure, fig13, fig14
from mdslip_core.cli.report_family import family_section
from mdslip_core.cli.report_text import QUICK_NOTE, SETUP, deviations
from mdslip_core.state import Failure

#: Tables 4-6 of the paper [%]: {table: {model: (terrain 1, ..., terrain 7)}}
PAPER_OPEN_LOOP = PAPER_456
OPEN_LOOP_TITLES = {
    "4": "Table 4: % of ICs that fail within the strides on the terrain",
    "5": "Table 5: % of ICs that fail on the terrain or in the following flat-ground strides",
    "6": "Table 6: % of ICs accepted as fixed-point gaits (||w_i - w_f|| < 1e-4)",
}
#: Table 7 of the paper: {model: {metric: ((mean, std) for terrains 2..7)}}
PAPER_TABLE7 = {
    "SLIP": {"P_z": ((0.694, 0.923), (1.21, 1.58), (0.724, 0.932), (1.27, 1.58), (0.409, 0.551),
                     (0.722, 0.965)),
             "P_ydot": ((0.229, 0.125), (0.437, 0.224), (0.267, 0.135), (0.508, 0.246),
                        (0.138, 0.0719), (0.256, 0.127)),
             "P_a": ((0.771, 0.899), (1.37, 1.53), (0.826, 0.894), (1.47, 1.51), (0.460, 0.533),
                     (0.820, 0.928))},
    "TD-SLIP": {"P_z": ((1.31, 0.948), (2.42, 1.60), (1.40, 0.921), (2.54, 1.53),
                        (0.779, 0.551), (1.48, 0.967)),
                "P_ydot": ((1.36, 1.36), (2.88, 2.75), (1.72, 2.13), (3.49, 4.23), (0.870, 1.04),
                           (1.82, 2.11)),
                "P_a": ((2.24, 1.12), (4.41, 2.20), (2.64, 1.82), (5.08, 3.63), (1.40, 0.894),
                        (2.76, 1.80))},
    "MD-SLIP": {"P_z": ((0.107, 0.115), (0.200, 0.166), (0.122, 0.154), (0.193, 0.204),
                        (0.0699, 0.0874), (0.132, 0.142)),
                "P_ydot": ((0.171, 0.0861), (0.350, 0.168), (0.178, 0.0886), (0.361, 0.151),
                           (0.0925, 0.0484), (0.187, 0.0838)),
                "P_a": ((0.215, 0.122), (0.414, 0.217), (0.241, 0.143), (0.438, 0.200),
                        (0.128, 0.0835), (0.246, 0.139))},
}
METRICS = ("P_z", "P_ydot", "P_a")


def _load(out: Path, name: str):
    p = out / name
    return json.loads(p.read_text()) if p.exists() else None


def _cell(d: dict, t) -> float:
    """A table cell by terrain number (JSON turns int keys into strings)."""
    v = d.get(str(t), d.get(t))
    return float("nan") if v is None else v


# -- open loop ------------------------------------------------------------------
def open_loop_section(summary: dict | None) -> list[str]:
    if summary is None:
        return ["*Not run yet: `mdslip campaign --table 4`.*", ""]
    lines = []
    tabs = summary["tables"]
    for key, title in OPEN_LOOP_TITLES.items():
        lines += [f"### {title}", "",
                  "| terrain | " + " | ".join(f"{m} ours | paper | diff" for m in MODELS) + " |",
                  "|---|" + "---:|" * (3 * len(MODELS))]
        for t in TERRAINS:
            cells = []
            for m in MODELS:
                ours, paper = _cell(tabs[key][m], t), PAPER_OPEN_LOOP[key][m][t - 1]
                cells.append(f"{ours:.2f} | {paper:.2f} | {ours - paper:+.2f}")
            lines.append(f"| {t} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def ordering_check(tabs: dict, key: str, better_low: bool = True,
                   strict_all: bool = True) -> tuple[bool, list[str]]:
    """On every terrain: MD-SLIP < TD-SLIP < SLIP (``better_low``, failures) or the
    reverse; with ``strict_all=False`` only MD-SLIP must beat both others."""
    notes, ok = [], True
    for t in TERRAINS:
        v = [_cell(tabs[key][m], t) for m in ("MD-SLIP", "TD-SLIP", "SLIP")]
        s = v if better_low else [-x for x in v]
        holds = s[0] < s[1] < s[2] if strict_all else s[0] < min(s[1], s[2])
        ok &= holds
        if not holds:
            notes.append(f"terrain {t}: MD-SLIP {v[0]:.2f}, TD-SLIP {v[1]:.2f}, SLIP {v[2]:.2f}")
    return ok, notes


def failure_breakdown(summary: dict) -> list[str]:
    lines = ["| model | " + " | ".join(_code_name(c) for c in _all_codes(summary)) + " |",
             "|---|" + "---:|" * len(_all_codes(summary))]
    for m in MODELS:
        counts = summary["failure_codes"][m]
        total = sum(counts.values())
        lines.append(f"| {m} | " + " | ".join(
            f"{100.0 * counts.get(str(c), 0) / total:.1f}" for c in _all_codes(summary)) + " |")
    return lines


def _all_codes(summary):
    return sorted({int(c) for m in MODELS for c in summary["failure_codes"][m]})


def _code_name(code: int) -> str:
    if code == NO_FIXED_POINT:
        return "NO_FIXED_POINT"
    return "survived" if code == 0 else Failure(code).name


# -- deadbeat -------------------------------------------------------------------
def deadbeat_section(summary: dict | None) -> list[str]:
    if summary is None:
        return ["*Not run yet: `mdslip campaign --table 7`.*", ""]
    lines = []
    for mode, title in (("blind", "blind planner (flat-ground prediction, as the paper)"),
                        ("terrain", "terrain-aware planner (beyond the paper)")):
        if mode not in summary["tables"]:
            lines += [f"*{title}: not run (`mdslip campaign --table 7 --planner {mode}`).*", ""]
            continue
        tab = summary["tables"][mode]
        lines += [f"### Table 7, {title}: tracking error [%], mean ± std", "",
                  "| model | metric | " + " | ".join(f"T{t} ours | T{t} paper"
                                                    for t in DEADBEAT_TERRAINS) + " |",
                  "|---|---|" + "---:|" * (2 * len(DEADBEAT_TERRAINS))]
        for m in MODELS:
            for metric in METRICS:
                cells = []
                for j, t in enumerate(DEADBEAT_TERRAINS):
                    mean, std = _cell(tab[m], t)[metric]
                    pm, ps = PAPER_TABLE7[m][metric][j]
                    cells.append(f"{mean:.3g} ± {std:.3g} | {pm:.3g} ± {ps:.3g}")
                lines.append(f"| {m} | {metric} | " + " | ".join(cells) + " |")
            fails = " | ".join(f"{_cell(tab[m], t)['failed']:.1f} | -" for t in DEADBEAT_TERRAINS)
            lines.append(f"| {m} | failed runs [%] | {fails} |")
            unc = " | ".join(f"{_cell(tab[m], t).get('unconverged', float('nan')):.1f} | -"
                             for t in DEADBEAT_TERRAINS)
            lines.append(f"| {m} | completed, unconverged plan [%] | {unc} |")
        lines += ["", "Means are over the clean runs only (every stride completed and every "
                  f"plan converged to |e| <= {PLAN_TOL:g} of its own prediction). Runs that "
                  "completed with an unconverged plan (the best plan the solver found is "
                  "applied: a target that no control in the box reaches from that apex, such "
                  "as a slow TD-SLIP target after an energy loss) are counted in the "
                  "'unconverged' row and kept out of the means (issue 8 D3)."]
        codes = summary.get("failure_codes", {}).get(mode)
        if codes:
            lines += ["", "Share of runs by outcome (all terrains pooled; INVALID_CONTROL: "
                      "no control in the box gives a predicted stride that completes, so "
                      "the run stops before stepping) [%]:", ""]
            lines += failure_breakdown({"failure_codes": codes})
        lines.append("")
    return lines


def tracking_check(summary: dict, mode: str = "blind") -> tuple[bool, list[str]]:
    """MD-SLIP has the lowest mean P_a on every terrain."""
    tab, ok, notes = summary["tables"][mode], True, []
    for t in DEADBEAT_TERRAINS:
        v = {m: _cell(tab[m], t)["P_a"][0] for m in MODELS}
        best = min(v, key=lambda m: v[m] if math.isfinite(v[m]) else math.inf)
        if best != "MD-SLIP":
            ok = False
            notes.append(f"terrain {t}: " + ", ".join(f"{m} {x:.3g}" for m, x in v.items()))
    return ok, notes


# -- the document -------------------------------------------------------------------
def write_report(out: Path, doc: Path, figures: Path) -> Path:
    """Write ``doc`` (Markdown) and its figures from the results in ``out``."""
    ol, db = _load(out, "open_loop.json"), _load(out, "deadbeat.json")
    doa, en = _load(out, "doa.json"), _load(out, "energy.json")
    figs = {"fig13": fig13(figures / "fig13_deadbeat_loop.png"),
            "fig14": fig14(out / "fig14.npz", figures / "fig14_deadbeat_terrain3.png"),
            "doa": doa_figure(out, doa, figures / "doa_maps.png") if doa else None}
    rel = {k: (Path(_relpath(v, doc.parent)) if v else None) for k, v in figs.items()}
    lines = _header(out, ol, db)
    lines += ["## Tables 4-6: open loop with fixed-point controls", ""]
    if ol:
        lines += _fixed_point_lines(ol)
    lines += open_loop_section(ol)
    if ol:
        lines += _claims_open_loop(ol)
    lines += ["## Table 7: deadbeat closed loop", ""]
    lines += deadbeat_section(db)
    if db:
        lines += _claims_deadbeat(db)
    lines += ["## Figures 13 and 14", "", f"![Fig 13]({rel['fig13']})", ""]
    if rel["fig14"]:
        lines += [f"![Fig 14]({rel['fig14']})", "",
                  "Blind deadbeat runs of the three models on terrain 3 toward z = 1.5, "
                  "ydot = 3.2 from that apex, 5 strides (paper Fig 14). Markers: apexes; "
                  "dashed: desired height.", ""]
    lines += _beyond(doa, en, rel["doa"])
    lines += _family_from(out, doc, figures)
    lines += _deviations(ol, db)
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text("\n".join(lines) + "\n")
    return doc


def _family_from(out: Path, doc: Path, figures: Path) -> list[str]:
    """The issue 9 section from the newest ``family_*_open_loop.json`` in ``out`` or
    ``out/family`` (if any),
    with its Table 7 counterpart and figure (copied into ``figures``); the authored
    reading of those numbers, ``<doc stem>-family.md`` beside ``doc`` (if any), opens it."""
    import shutil
    found = sorted(p for d in (out, out / "family") for p in d.glob("family_K*_open_loop.json"))
    if not found:
        return []
    ol = json.loads(found[-1].read_text())
    tag, where = found[-1].name[:-len("_open_loop.json")], found[-1].parent
    db = _load(where, f"{tag}_deadbeat.json")
    fig = None
    src = where / f"{tag}_failure_vs_shape.png"
    if src.exists():
        figures.mkdir(parents=True, exist_ok=True)
        dst = figures / "family_failure_vs_shape.png"
        shutil.copyfile(src, dst)
        fig = _relpath(dst, doc.parent)
    notes = doc.with_name(f"{doc.stem}-family.md")
    authored = [notes.read_text().rstrip("\n"), ""] if notes.exists() else []
    return (["## Do the conclusions survive other Table 3 terrains? (issue 9)", ""]
            + family_section(ol, db, fig, authored))


def _relpath(path: Path, start: Path) -> str:
    import os
    return os.path.relpath(path, start)


def _header(out: Path, ol, db) -> list[str]:
    s = (ol or db or {}).get("settings", {})
    quick = s.get("quick", False)
    lines = ["# Reproduction of Sect. 5 (Tables 4-7, Figs 13-14)", "",
             "Generated by `mdslip report` from the results in "
             f"`{out}`; regenerate everything with `make reproduce`.", ""]
    paper_size = s and list(s["grid"]) == [100, 100] and s["strides"] == 1000 and \
        s["flat_strides"] == 1000
    if s and not paper_size:
        label = "QUICK MODE" if quick else "REDUCED RUN"
        dead = f", {db['settings']['deadbeat_strides']} deadbeat strides" if db else ""
        lines += [f"> **{label}** - these numbers come from a reduced run "
                  f"({s['grid'][0]} x {s['grid'][1]} ICs, {s['strides']} + {s['flat_strides']} "
                  f"strides{dead}), not the paper's 100 x "
                  "100 ICs and 1000 + 1000 strides. Percentages are over a coarser grid and "
                  "fewer strides; compare tendencies, not digits.", ""]
    lines += ["| run | ICs | strides | wall time [s] | workers |", "|---|---|---|---:|---:|"]
    for name, r, strides in (("Tables 4-6", ol, lambda x: f"{x['strides']} terrain + "
                              f"{x['flat_strides']} flat"),
                             ("Table 7", db, lambda x: f"{x['deadbeat_strides']} per run, "
                              "2 planners")):
        if r:
            x = r["settings"]
            loaded = sum(v.get("loaded", 0) for v in r.get("chunks", {}).values())
            total = loaded + sum(v.get("computed", 0) for v in r.get("chunks", {}).values())
            wall = f"{r['seconds']:.0f}" + (f" (resumed: {loaded} of {total} chunks loaded "
                                            "from disk, not timed here)" if loaded else "")
            lines.append(f"| {name} | {x['grid'][0]} x {x['grid'][1]} | {strides(x)} | "
                         f"{wall} | {r['workers']} |")
    lines += SETUP
    return lines


def _fixed_point_lines(ol) -> list[str]:
    fp = ol.get("fixed_points", {})
    lines = ["Fixed points found / asymptotically stable (max|lambda| < 1) over the IC grid:", "",
             "| model | fixed point found [%] | stable [%] |", "|---|---:|---:|"]
    for m in MODELS:
        if m in fp:
            stable = f"{fp[m]['stable']:.1f}" + (" (other eigenvalue)" if m == "SLIP" else "")
            lines.append(f"| {m} | {fp[m]['found']:.1f} | {stable} |")
    lines += ["", "SLIP with c = 0 conserves energy, so one eigenvalue is always 1 and max|lambda| "
              "< 1 never holds; as the paper, we judge SLIP by its other eigenvalue. Its apex "
              "stays on its energy level z + ydot^2/2 (the terrain cannot change it either) and "
              "can return to w_i along that level when the other eigenvalue is inside the unit "
              "circle. MD-SLIP's eq 43 gait counts both eigenvalues (an asymmetric family "
              "member has no neutral one); where no member beats the symmetric gait, that gait "
              "(eigenvalue 1) is kept and not counted as stable."]
    lines += ["", "Share of ICs by outcome of the terrain phase (all terrains pooled) [%]:", ""]
    lines += failure_breakdown(ol) + [""]
    return lines


def _claims_open_loop(ol) -> list[str]:
    tabs = ol["tables"]
    lines = ["### Qualitative claims, checked on our numbers", ""]
    for key, low, claim in (("4", True, "MD-SLIP fails less than TD-SLIP, which fails less "
                             "than SLIP (Table 4)"),
                            ("5", True, "same ordering after the flat-ground strides (Table 5)"),
                            ("6", False, "MD-SLIP returns to its gait most often (Table 6; "
                             "the paper does not order SLIP and TD-SLIP there)")):
        ok, notes = ordering_check(tabs, key, low, strict_all=key != "6")
        lines.append(f"* {claim}: **{'holds on every terrain' if ok else 'does not hold'}**"
                     + ("" if ok else " - " + "; ".join(notes)))
    return lines + [""]


def _claims_deadbeat(db) -> list[str]:
    lines = ["### Qualitative claims, checked on our numbers", ""]
    for mode in (m for m in ("blind", "terrain") if m in db["tables"]):
        ok, notes = tracking_check(db, mode)
        lines.append(f"* MD-SLIP tracks best (lowest mean P_a), {mode} planner: "
                     f"**{'holds on every terrain' if ok else 'does not hold'}**"
                     + ("" if ok else " - " + "; ".join(notes)))
    return lines + [""]


def _beyond(doa, en, doa_fig) -> list[str]:
    lines = ["## Beyond the paper", "", "### Domain of attraction", ""]
    if doa:
        s = doa["settings"]
        lines += [f"Gait apex (z*, ydot*) = {tuple(doa['gait_apex'])}; each model uses its own "
                  f"fixed-point controls for that apex (as in Tables 4-6) from every apex of a "
                  f"{s['grid'][0]} x {s['grid'][1]} grid, {s['strides']} flat-ground strides, "
                  "converged if ||w_n - w*|| < 1e-4.", "",
                  "| model | theta_td | controls | max abs(lambda) | converged [%] | "
                  "keeps hopping [%] |", "|---|---:|---|---:|---:|---:|"]
        for m in MODELS:
            v = doa["models"].get(m, {})
            if "error" in v or not v:
                lines.append(f"| {m} | - | {v.get('error', 'not run')} | | | |")
                continue
            g = v["gait"]
            ctrl = ", ".join(f"{n} = {g[n]:.4f}" for n in ("alpha", "C0", "C1") if g[n] != 0)
            lines.append(f"| {m} | {g['theta_td']:.4f} | {ctrl or '-'} | {g['rho']:.4f} | "
                         f"{v['converged']:.1f} | {v['survived']:.1f} |")
        lines += ["", "The conservative SLIP gait has an eigenvalue 1 (energy is conserved), so "
                  "only apexes with exactly its energy can converge: its basin has no area. "
                  "The maps are cut at the edges of the paper's IC box."]
        lines += _basin_vs_rho(doa) + [""]
        if doa_fig:
            lines += [f"![DoA maps]({doa_fig})", ""]
    else:
        lines += ["*Not run yet: `mdslip doa`.*", ""]
    lines += ["### Energy and cost of transport", ""]
    if en:
        lines += ["Actuator work of one stride of each IC's periodic gait on flat ground "
                  "(units m g r0), from the leg actuator (dr_act against the leg force, "
                  "including the spring preload at touchdown) and the hip (tau theta_dot); "
                  "cost of transport CoT = positive actuator work / (m g * stride length). "
                  "Median [10th - 90th percentile] over the gaits found:", "",
                  "| model | gaits | leg work | hip work | damping loss | positive work | "
                  "stride length | CoT |", "|---|---:|---|---|---|---|---|---|"]
        for m in MODELS:
            v = en["models"][m]
            cells = " | ".join(f"{v[k]['median']:.4g} [{v[k]['p10']:.3g} - {v[k]['p90']:.3g}]"
                               for k in ("leg", "hip", "damping", "positive", "stride", "cot"))
            lines.append(f"| {m} | {v['gaits']} | {cells} |")
        worst = max(en["models"][m].get("balance_max", float("nan")) for m in MODELS)
        lines += ["", "Energy balance check: at a periodic gait the net actuator work equals "
                  "the damping loss plus the spring energy lost at liftoff; the largest "
                  f"|leg + hip - damping - unload - dE| over all gaits is {worst:.2g}. SLIP "
                  "(c = 0) is passive and does no actuator work.", ""]
    else:
        lines += ["*Not run yet: `mdslip energy`.*", ""]
    return lines


def _basin_vs_rho(doa) -> list[str]:
    """Say whether the smallest max|lambda| also has the largest basin (it need not)."""
    ok = {m: v for m, v in doa["models"].items() if "gait" in v}
    if len(ok) < 2:
        return []
    tight = min(ok, key=lambda m: ok[m]["gait"]["rho"])
    wide = max(ok, key=lambda m: ok[m]["converged"])
    if tight == wide:
        return [f"{tight} has both the smallest max|lambda| and the largest basin here."]
    return [f"The basin size does not follow max|lambda|: {tight} has the smallest max|lambda| "
            f"({ok[tight]['gait']['rho']:.3f}) but {wide} converges from more apexes "
            f"({ok[wide]['converged']:.1f} % against {ok[tight]['converged']:.1f} %). Eq 43 "
            "optimises the local contraction rate, not the size of the basin."]


def _stride_count_note(ol) -> str:
    """How the run's stride count compares with the paper's 1000 + 1000."""
    s = (ol or {}).get("settings", {})
    n = s.get("strides", 1000) + s.get("flat_strides", 1000)
    if n >= 2000:
        return ("This run has the paper's 1000 + 1000 strides, so such slow divergences "
                "count as in the paper.")
    return (f"With {n} strides instead of the paper's 2000, terrain-1 failures are "
            "under-counted and Table 6 over-counts weakly unstable gaits.")


def _deviations(ol, db) -> list[str]:
    lines = deviations(_stride_count_note(ol))
    if ol and ol["settings"].get("quick") or db and db["settings"].get("quick"):
        lines += QUICK_NOTE
    return lines
