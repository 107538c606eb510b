"""The issue 9 section of the reproduction report: Tables 4-7 over the terrain family.

:func:`family_section` sets the paper's numbers beside ours on the fixed terrain and
the family's median and 10-90 % band, then the share of (terrain, realization) cases
in which each qualitative claim holds (:func:`mdslip_core.cli.report.write_report`).
"""
from __future__ import annotations


def family_section(ol: dict, db: dict | None = None, figure: str | None = None,
                   authored: list[str] = ()) -> list[str]:
    """Tables 4-6 (and 7) over the terrain family: paper | ours on the fixed terrain |
    family median [10 %, 90 %] | paper inside the band; claim shares per terrain.
    ``authored`` lines (the reading of the numbers) follow the run-size note."""
    s = ol["settings"]
    size = (f"{s['grid'][0]} x {s['grid'][1]} ICs, {s['strides']} terrain + "
            f"{s['flat_strides']} flat strides, K = {ol['K']} realizations (seed {ol['seed']}) "
            f"of each terrain 2-7 plus the fixed terrains, {ol['workers']} workers, "
            f"{ol['seconds'] / 60:.1f} min wall time")
    lines = [f"> **REDUCED RUN** ({size}), not the paper's 100 x 100 ICs and 1000 + 1000 "
             "strides. The longest distance covered on a terrain was "
             f"{ol.get('longest_run_r0', float('nan')):.0f} r0, so the non-periodic "
             "realizations (period 16384 r0) never repeat within a run.", "", *authored]
    n_in, n_all = 0, 0
    for key, title in (("4", "failures on the terrain"), ("5", "failures, terrain + flat"),
                       ("6", "accepted as fixed-point gaits")):
        lines += [f"**Table {key}** ({title}) [%]: paper | ours, fixed terrain | family "
                  "median [10 %, 90 %]", "",
                  "| model | " + " | ".join(f"T{t}" for t in range(2, 8)) + " |",
                  "|---|" + "---|" * 6]
        for name, row in ol["entries"][key].items():
            cells = []
            for t in range(2, 8):
                e = row.get(str(t), row.get(t))
                n_all += 1
                n_in += bool(e["inside"])
                mark = "**in**" if e["inside"] else "out"
                cells.append(f"{e['paper']:.1f} / {e['fixed']:.1f} / {e['median']:.1f} "
                             f"[{e['p10']:.1f}, {e['p90']:.1f}] {mark}")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += [f"Paper values inside the family's 10-90 % band: **{n_in} of {n_all}** "
              "entries of Tables 4-6.", ""]
    lines += _claim_lines(ol["claims"], {"ordering": "MD-SLIP < TD-SLIP < SLIP in Table 4 "
                                         "failures", "returns_most": "MD-SLIP returns most "
                                         "(Table 6)"})
    if db:
        lines += [f"**Table 7** (mean P_a [%] of clean runs, {db['planner']} planner, "
                  f"{db['settings']['grid'][0]} x {db['settings']['grid'][1]} ICs, "
                  f"{db['settings']['deadbeat_strides']} strides, K = {db['K']}): paper | "
                  "fixed | family median [10 %, 90 %]", "",
                  "| model | " + " | ".join(f"T{t}" for t in range(2, 8)) + " |",
                  "|---|" + "---|" * 6]
        for name, row in db["entries"].items():
            cells = []
            for t in range(2, 8):
                a = row.get(str(t), row.get(t))["P_a"]
                cells.append(f"{a['paper']:.3g} / {a['fixed']:.3g} / {a['median']:.3g} "
                             f"[{a['p10']:.3g}, {a['p90']:.3g}] "
                             f"{'**in**' if a['inside'] else 'out'}")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
        labels = {"tracks_best": "MD-SLIP tracks best (lowest mean P_a, Table 7)",
                  "tracks_best_median": "MD-SLIP tracks best (lowest median P_a)"}
        lines += _claim_lines(db["claims"], {k: v for k, v in labels.items()
                                             if k in db["claims"]})
    if figure:
        lines += [f"![failure rate against the terrain's shape]({figure})", ""]
    return lines


def _claim_lines(claims, labels) -> list[str]:
    lines = ["| claim | share of (terrain, realization) cases | per terrain 2-7 (holds / K; "
             "fixed terrain) |", "|---|---:|---|"]
    for key, label in labels.items():
        c = claims[key]
        per = []
        for t in range(2, 8):
            row = c["terrains"].get(str(t), c["terrains"].get(t))
            if row is None:
                continue
            per.append(f"T{t} {sum(row['per_realization'])}/{len(row['per_realization'])}"
                       f" ({'yes' if row['fixed'] else 'no'})")
        lines.append(f"| {label} | {100 * c['share']:.0f} % ({c['holds']}/{c['cases']}) | "
                     + ", ".join(per) + " |")
    return lines + [""]
