"""Per-call wall time of the scalar map: ``model.apex_map`` (the compiled engine) and
``model.apex_map_reference`` (the Python path), median over N random strides.

``./dev python benchmarks/bench_scalar.py [N]``: default models (k = 36, c = 0), flat
ground, apexes z in [1.01, 2], ydot in [0.032, 3.2], theta_td the MD-SLIP symmetric angle
+- 0.2, C0, C1 in +-0.3, alpha in [-0.3, 0.8].  Prints the load average before and after.
Older code (no ``apex_map_reference``; its ``apex_map`` was the Python path) can be timed
with ``PYTHONPATH=<its checkout>``.
"""
import os
import statistics
import sys
import time

import numpy as np

from mdslip_core import MDSLIP, SLIP, TDSLIP, Apex


def main(n=1000):
    rng = np.random.default_rng(15)
    z, yd = rng.uniform(1.01, 2.0, n), rng.uniform(0.032, 3.2, n)
    sym = np.array([MDSLIP().symmetric_theta_td(Apex(z[i], yd[i]), 100) for i in range(n)])
    th = np.where(np.isfinite(sym), sym, rng.uniform(0.1, 0.7, n)) + rng.uniform(-0.2, 0.2, n)
    ctrl = {"MD-SLIP": [{"C0": a, "C1": b} for a, b in rng.uniform(-0.3, 0.3, (n, 2))],
            "TD-SLIP": [{"alpha": a} for a in rng.uniform(-0.3, 0.8, n)], "SLIP": [{}] * n}
    models = {"MD-SLIP": MDSLIP(), "TD-SLIP": TDSLIP(), "SLIP": SLIP()}
    for m in models.values():
        m.apex_map(Apex(1.3, 1.5), 0.3)  # load the kernels
    print("load average", os.getloadavg())
    for name, m in models.items():
        for method in ("apex_map_reference", "apex_map"):
            if not hasattr(m, method):  # code from before apex_map_reference existed
                continue
            f, ts, ok = getattr(m, method), [], 0
            for i in range(n):
                t0 = time.perf_counter_ns()
                ok += f(Apex(z[i], yd[i]), th[i], **ctrl[name][i]).ok
                ts.append(time.perf_counter_ns() - t0)
            print(f"{name:8s} {method:19s} median {statistics.median(ts) / 1e3:9.1f} us  "
                  f"p90 {np.percentile(ts, 90) / 1e3:9.1f} us  ok {ok}/{n}", flush=True)
    print("load average", os.getloadavg())


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1000)
