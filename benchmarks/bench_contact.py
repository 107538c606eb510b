"""Cost of the unilateral contact check (issue 19, item 6): Tables 4-6 stride mix with and
without ``mu``.

The mix: SLIP (c = 0), TD-SLIP and MD-SLIP (paper k, c) on paper terrains 1-7, apexes
drawn in the IC box (z in [1.01, 2], ydot in [0.032, 3.2]), the symmetric touchdown angle
of each apex (the gaits' neighbourhood), C0, C1 ~ U(-0.1, 0.1), alpha ~ U(-0.2, 0.2).
Each model's batches of single strides over the 7 terrains (``batch_apex_map``, one
thread) run with mu None, 1e3 (the check runs in every stride; it fails only where the
stance pulls or needs |T/N| > 1e3) and 0.8, interleaved; best of ``--repeat`` wall times.
Usage: ``./dev python benchmarks/bench_contact.py [--n 400]``.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from mdslip_core import Apex, paper_terrain
from mdslip_core.batch import batch_apex_map
from mdslip_core.models import paper_model


def inputs(n, seed=0):
    rng = np.random.default_rng(seed)
    z, yd = rng.uniform(1.01, 2.0, n), rng.uniform(0.032, 3.2, n)
    md = paper_model("MD-SLIP")
    th = np.array([md.symmetric_theta_td(Apex(a, b)) for a, b in zip(z, yd, strict=True)])
    th = np.where(np.isfinite(th), th, 0.3)
    return z, yd, th, rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n), \
        rng.uniform(-0.2, 0.2, n)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=400, help="strides per (model, terrain)")
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args(argv)
    z, yd, th, c0, c1, alpha = inputs(a.n)
    ctrl = {"SLIP": {}, "TD-SLIP": {"alpha": alpha}, "MD-SLIP": {"C0": c0, "C1": c1}}
    totals = {}
    print(f"load average before: {os.getloadavg()}")
    for name, kw in ctrl.items():
        model = paper_model(name)
        for mu in (None, 1e3, 0.8):  # warm-up: load the cached kernels
            batch_apex_map(model, z[:4], yd[:4], th[:4], mu=mu, threads=1,
                           **{k: v[:4] for k, v in kw.items()})
        best = {mu: np.inf for mu in (None, 1e3, 0.8)}
        slips = {}
        for _ in range(a.repeat):  # interleaved: a load change hits every mu alike
            for mu in best:
                t0 = time.perf_counter()
                n_slip = 0
                for t in range(1, 8):
                    b = batch_apex_map(model, z, yd, th, terrain=paper_terrain(t), mu=mu,
                                       threads=1, **kw)
                    n_slip += int(np.sum(b.failure == 9))
                best[mu] = min(best[mu], time.perf_counter() - t0)
                slips[mu] = n_slip
        for mu, sec in best.items():
            totals[(name, mu)] = sec
            print(f"{name:8s} mu={mu!s:6s} {1e6 * sec / (7 * a.n):8.1f} us/stride  "
                  f"TOE_SLIP {100 * slips[mu] / (7 * a.n):5.1f} %  ratio "
                  f"{sec / best[None]:.3f}", flush=True)
    for mu in (1e3, 0.8):
        mix = sum(totals[(m, mu)] for m in ctrl) / sum(totals[(m, None)] for m in ctrl)
        print(f"Tables 4-6 mix, mu={mu:g}: {mix:.3f} x the time without mu")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
