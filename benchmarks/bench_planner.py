"""P3: ``DeadbeatPlanner.plan`` latency per apex (warm start, apex within 2 % of target).

Usage::

    .venv/bin/python benchmarks/bench_planner.py [--plans 300] [--seed 0]

Per model (paper parameters: k = 36, c = 0.96; SLIP conservative, c = 0): 6 targets on
the paper's apex box; for each target one warm-up plan, then ``--plans / 6`` plans from
apexes drawn within +-2 % of the target (z and ydot; for the conservative SLIP the apex
keeps the target's energy, else no exact plan exists), each plan warm-started by the
previous one, as in a closed loop.  Prints median, p99 and max wall time per plan, the
thread CPU time per plan (``time.thread_time``: on a shared machine the wall-time tail
is mostly preemption by other processes, a few ms per time slice; "off CPU > 1 ms"
counts the plans whose wall time exceeds their CPU time by more than 1 ms; ``--pace``
sleeps before each plan, as a planner node idles between apexes, instead of running the
plans back to back), the
share of plans that reach the target (``ok``) and the largest relative error of the
predicted next apex to the target over those, checked again against the *scalar* map's
Python path ``model.apex_map_reference`` with the planned controls.  Then the failure
path: a quarter as many plans from the same kind of apexes toward the unreachable
target :data:`UNREACHABLE` (every plan must come back flagged, ``ok`` 0 %).
Single-threaded (plans are serial).
"""
from __future__ import annotations

import argparse
import datetime
import math
import os
import platform
import time

import numpy as np

from mdslip_core import Apex
from mdslip_core.analysis.deadbeat import DeadbeatPlanner
from mdslip_core.models import paper_model

TARGETS = [(1.3, 1.0), (1.5, 2.0), (1.2, 0.6), (1.7, 2.5), (1.4, 1.5), (1.6, 3.0)]
UNREACHABLE = Apex(500.0, 0.5)  #: the planners' target in the failure-path rows


def bench(name, n_plans, rng, unreachable=False, pace=0.0):
    """One row; ``unreachable``: the same apexes, planned toward :data:`UNREACHABLE`;
    ``pace``: seconds slept before each plan (0: back to back)."""
    model = paper_model(name)
    per = max(n_plans // len(TARGETS), 1)
    times, cpu, rel, oks, total = [], [], [], 0, 0
    for zt, ydt in TARGETS:
        target = UNREACHABLE if unreachable else Apex(zt, ydt)
        planner = DeadbeatPlanner(model, target)
        planner.plan(Apex(zt * 1.01, ydt * 0.99))  # warm-up (and warm start)
        for _ in range(per):
            ez, ey = rng.uniform(-0.02, 0.02, 2)
            if name == "SLIP":  # same energy as the target
                z = zt * (1 + ez)
                e = zt + 0.5 * ydt**2
                apex = Apex(z, math.sqrt(max(2 * (e - z), 1e-6)))
            else:
                apex = Apex(zt * (1 + ez), ydt * (1 + ey))
            if pace:
                time.sleep(pace)
            t0, c0 = time.perf_counter(), time.thread_time()
            plan = planner.plan(apex)
            cpu.append(time.thread_time() - c0)
            times.append(time.perf_counter() - t0)
            total += 1
            if plan.ok:
                oks += 1
                r = model.apex_map_reference(apex, plan.theta_td, **plan.controls)  # Python check
                rel.append(max(abs(r.apex.z / target.z - 1), abs(r.apex.ydot / target.ydot - 1)))
    t, c = np.array(times) * 1e3, np.array(cpu) * 1e3
    return {"model": name + (" (unreachable)" if unreachable else ""), "n": total,
            "median_ms": float(np.median(t)),
            "p99_ms": float(np.percentile(t, 99)), "max_ms": float(t.max()),
            "cpu_median_ms": float(np.median(c)), "cpu_p99_ms": float(np.percentile(c, 99)),
            "cpu_max_ms": float(c.max()), "off_cpu": int(np.sum(t - c > 1.0)),
            "ok": oks / total, "max_rel": float(max(rel)) if rel else math.nan}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--plans", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--models", default="MD-SLIP,TD-SLIP,SLIP")
    ap.add_argument("--pace", type=float, default=0.0,
                    help="ms slept before each plan, as a planner node between apexes")
    a = ap.parse_args()
    import numba

    numba.set_num_threads(1)
    now = datetime.datetime.now().astimezone().isoformat(timespec="minutes")
    print(f"bench_planner.py on {now}; {platform.node()} {platform.machine()}, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()}, pace {a.pace:g} ms")
    rng = np.random.default_rng(a.seed)
    print("| model | plans | median [ms] | p99 [ms] | max [ms] | CPU median / p99 / max [ms] "
          "| off CPU > 1 ms | ok | max rel. error (scalar map) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, bad in [(m, bad) for bad in (False, True) for m in a.models.split(",")]:
        r = bench(name, a.plans // 4 if bad else a.plans, rng, bad, a.pace * 1e-3)
        print(f"| {r['model']} | {r['n']} | {r['median_ms']:.3f} | {r['p99_ms']:.3f} | "
              f"{r['max_ms']:.2f} | {r['cpu_median_ms']:.3f} / {r['cpu_p99_ms']:.3f} / "
              f"{r['cpu_max_ms']:.2f} | {r['off_cpu']} | {100 * r['ok']:.0f} % | "
              f"{r['max_rel']:.1e} |", flush=True)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
