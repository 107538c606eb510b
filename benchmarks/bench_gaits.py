"""Cost of one campaign gait per model (docs/stability.md section 4).

Usage::

    ./dev python benchmarks/bench_gaits.py [--repeat 5]

Times ``analysis.stability.stability_at`` (fixed point and its central-difference
Jacobian) for SLIP (c = 0), TD-SLIP and the symmetric MD-SLIP gait at 5 apexes of the IC
box, and TD-SLIP at apexes where it has no gait (the solver's stride budget), on one
thread after a warm-up call (compiled kernels loaded).  Prints one JSON line: per model
the least wall time of ``--repeat`` calls [ms] at each apex, with machine, date and load.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import datetime, timezone

from mdslip_core.analysis.stability import stability_at
from mdslip_core.engine import api
from mdslip_core.models import paper_model
from mdslip_core.state import Apex

APEXES = ((1.2, 0.5), (1.5, 1.5), (1.9, 3.0), (1.1, 2.5), (1.8, 0.3))
NO_GAIT = ((1.01, 0.032), (1.06, 0.064), (1.11, 0.096))  #: low and slow: TD-SLIP has none
MODELS = {"SLIP": paper_model("SLIP"), "TD-SLIP": paper_model("TD-SLIP"),
          "MD-SLIP": paper_model("MD-SLIP")}


def best_ms(model, apex, repeat):
    """(least wall time [ms] of ``repeat`` calls, whether a gait was found)."""
    found, best = False, float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        found = stability_at(model, Apex(*apex)) is not None
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best, found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    api.SERIAL = True
    out = {"machine": platform.node(), "cpus": os.cpu_count(),
           "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
           "load_before": os.getloadavg()[0]}
    for name, model in MODELS.items():
        best_ms(model, APEXES[0], 1)  # warm-up: load the compiled kernels
        out[name] = {f"{z:g},{yd:g}": round(best_ms(model, (z, yd), args.repeat)[0], 2)
                     for z, yd in APEXES}
    out["TD-SLIP no gait"] = {}
    for z, yd in NO_GAIT:
        ms, found = best_ms(MODELS["TD-SLIP"], (z, yd), args.repeat)
        out["TD-SLIP no gait"][f"{z:g},{yd:g}"] = None if found else round(ms, 2)
    out["load_after"] = os.getloadavg()[0]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
