"""``mdslip ablations``: REDUCED runs of the issue 19 item 5 ablations beside the baseline.

Stages land in ``--out`` as resumable chunks (gaits, one folder per variant); each run's
small summary goes to ``--json`` (default ``docs/ablations``) as ``<name>.json``, from
which ``mdslip ablations --report`` prints the tables of ``docs/ablations.md``.
"""
from __future__ import annotations

import json
import os
import platform
import time
from functools import partial
from pathlib import Path

import numpy as np

from mdslip_core.campaigns import ablations as ab
from mdslip_core.campaigns.closed_loop import deadbeat_table, deadbeat_task
from mdslip_core.campaigns.family import PAPER_456
from mdslip_core.campaigns.gaits import gait_controls_task
from mdslip_core.campaigns.open_loop import open_loop_table, open_loop_task
from mdslip_core.campaigns.runner import run_chunked
from mdslip_core.cli.args import Formatter, bounded
from mdslip_core.cli.progress import factory
from mdslip_core.models import PAPER_C, PAPER_K

TABLE7 = {"t7_blind": False, "t7_blind_zero_mean": True}  #: name -> centred terrains
DRIFT = [ab.DRIFT_VARIANT.format(seed=s) for s in ab.DRIFT_SEEDS]
TABLE3 = "table3_literal"  #: item 3: the family's Table 3 digits, 800 samples per window


def add_commands(sub) -> None:
    p = sub.add_parser("ablations", formatter_class=Formatter,
                       help="REDUCED ablation runs of Tables 4-7 (issue 19 item 5)")
    p.add_argument("--out", default="out/ablations", help="folder of the resumable chunks")
    p.add_argument("--json", default="docs/ablations", help="folder of the JSON summaries")
    p.add_argument("--step", type=bounded(int, 1, 100), default=ab.STEP,
                   help="every STEP-th point of the paper's 100 x 100 IC grid")
    p.add_argument("--strides", type=bounded(int, 1, 100000), default=1000,
                   help="strides on each terrain")
    p.add_argument("--flat-strides", type=bounded(int, 1, 100000), default=1000,
                   help="further strides on flat ground")
    p.add_argument("--deadbeat-strides", type=bounded(int, 1, 1000), default=10,
                   help="strides per Table 7 run")
    p.add_argument("--only", nargs="+", default=None, metavar="NAME",
                   help="run only these: " + ", ".join([*ab.OPEN_LOOP, *DRIFT, *TABLE7, TABLE3]))
    p.add_argument("--workers", type=bounded(int, 1, 4096), default=1,
                   help="worker processes (1 = in this process)")
    p.add_argument("--report", action="store_true",
                   help="print the markdown tables from the JSON summaries and stop")
    p.set_defaults(func=run_ablations)


def run_ablations(args) -> int:
    if args.report:
        from mdslip_core.cli.ablations_report import report
        print(report(Path(args.json)))
        return 0
    names = args.only or [*ab.OPEN_LOOP, *DRIFT, *TABLE7, TABLE3]
    known = {*ab.OPEN_LOOP, *DRIFT, *TABLE7, TABLE3}
    bad = [n for n in names if n not in known]
    if bad:
        raise ValueError(f"--only: unknown names {bad}; known: {sorted(known)}")
    z, yd = ab.subgrid(args.step)
    size = {"grid": [len(np.unique(z)), len(np.unique(yd))], "step": args.step,
            "strides": args.strides, "flat_strides": args.flat_strides,
            "deadbeat_strides": args.deadbeat_strides, "reduced": True}
    run = partial(_run, args)
    for name in names:
        t0 = time.perf_counter()
        what = "terrain statistics" if name == TABLE3 else \
            f"REDUCED: {size['grid'][0]} x {size['grid'][1]} ICs"
        print(f"ablation {name} ({what})", flush=True)
        if name == TABLE3:
            summary = {"windows": ab.literal_table3()}
        elif name in TABLE7:
            summary = _table7(run, name, z, yd, args)
        else:
            summary = _open_loop(run, name, z, yd, args)
        summary.update(name=name, size=size, seconds=time.perf_counter() - t0,
                       machine=_machine())
        _save(Path(args.json) / f"{name}.json", summary)
    return 0


def _run(args, name, task, table, config, chunk):
    cfg = {**config, "step": args.step}
    return run_chunked(task, table, chunk_size=chunk, out_dir=Path(args.out) / name,
                       config=cfg, workers=args.workers, desc=name, progress=factory())


def _gaits(run, z, yd):
    table = ab.gait_table(z, yd)
    res = run("gaits", partial(gait_controls_task, k=PAPER_K, c=PAPER_C), table,
              {"stage": "gaits"}, max(len(z) // 4, 1))
    return ab.controls_by_model(table, res)


def _open_loop(run, name, z, yd, args) -> dict:
    base = open_loop_table(_gaits(run, z, yd))
    held = None
    if name == "tdslip_theta_held":
        slip = (base["model"] == 0) & (base["terrain"] == 1)
        ics = {k: base[k][slip] for k in ("z0", "ydot0", "theta_td")}
        held = run("held_gaits", partial(ab.held_task), ics, {"stage": "held"},
                   max(len(z) // 4, 1))
    rows, kw = ab.variant(name, base, held)
    task = partial(open_loop_task, n_rough=args.strides, n_flat=args.flat_strides, **kw)
    cfg = {"stage": name, "strides": args.strides, "flat": args.flat_strides}
    res = run(name, task, rows, cfg, len(z))
    out = ab.open_loop_summary(rows, res, PAPER_456)
    out["meaning"] = ab.OPEN_LOOP.get(name, f"item 4: SLIP on flat ground, IC +-{ab.DRIFT:g}")
    if held is not None:
        r = np.asarray(held["residual"], float)
        out["held_residual"] = {"median": float(np.median(r[np.isfinite(r)])),
                                "solved": float(np.mean(np.isfinite(held["alpha"]))),
                                "below_fp_tol": float(np.mean(r <= ab.FP_TOL))}
    return out


def _table7(run, name, z, yd, args) -> dict:
    rows = deadbeat_table(z, yd)
    task = partial(deadbeat_task, n_strides=args.deadbeat_strides, mode="blind",
                   centred=TABLE7[name])
    res = run(name, task, rows, {"stage": name, "strides": args.deadbeat_strides}, len(z))
    return {"P_a": ab.deadbeat_pa(rows, res), "centred": TABLE7[name]}


def _machine() -> dict:
    return {"host": platform.node(), "cpus": os.cpu_count(), "load": os.getloadavg()[0],
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}


def _save(path: Path, summary: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=1, sort_keys=True, default=float) + "\n")
    print(f"wrote {path}", flush=True)
