"""Issue 8 P2: the paper-size open-loop campaign (Tables 4-6) timed on a sample, extrapolated.

Usage::

    ./dev python benchmarks/bench_p2.py                      # 100 ICs (1 %), seed 0
    ./dev python benchmarks/bench_p2.py --ics 20 --models TD-SLIP

For ``--ics`` random ICs of the paper's 100 x 100 grid (``ic_grid``, ``--seed``), per
model: the gait controls (``gait_controls_task``) and the open loop (``open_loop_task``,
all 7 terrains, ``--rough`` terrain + ``--flat`` flat strides), in one process on the
numba threads; wall times, their split into the rough and flat phases, and the
extrapolation to the 10,000 ICs of the paper (x 10,000 / ics).  Prints one JSON line
per model, then one with machine, load and the table.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import datetime, timezone

import numpy as np

from mdslip_core.campaigns import common
from mdslip_core.campaigns.common import CONTROL_NAMES, MODELS, TERRAINS, ic_grid
from mdslip_core.campaigns.gaits import gait_controls_task
from mdslip_core.campaigns.open_loop import open_loop_task
from mdslip_core.terrain import FLAT

PAPER_ICS = 10_000


def _sample(n, seed):
    z, yd = ic_grid()
    idx = np.sort(np.random.default_rng(seed).choice(z.size, n, replace=False))
    return z[idx], yd[idx]


def _timed_simulate(phases):
    """Wrap ``common.simulate`` (the open loop's two phases) to add wall time per phase."""
    inner = common.simulate

    def simulate(model, terr, *args, **kw):
        t0 = time.perf_counter()
        res = inner(model, terr, *args, **kw)
        key = "flat" if terr is FLAT else "rough"
        phases[key] = phases.get(key, 0.0) + time.perf_counter() - t0
        return res

    return simulate


def _table(m, z, yd, g):
    """``open_loop_table``'s rows of model m alone: every terrain x IC."""
    cols = {"z0": z, "ydot0": yd, **{n: g[n] for n in CONTROL_NAMES}}
    nt = len(TERRAINS)
    return {"model": np.full(z.size * nt, m), "terrain": np.repeat(TERRAINS, z.size),
            **{n: np.tile(np.asarray(v, float), nt) for n, v in cols.items()}}


def run_model(m, z, yd, rough, flat):
    """(gait seconds, open-loop seconds, {phase: seconds}, open-loop result) of model m."""
    import mdslip_core.campaigns.open_loop as ol

    t0 = time.perf_counter()
    g = gait_controls_task({"model": np.full(z.size, m), "z0": z, "ydot0": yd})
    t_gait = time.perf_counter() - t0
    table = _table(m, z, yd, g)
    phases = {}
    saved = ol.simulate
    ol.simulate = _timed_simulate(phases)
    try:
        t0 = time.perf_counter()
        res = open_loop_task(table, n_rough=rough, n_flat=flat)
        t_ol = time.perf_counter() - t0
    finally:
        ol.simulate = saved
    return t_gait, t_ol, phases, res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ics", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rough", type=int, default=1000)
    ap.add_argument("--flat", type=int, default=1000)
    ap.add_argument("--models", default=",".join(MODELS))
    args = ap.parse_args()
    z, yd = _sample(args.ics, args.seed)
    # warm the JIT (cache load) outside the timings
    for m in range(len(MODELS)):
        run_model(m, z[:3], yd[:3], 2, 2)
    scale = PAPER_ICS / args.ics
    rows, total = [], 0.0
    load0 = os.getloadavg()
    for name in args.models.split(","):
        m = MODELS.index(name)
        t_gait, t_ol, phases, res = run_model(m, z, yd, args.rough, args.flat)
        ext = (t_gait + t_ol) * scale
        total += ext
        fails = {k: int(np.sum(res[k] != 0)) for k in ("fail1", "fail2")}
        rows.append({"model": name, "gaits_s": round(t_gait, 2), "open_loop_s": round(t_ol, 2),
                     "rough_s": round(phases.get("rough", 0.0), 2),
                     "flat_s": round(phases.get("flat", 0.0), 2),
                     "extrapolated_s": round(ext, 1), **fails})
        print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": platform.node(), "cpus": os.cpu_count(), "ics": args.ics,
        "seed": args.seed, "rough": args.rough, "flat": args.flat,
        "load_before": [round(v, 2) for v in load0],
        "load_after": [round(v, 2) for v in os.getloadavg()],
        "extrapolated_total_s": round(total, 1), "rows": rows}))


if __name__ == "__main__":
    main()
