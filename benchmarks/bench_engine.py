"""Compiled stride engine (mdslip_core.engine) vs a plain per-stride solve_ivp baseline.

Usage::

    .venv/bin/python benchmarks/bench_engine.py [--n 200000] [--baseline-seconds 6]

Measures, in one run:

* the batch kernel ``batch_mdslip`` (prange, 2 threads) on N random flat-ground
  MD-SLIP strides: z in [1.01, 2], ydot in [0.032, 3.2], k in [15, 100], c in [0, 2],
  theta_td = symmetric angle +- 0.2, C0, C1 in +-0.3 (the symmetric angles of a pool
  of 256 (z, ydot, k) draws, each reused with fresh offsets and controls);
* a plain per-stride baseline written the way a user would: closed-form flat-ground
  flight, and one ``scipy.integrate.solve_ivp`` stance (DOP853, rtol 1e-10, atol
  1e-12) of eqs 11-12 with the MD-SLIP law (eqs 13, 21 corrected) evaluated on the
  integrated state inside the right-hand side, and a terminal event on the leg force
  F = k (1 + dr_act - r) - c r' crossing zero downwards (liftoff, eq 33);
* their accuracy on the same strides (baseline vs engine next apex), so the ratio
  compares an engine that is at least as accurate as the baseline;
* the single-stride latency (wrapper and bare kernel, median / p99);
* JIT compile time on a cold cache and load time on a warm cache (fresh
  processes with a private ``NUMBA_CACHE_DIR``).

Rates are given per wall second and per process CPU second (``time.process_time``,
all threads): the machine may be shared, and the CPU rate is the fairer one then.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone

import numpy as np
from scipy.integrate import solve_ivp

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

from mdslip_core import MDSLIP, Apex, Flat  # noqa: E402
from mdslip_core.engine import batch_mdslip, mdslip_stride  # noqa: E402
from mdslip_core.engine import mdslip as kernels  # noqa: E402
from mdslip_core.engine.terrain import encode  # noqa: E402


# --------------------------------------------------------------------------- inputs
def inputs(n, seed=0, pool=256):
    rng = np.random.default_rng(seed)
    z0, yd0, k0 = rng.uniform(1.01, 2.0, pool), rng.uniform(0.032, 3.2, pool), \
        rng.uniform(15.0, 100.0, pool)
    sym = np.array([MDSLIP(k, 0.0).symmetric_theta_td(Apex(z, yd), 200)
                    for z, yd, k in zip(z0, yd0, k0, strict=True)])
    ok = np.isfinite(sym)
    z0, yd0, k0, sym = z0[ok], yd0[ok], k0[ok], sym[ok]
    j = rng.integers(0, z0.size, n)
    return {"z": z0[j], "ydot": yd0[j], "k": k0[j], "c": rng.uniform(0.0, 2.0, n),
            "theta_td": sym[j] + rng.uniform(-0.2, 0.2, n),
            "C0": rng.uniform(-0.3, 0.3, n), "C1": rng.uniform(-0.3, 0.3, n)}


# --------------------------------------------------------------------------- baseline
def baseline_stride(z, ydot, theta_td, k, c, C0, C1, rtol=1e-10, atol=1e-12):
    """One flat-ground stride: closed-form flight, solve_ivp stance. (z', ydot', ok)."""
    s, co = math.sin(theta_td), math.cos(theta_td)
    if z < co:
        return math.nan, math.nan, False
    t_d = math.sqrt(2.0 * (z - co))
    rd0 = -ydot * s - t_d * co
    thd0 = -ydot * co + t_d * s
    if thd0 == 0.0 or math.sin(theta_td + C1) == 0.0:
        return math.nan, math.nan, False
    A0 = (co - thd0 * thd0) / k  # eq 14: zero leg force at touchdown
    B0 = (2.0 * rd0 * thd0 - s) / (math.sin(theta_td + C1) * thd0)  # eq 22: tau(0) = 0

    def law(t, r, th, rd, thd):  # eqs 13 and 21 (corrected) on the measured state
        dr_act = (math.cos(th) - r * thd * thd + c * rd) / k - A0 + C0 * t
        tau = 2.0 * r * rd * thd - r * math.sin(th) - B0 * r * r * math.sin(th + C1) * thd
        return dr_act, tau

    def rhs(t, x):  # eqs 11-12
        r, th, rd, thd = x
        dr_act, tau = law(t, r, th, rd, thd)
        rdd = r * thd * thd + k * (1.0 - r + dr_act) - math.cos(th) - c * rd
        thdd = (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)
        return [rd, thd, rdd, thdd]

    def liftoff(t, x):  # leg force along the leg
        r, th, rd, thd = x
        dr_act, _ = law(t, r, th, rd, thd)
        return k * (1.0 + dr_act - r) - c * rd

    liftoff.terminal = True
    liftoff.direction = -1
    sol = solve_ivp(rhs, (0.0, 20.0), [1.0, theta_td, rd0, thd0], method="DOP853",
                    rtol=rtol, atol=atol, events=liftoff)
    if sol.status != 1 or not sol.t_events[0].size:
        return math.nan, math.nan, False
    r, th, rd, thd = sol.y_events[0][0]
    yd = -rd * math.sin(th) - r * math.cos(th) * thd
    zd = rd * math.cos(th) - r * math.sin(th) * thd
    if yd < 0.0 or zd <= 0.0 or r <= 0.0:
        return math.nan, math.nan, False
    return (z - 0.5 * t_d * t_d - co) + r * math.cos(th) + 0.5 * zd * zd, yd, True


# --------------------------------------------------------------------------- compile time
_CHILD = r"""
import time, sys
t0 = time.perf_counter()
from mdslip_core import paper_terrain
from mdslip_core.engine import mdslip_stride, batch_mdslip, run_strides
t1 = time.perf_counter()
mdslip_stride(1.3, 1.0, 0.25, 36.0, 0.5, 0.0, 0.0)
mdslip_stride(1.3, 1.0, 0.25, 36.0, 0.5, 0.0, 0.0, terrain=paper_terrain(4))
batch_mdslip([1.3, 1.4], 1.0, 0.25, 36.0, threads=2)
run_strides([1.3, 1.4], 1.0, 0.25, 3, 36.0, threads=2)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def compile_times():
    """(import s, first calls s) on a cold cache, then the same on the warm cache."""
    out = []
    with tempfile.TemporaryDirectory(prefix="numba_cache_") as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d, PYTHONPATH=ROOT)
        for _ in range(2):
            p = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True,
                               text=True, check=True)
            out.append(tuple(float(v) for v in p.stdout.split()))
    return out


# --------------------------------------------------------------------------- main
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=200_000, help="batch strides")
    ap.add_argument("--baseline-seconds", type=float, default=6.0)
    ap.add_argument("--latency-calls", type=int, default=20_000)
    ap.add_argument("--no-compile", action="store_true", help="skip the cold-cache timing")
    args = ap.parse_args(argv)

    import numba
    import scipy

    now = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    load = os.getloadavg()
    print(f"bench_engine.py on {now}; {platform.node()} {platform.machine()}, "
          f"{os.cpu_count()} CPUs; load average at start {load[0]:.2f} {load[1]:.2f} "
          f"{load[2]:.2f}")
    print(f"Python {platform.python_version()}, numpy {np.__version__}, scipy "
          f"{scipy.__version__}, numba {numba.__version__}")

    if not args.no_compile:
        (i_cold, c_cold), (i_warm, c_warm) = compile_times()
        print(f"JIT: cold cache: import {i_cold:.2f} s + first calls (compile) {c_cold:.1f} s; "
              f"warm cache: import {i_warm:.2f} s + first calls (load) {c_warm:.2f} s")

    inp = inputs(args.n)
    a = [inp[k] for k in ("z", "ydot", "theta_td", "k", "c", "C0", "C1")]
    batch_mdslip(*(v[:100] for v in a), threads=2)  # warm (cache load)

    # batch kernel, 2 threads: best of 3
    rates = []
    for _ in range(3):
        w0, c0 = time.perf_counter(), time.process_time()
        b = batch_mdslip(*a, threads=2)
        rates.append((args.n / (time.perf_counter() - w0), args.n / (time.process_time() - c0)))
    eng_wall = max(r[0] for r in rates)
    eng_cpu = max(r[1] for r in rates)
    codes = np.bincount(b.failure, minlength=9)
    print(f"engine batch_mdslip, N = {args.n}, 2 threads: {eng_wall:,.0f} strides/s wall, "
          f"{eng_cpu:,.0f} per CPU s (best of 3); success {codes[0] / args.n:.1%}, "
          f"failure codes {dict((i, int(v)) for i, v in enumerate(codes) if v)}")
    w0, c0 = time.perf_counter(), time.process_time()
    b1 = batch_mdslip(*a, threads=1)
    print(f"   (1 thread: {args.n / (time.perf_counter() - w0):,.0f} strides/s wall, "
          f"{args.n / (time.process_time() - c0):,.0f} per CPU s)")
    assert np.array_equal(b1.failure, b.failure)

    # baseline on the first strides of the same inputs, for >= baseline_seconds
    m = 0
    errs = []
    w0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - w0 < args.baseline_seconds or m < 20:
        zb, ydb, ok = baseline_stride(*(v[m] for v in a))
        if ok and b.failure[m] == 0:
            errs.append(max(abs(zb - b.z[m]), abs(ydb - b.ydot[m])))
        m += 1
    base_wall = m / (time.perf_counter() - w0)
    base_cpu = m / (time.process_time() - c0)
    errs = np.array(errs)
    print(f"baseline solve_ivp DOP853 rtol 1e-10 atol 1e-12: {m} strides, {base_wall:,.1f} "
          f"strides/s wall, {base_cpu:,.1f} per CPU s; |apex difference| to the engine on "
          f"{errs.size} successful strides: median {np.median(errs):.1e}, max {errs.max():.1e}")
    print(f"RATIO engine (2 threads) / baseline: {eng_wall / base_wall:,.0f}x wall, "
          f"{eng_cpu / base_cpu:,.0f}x per CPU s  (goal >= 2000x)")
    print("   (engine vs the scalar map MDSLIP.apex_map: ~1e-14 relative, "
          "python benchmarks/agreement.py)")

    # single-stride latency
    kind, params = encode(Flat())
    n_lat = args.latency_calls
    for label, call in (
            ("mdslip_stride (validated wrapper)",
             lambda i: mdslip_stride(a[0][i], a[1][i], a[2][i], a[3][i], a[4][i], a[5][i],
                                     a[6][i], terrain=(kind, params))),
            ("stride kernel (bare dispatcher call)",
             lambda i: kernels.stride(a[0][i], a[1][i], 0.0, a[2][i], a[5][i], a[6][i], a[3][i],
                                      a[4][i], kind, params, 20.0))):
        call(0)
        lat = np.empty(n_lat)
        for i in range(n_lat):
            t = time.perf_counter_ns()
            call(i)
            lat[i] = time.perf_counter_ns() - t
        print(f"single stride, {label}: median {np.median(lat) / 1e3:.1f} us, "
              f"p99 {np.percentile(lat, 99) / 1e3:.1f} us ({n_lat} calls)")
    load = os.getloadavg()
    print(f"load average at end {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
