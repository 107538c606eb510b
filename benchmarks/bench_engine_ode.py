"""Strides/s of the compiled SLIP / TD-SLIP stance kernel vs a plain ``solve_ivp`` baseline.

Usage::

    .venv/bin/python benchmarks/bench_engine_ode.py              # N = 20,000 hoppers
    .venv/bin/python benchmarks/bench_engine_ode.py --n 4000 --baseline-n 100 --ref-n 60

For random flat-ground stances from the paper's box (k in [15, 100], c in [0, 2], apex
z in [1.01, 2], ydot in [0.032, 3.2], theta_td = the symmetric angle +- 0.15; TD-SLIP
also alpha in [-1, 1]) it times, in the same run:

(a) the baseline a user would write: one ``scipy.integrate.solve_ivp`` per stance
    (DOP853, rtol 1e-10, atol 1e-12, terminal liftoff event on the leg force), and for
    TD-SLIP the secant on t_f (``|T_lo(t_f) - t_f| < 1e-10``) around it;
(b) :func:`mdslip_core.engine.ode.batch_stance` at the same tolerances (4 states, no
    work integrals: what the baseline computes), prange over all hoppers;
(c) the kernel at its defaults (rtol 1e-12, atol 1e-13, work integrals, t_f to 1e-12:
    the scalar model's settings).

Accuracy of (a), (b), (c) is measured on a subset against a tight independent solution
(DOP853 rtol 1e-13, atol 1e-15, integration split at t_f, t_f consistent to 1e-14), so
the speed ratio compares methods of matched accuracy.  Times are process CPU time
(``time.process_time``, summed over threads: the machine is shared) and wall time; the
headline ratio is per CPU second.  JIT times: compile in a fresh process with an empty
cache (cold) and a process loading that cache (warm).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
import warnings
from datetime import datetime, timezone

import numpy as np
from scipy.integrate import solve_ivp

from mdslip_core import MDSLIP, Apex

HORIZON = 20.0
BASE_RTOL, BASE_ATOL, BASE_TF_TOL = 1e-10, 1e-12, 1e-10


# --- inputs --------------------------------------------------------------------------
def make_inputs(n, td, seed=0, pool=300):
    """Touchdown states of n hoppers; symmetric angles on a pool of (k, c, apex) draws."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(15.0, 100.0, pool)
    c = rng.uniform(0.0, 2.0, pool)
    z = rng.uniform(1.01, 2.0, pool)
    yd = rng.uniform(0.032, 3.2, pool)
    sym = np.array([MDSLIP(k[i], c[i]).symmetric_theta_td(Apex(z[i], yd[i]), n_scan=40)
                    for i in range(pool)])
    sym = np.where(np.isfinite(sym), sym, rng.uniform(0.05, 0.6, pool))
    j = rng.integers(0, pool, n)
    th = sym[j] + rng.uniform(-0.15, 0.15, n)
    s, co = np.sin(th), np.cos(th)
    zd = -np.sqrt(np.maximum(2.0 * (z[j] - co), 0.0))
    return {"k": k[j], "c": c[j], "theta": th, "rdot": -yd[j] * s + zd * co,
            "thetadot": -yd[j] * co - zd * s,
            "alpha": rng.uniform(-1.0, 1.0, n) if td else np.zeros(n)}


# --- (a) the baseline ----------------------------------------------------------------
def baseline_stance(k, c, theta, rdot, thetadot, alpha, rtol=BASE_RTOL, atol=BASE_ATOL,
                    tf_tol=BASE_TF_TOL):
    """Plain per-stance solve_ivp; TD-SLIP by a secant on t_f.  (t_lo, state) or nan."""
    x0 = [1.0, theta, rdot, thetadot]

    def run(tau0, t_f):
        def rhs(t, x):
            r, th, rd, thd = x
            tau = tau0 * (1.0 - t / t_f) if t <= t_f else 0.0
            return [rd, thd, r * thd * thd + k * (1.0 - r) - math.cos(th) - c * rd,
                    (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)]

        def liftoff(t, x):
            return k * (1.0 - x[0]) - c * x[2]

        liftoff.terminal, liftoff.direction = True, -1
        sol = solve_ivp(rhs, (0.0, HORIZON), x0, method="DOP853", rtol=rtol, atol=atol,
                        events=liftoff)
        if sol.t_events[0].size:
            return float(sol.t_events[0][0]), sol.y_events[0][0]
        return math.nan, None

    t_lo, x = run(0.0, math.inf)
    if alpha == 0.0:
        return t_lo, x
    tau0 = alpha / thetadot
    a = t_lo if math.isfinite(t_lo) else math.pi / math.sqrt(k)
    ga = run(tau0, a)[0] - a
    b = a + ga if math.isfinite(ga) else 0.9 * a
    for _ in range(60):
        t_lo, x = run(tau0, b)
        gb = t_lo - b
        if not math.isfinite(gb):
            return math.nan, None
        if abs(gb) < tf_tol:
            return t_lo, x
        a, ga, b = b, gb, (b - gb * (b - a) / (gb - ga) if gb != ga else b + gb)
    return math.nan, None


# --- tight reference ------------------------------------------------------------------
def reference_stance(k, c, theta, rdot, thetadot, alpha):
    """DOP853 at rtol 1e-13, split at t_f; t_f consistent to 1e-14.  (t_lo, state)."""
    x0 = [1.0, theta, rdot, thetadot]
    tau0 = alpha / thetadot if alpha != 0.0 else 0.0

    def run(t_f):
        def rhs(on):
            def f(t, x):
                r, th, rd, thd = x
                tau = tau0 * (1.0 - t / t_f) if on else 0.0
                return [rd, thd, r * thd * thd + k * (1.0 - r) - math.cos(th) - c * rd,
                        (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)]
            return f

        def liftoff(t, x):
            return k * (1.0 - x[0]) - c * x[2]

        liftoff.terminal, liftoff.direction = True, -1
        t0, y0 = 0.0, x0
        for t1, on in ([(t_f, True), (HORIZON, False)] if tau0 else [(HORIZON, False)]):
            sol = solve_ivp(rhs(on), (t0, t1), y0, method="DOP853", rtol=1e-13, atol=1e-15,
                            events=liftoff)
            if sol.t_events[0].size:
                return float(sol.t_events[0][0]), sol.y_events[0][0]
            t0, y0 = sol.t[-1], sol.y[:, -1]
        return math.nan, None

    if tau0 == 0.0:
        return run(math.inf)
    t_p = run(math.inf)[0]
    a = t_p if math.isfinite(t_p) else math.pi / math.sqrt(k)
    ga = run(a)[0] - a
    b = a + ga
    for _ in range(60):
        t_lo, x = run(b)
        gb = t_lo - b
        if not math.isfinite(gb):
            return math.nan, None
        if abs(gb) < 1e-14 or gb == ga:
            return t_lo, x
        a, ga, b = b, gb, b - gb * (b - a) / (gb - ga)
    return math.nan, None


# --- measurement ----------------------------------------------------------------------
def timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - w0


def kernel(inp, sl=slice(None), **kw):
    from mdslip_core.engine.ode import batch_stance

    return batch_stance(inp["theta"][sl], inp["rdot"][sl], inp["thetadot"][sl],
                        inp["k"][sl], inp["c"][sl], inp["alpha"][sl], **kw)


MATCHED = {"rtol": BASE_RTOL, "atol": BASE_ATOL, "tf_tol": BASE_TF_TOL, "work": False}


def errors(t_lo, x, ref_t, ref_x):
    """Max |difference| over (t_lo, r, theta, rdot, thetadot) per hopper (nan: failed)."""
    a = np.column_stack([t_lo, x])
    b = np.column_stack([ref_t, ref_x])
    return np.abs(a - b).max(axis=1)


def bench_model(name, td, n, n_base, n_ref, seed):
    inp = make_inputs(n, td, seed)
    kernel(inp, slice(0, 8), **MATCHED)  # compile / load outside the timing
    kernel(inp, slice(0, 8))
    res = {"model": name, "n": n}
    # (b), (c): batch kernel on all hoppers
    bm, cpu_m, wall_m = timed(lambda: kernel(inp, **MATCHED))
    bd, cpu_d, wall_d = timed(lambda: kernel(inp))
    res["kernel_matched"] = {"cpu_per_s": n / cpu_m, "wall_per_s": n / wall_m,
                             "ok": float(bm.ok.mean()), "steps_mean": float(bm.steps.mean())}
    res["kernel_default"] = {"cpu_per_s": n / cpu_d, "wall_per_s": n / wall_d,
                             "ok": float(bd.ok.mean()), "steps_mean": float(bd.steps.mean())}
    # (a): baseline on the first n_base hoppers
    args = [(inp["k"][i], inp["c"][i], inp["theta"][i], inp["rdot"][i], inp["thetadot"][i],
             inp["alpha"][i]) for i in range(max(n_base, n_ref))]
    base, cpu_b, wall_b = timed(lambda: [baseline_stance(*a) for a in args[:n_base]])
    res["baseline"] = {"cpu_per_s": n_base / cpu_b, "wall_per_s": n_base / wall_b,
                       "n": n_base}
    # accuracy on the first n_ref hoppers
    base += [baseline_stance(*a) for a in args[n_base:n_ref]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = [reference_stance(*a) for a in args[:n_ref]]
    ref_t = np.array([r[0] for r in ref])
    ref_x = np.array([r[1] if r[1] is not None else np.full(4, np.nan) for r in ref])
    keep = np.isfinite(ref_t)
    acc = {}
    for key, (t_lo, x) in {
        "baseline": (np.array([b[0] for b in base[:n_ref]]),
                     np.array([b[1] if b[1] is not None else np.full(4, np.nan)
                               for b in base[:n_ref]])),
        "kernel_matched": (bm.t_lo[:n_ref], bm.liftoff[:n_ref]),
        "kernel_default": (bd.t_lo[:n_ref], bd.liftoff[:n_ref]),
    }.items():
        e = errors(t_lo, x, ref_t, ref_x)[keep]
        acc[key] = {"max": float(np.nanmax(e)), "median": float(np.nanmedian(e)),
                    "outcome_mismatch": int(np.sum(np.isnan(e)))}
    res["accuracy"] = acc
    res["ref_n"] = int(keep.sum())
    res["ratio_cpu_matched"] = res["kernel_matched"]["cpu_per_s"] / res["baseline"]["cpu_per_s"]
    res["ratio_wall_matched"] = (res["kernel_matched"]["wall_per_s"]
                                 / res["baseline"]["wall_per_s"])
    res["ratio_cpu_default"] = res["kernel_default"]["cpu_per_s"] / res["baseline"]["cpu_per_s"]
    return res


_JIT_SNIPPET = """
import time, json
t0 = time.perf_counter(); c0 = time.process_time()
from mdslip_core.engine.ode import stance, batch_stance
import numpy as np
t1 = time.perf_counter()
stance(0.3, -1.2, -2.0, k=36.0, c=0.5, alpha=0.4)
t2 = time.perf_counter()
batch_stance(np.full(4, 0.3), -1.2, -2.0, k=36.0, c=0.5, alpha=0.4)
t3 = time.perf_counter()
stance(0.3, -1.2, -2.0, k=36.0, c=0.5, alpha=0.4)
t4 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "scalar_first": t2 - t1, "batch_first": t3 - t2,
                  "scalar_again": t4 - t3, "cpu": time.process_time() - c0}))
"""


def jit_times():
    """Cold (empty cache dir) and warm (that cache loaded) first-call times, fresh processes."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="numba_cache_") as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for key in ("cold", "warm"):
            p = subprocess.run([sys.executable, "-c", _JIT_SNIPPET], env=env,
                               capture_output=True, text=True, check=True)
            out[key] = json.loads(p.stdout.strip().splitlines()[-1])
    return out


def machine():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    import numba
    import scipy

    return {"cpu": cpu, "cores": os.cpu_count(), "numba_threads": numba.get_num_threads(),
            "load_avg": os.getloadavg(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds")}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=20000, help="hoppers in the kernel batch")
    p.add_argument("--baseline-n", type=int, default=200, help="stances timed in the baseline")
    p.add_argument("--ref-n", type=int, default=100, help="stances checked against the reference")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-jit", action="store_true", help="skip the cold/warm JIT subprocesses")
    p.add_argument("--json", help="also write the results here")
    a = p.parse_args(argv)
    m = machine()
    print(f"# {m['date']}  {m['cpu']}, {m['cores']} cores, numba threads {m['numba_threads']}, "
          f"load avg {m['load_avg'][0]:.2f} {m['load_avg'][1]:.2f} {m['load_avg'][2]:.2f}")
    print(f"# python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, numba {m['numba']}")
    results = {"machine": m, "models": []}
    if not a.no_jit:
        j = jit_times()
        results["jit"] = j
        print(f"JIT cold (empty cache): import {j['cold']['import']:.2f} s, first stance "
              f"{j['cold']['scalar_first']:.2f} s, first batch {j['cold']['batch_first']:.2f} s; "
              f"warm (cached): import {j['warm']['import']:.2f} s, first stance "
              f"{j['warm']['scalar_first']:.3f} s, first batch {j['warm']['batch_first']:.3f} s; "
              f"in-process repeat {j['warm']['scalar_again'] * 1e6:.0f} us")
    for name, td in (("SLIP", False), ("TD-SLIP", True)):
        r = bench_model(name, td, a.n, a.baseline_n, a.ref_n, a.seed + td)
        results["models"].append(r)
        km, kd, b, acc = r["kernel_matched"], r["kernel_default"], r["baseline"], r["accuracy"]
        print(f"\n{name}: N = {a.n} kernel hoppers, {b['n']} baseline stances, "
              f"{r['ref_n']} checked against the tight reference")
        print(f"  {'method':34s} {'strides/CPU-s':>14s} {'strides/wall-s':>15s} "
              f"{'max err':>9s} {'median err':>10s} {'mismatch':>8s}")
        for key, label, v in (("baseline", "solve_ivp DOP853 1e-10/1e-12", b),
                              ("kernel_matched", "kernel  rtol 1e-10 (matched)", km),
                              ("kernel_default", "kernel  rtol 1e-12 + work", kd)):
            e = acc[key]
            print(f"  {label:34s} {v['cpu_per_s']:14.0f} {v['wall_per_s']:15.0f} "
                  f"{e['max']:9.1e} {e['median']:10.1e} {e['outcome_mismatch']:8d}")
        print(f"  ratio kernel/baseline at matched tolerance: {r['ratio_cpu_matched']:.0f}x per "
              f"CPU second, {r['ratio_wall_matched']:.0f}x wall; kernel at rtol 1e-12: "
              f"{r['ratio_cpu_default']:.0f}x per CPU second (goal >= 200x)")
    m2 = os.getloadavg()
    print(f"\n# load avg at the end {m2[0]:.2f} {m2[1]:.2f} {m2[2]:.2f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=1, default=float)
    return results


if __name__ == "__main__":
    main()
