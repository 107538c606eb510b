"""Strides per second of every model: scalar apex map, a plain solve_ivp baseline, batch engine.

Usage::

    ./dev python -m benchmarks.bench_models            # print the table
    ./dev python -m benchmarks.bench_models --write    # also update benchmarks/RESULTS.md

For each model (k = 36; c = 0 for SLIP, c = 0.96 otherwise) one set of random
apexes and controls (z in [1.01, 2], ydot in [0.032, 3.2], near-gait touchdown
angles) is run through

(a) ``model.apex_map_reference`` (the exact scalar map's Python path; ``model.apex_map``
    itself runs the engine's kernel of (c)),
(b) a plain per-stride baseline: closed-form flat-ground flight and one
    ``scipy.integrate.solve_ivp`` stance with a terminal liftoff event, integrating
    eqs 5-6 (SLIP), eqs 5-6 with the eq 10 torque ramp and a secant on t_f (TD-SLIP),
    or eqs 11-12 with ``MDSLIP.stance_law`` evaluated on the state (MD-SLIP), at rtol
    1e-10 and at the loosest rtol whose error matches the batch engine's,
(c) :func:`mdslip_core.batch.batch_apex_map` on N = 10,000 hoppers at once.

All are timed in the same run, in process CPU time (``time.process_time``: the
machine is shared, and wall time would mostly measure the other processes).  Errors are
measured against a tight reference (MD-SLIP: the closed form; SLIP and TD-SLIP: the
baseline at scipy's smallest rtol with capped steps), so that the matched ratio
compares equally accurate methods.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import re
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from benchmarks.baseline import RTOL, baseline_stride
from mdslip_core import MDSLIP, SLIP, TDSLIP, ActiveSLIP, Apex
from mdslip_core.batch import batch_apex_map

try:
    from tqdm.auto import tqdm
except ImportError:  # pragma: no cover
    tqdm = None

MATCH_RTOLS = (1e-10, 1e-11, 1e-12, 1e-13, 3e-14)  #: rtols tried to match the engine's error
#: the tight reference of the integrated models: DOP853 at scipy's smallest rtol with
#: steps capped at 2e-3 (~250 per stance: truncation far below rounding), secant to
#: 1e-14, TD-SLIP split at the torque ramp's kink t_f
REF = {"rtol": 2.5e-14, "atol": 1e-18, "max_step": 2e-3, "tf_tol": 1e-14, "split": True}
N_ERR = 30  #: strides per error measurement
HEADING = "## Models and batch engine"
RESULTS = Path(__file__).with_name("RESULTS.md")


# --- inputs --------------------------------------------------------------------------
def make_inputs(name: str, n: int, seed: int = 0) -> dict:
    """Random apexes and controls near each model's gaits (same for every method)."""
    rng = np.random.default_rng(seed)
    inp = {"z": rng.uniform(1.01, 2.0, n), "ydot": rng.uniform(0.032, 3.2, n),
           "theta_td": rng.uniform(0.25, 0.55, n)}
    if name == "TD-SLIP":
        inp["alpha"] = rng.uniform(0.0, 0.4, n)
    if name == "MD-SLIP":
        inp["C0"] = rng.uniform(-0.05, 0.05, n)
        inp["C1"] = rng.uniform(-0.05, 0.05, n)
    return inp


def models() -> dict:
    return {"SLIP": SLIP(36.0, 0.0), "TD-SLIP": TDSLIP(36.0, 0.96),
            "active SLIP": ActiveSLIP(36.0, 0.96), "MD-SLIP": MDSLIP(36.0, 0.96)}


def row(inp: dict, i: int) -> tuple[Apex, dict]:
    ctrl = {k: float(v[i]) for k, v in inp.items() if k not in ("z", "ydot")}
    return Apex(float(inp["z"][i]), float(inp["ydot"][i])), ctrl


# --- timing ----------------------------------------------------------------------------
def _loop(fn, n_inputs: int, seconds: float, min_count: int, desc: str):
    """Call fn(i) cyclically for at least ``seconds`` and ``min_count`` calls: calls/s."""
    bar = tqdm(desc=desc, unit="stride", leave=False,
               disable=not sys.stderr.isatty()) if tqdm else None
    count, t0 = 0, time.process_time()
    while True:
        fn(count % n_inputs)
        count += 1
        if bar is not None:
            bar.update()
        elapsed = time.process_time() - t0
        if elapsed >= seconds and count >= min_count:
            break
    if bar is not None:
        bar.close()
    return count / elapsed


def bench(name: str, model, n_batch: int, seconds: float, repeats: int) -> dict:
    inp = make_inputs(name, n_batch)
    out = {"model": name}

    def scalar(i):
        apex, ctrl = row(inp, i)
        return model.apex_map_reference(apex, **ctrl)

    out["scalar"] = _loop(scalar, n_batch, seconds, 20, f"{name} scalar")
    if name == "active SLIP":
        return out
    ctrl = {k: v for k, v in inp.items() if k not in ("z", "ydot", "theta_td")}
    batch_apex_map(model, inp["z"][:8], inp["ydot"][:8], inp["theta_td"][:8],
                   **{k: v[:8] for k, v in ctrl.items()})  # load the compiled kernels
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        res = batch_apex_map(model, inp["z"], inp["ydot"], inp["theta_td"], **ctrl)
        times.append(time.process_time() - t0)
    out["batch"] = n_batch / min(times)
    out["batch_ok"] = float(np.mean(res.failure == 0))
    ref = [reference_stride(name, model, *row(inp, i)) for i in range(N_ERR)]
    out["ref_self"] = _reference_self_error(name, model, inp, ref)
    out["batch_err"] = _error(ref, [None if res.failure[i] else (res.z[i], res.ydot[i])
                                    for i in range(N_ERR)])
    errs = {r: _error(ref, [baseline_stride(name, model, *row(inp, i), rtol=r)
                            for i in range(N_ERR)]) for r in MATCH_RTOLS}
    out["errs"] = errs
    out["match_rtol"] = next((r for r in MATCH_RTOLS if errs[r] <= out["batch_err"]),
                             MATCH_RTOLS[-1])
    out["matched"] = errs[out["match_rtol"]] <= out["batch_err"]
    for key, rtol in (("baseline", RTOL), ("match", out["match_rtol"])):
        out[key] = _loop(lambda i, rtol=rtol: baseline_stride(name, model, *row(inp, i),
                                                              rtol=rtol),
                         n_batch, seconds, 10, f"{name} baseline rtol {rtol:g}")
        out[key + "_err"] = errs[rtol]
    rough = _rough_terrain()
    if rough is not None:
        y = np.random.default_rng(1).uniform(0.0, 50.0, n_batch)
        t0 = time.process_time()
        batch_apex_map(model, inp["z"], inp["ydot"], inp["theta_td"], terrain=rough, y=y,
                       **ctrl)
        out["batch_rough"] = n_batch / (time.process_time() - t0)
    return out


def _rough_terrain():
    """Paper terrain 3 (the roughest multi-sine) if the terrains module provides it."""
    try:
        from mdslip_core.terrain import paper_terrain
    except ImportError:  # pragma: no cover
        return None
    return paper_terrain(3)


def reference_stride(name, model, apex, ctrl):
    """The accuracy reference (z, ydot), or None: MD-SLIP its closed form (the scalar map,
    exact to rounding), SLIP / TD-SLIP the baseline at the tight :data:`REF` settings."""
    if name == "MD-SLIP":
        r = model.apex_map_reference(apex, **ctrl)
        return (r.apex.z, r.apex.ydot) if r.ok else None
    return baseline_stride(name, model, apex, ctrl, tol=REF)


def _reference_self_error(name, model, inp, ref, m=5):
    """The reference's own error, estimated on ``m`` strides against the same integration
    with half the step cap (0 for the closed form)."""
    if name == "MD-SLIP":
        return 0.0
    finer = {**REF, "max_step": REF["max_step"] / 2}
    return _error(ref[:m], [baseline_stride(name, model, *row(inp, i), tol=finer)
                            for i in range(m)])


def _error(ref, got):
    """max |z, ydot difference| over the strides where both succeed."""
    err = 0.0
    for r, g in zip(ref, got, strict=True):
        if r is not None and g is not None:
            err = max(err, abs(r[0] - g[0]), abs(r[1] - g[1]))
    return err


# --- report ----------------------------------------------------------------------------
def machine() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    uname = subprocess.run(["uname", "-a"], capture_output=True, text=True).stdout.strip()
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {"uname": uname, "cpu": cpu, "cores": os.cpu_count(), "load": load,
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": __import__("scipy").__version__,
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


GOAL = {"SLIP": 200, "TD-SLIP": 200, "MD-SLIP": 2000}  #: batch / baseline at matched accuracy


def table(rows: list[dict], n_batch: int) -> str:
    lines = [f"| model | scalar apex_map_reference | batch N={n_batch:,} | batch err | "
             f"baseline rtol {RTOL:g} | its err | batch / it | matched baseline (rtol) | its err | "
             "**batch / matched** (goal) | baseline err at rtol " +
             ", ".join(f"{r:g}" for r in MATCH_RTOLS) + " | reference self-error |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["model"]
        if "batch" not in r:
            lines.append(f"| {m} | {r['scalar']:,.0f} | n/a | | | | | | | | | |")
            continue
        word = "" if r["matched"] else ", tightest; still less accurate"
        lines.append(
            f"| {m} | {r['scalar']:,.0f} | {r['batch']:,.0f} | {r['batch_err']:.1e} | "
            f"{r['baseline']:,.1f} | {r['baseline_err']:.1e} | "
            f"{r['batch'] / r['baseline']:,.0f}x | {r['match']:,.1f} ({r['match_rtol']:g}"
            f"{word}) | {r['match_err']:.1e} | **{r['batch'] / r['match']:,.0f}x** "
            f"(>= {GOAL[m]}x) | " + ", ".join(f"{r['errs'][t]:.1e}" for t in MATCH_RTOLS) +
            f" | {r['ref_self']:.1e} |")
    rough = [r for r in rows if "batch_rough" in r]
    if rough:
        lines += ["", f"| model | batch N={n_batch:,} on paper terrain 3 [strides/s] | "
                  "on flat ground |", "|---|---|---|"]
        lines += [f"| {r['model']} | {r['batch_rough']:,.0f} | {r['batch']:,.0f} |"
                  for r in rough]
    return "\n".join(lines) + (
        f"\n\nRates in strides/s (process CPU time).  Errors: max |apex z, ydot difference| "
        f"over {N_ERR} strides against the reference (MD-SLIP: its closed form; SLIP, "
        "TD-SLIP: DOP853 at rtol 2.5e-14, atol 1e-18, steps <= 2e-3, t_f secant to 1e-14, "
        "split at the kink t_f; "
        "its self-error: against half the step cap on 5 strides).  Matched baseline: the "
        "loosest rtol whose error is at most the batch's.")


def write_results(text: str) -> None:
    """Replace (or append) this script's section of RESULTS.md, keeping the others."""
    old = RESULTS.read_text() if RESULTS.exists() else "# Benchmark results\n"
    section = f"{HEADING}\n\n{text.strip()}\n"
    pattern = re.compile(rf"^{re.escape(HEADING)}\n.*?(?=^## |\Z)", re.S | re.M)
    new = pattern.sub(section + "\n", old) if pattern.search(old) else (
        old.rstrip() + "\n\n" + section)
    RESULTS.write_text(new)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=10_000, help="batch size (default 10000)")
    p.add_argument("--seconds", type=float, default=3.0,
                   help="minimum timing window per scalar/baseline measurement")
    p.add_argument("--repeats", type=int, default=3, help="batch repeats (best is kept)")
    p.add_argument("--models", nargs="*", default=None, help="subset of model names")
    p.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    a = p.parse_args(argv)
    if a.n < 1 or a.seconds <= 0 or a.repeats < 1:
        p.error("--n and --repeats must be >= 1 and --seconds > 0")
    mods = models()
    names = a.models or list(mods)
    unknown = set(names) - set(mods)
    if unknown:
        p.error(f"unknown model(s) {sorted(unknown)}; choose from {list(mods)}")
    info = machine()
    rows = [bench(nm, mods[nm], a.n, a.seconds, a.repeats) for nm in names]
    text = table(rows, a.n)
    print(text)
    print({k: info[k] for k in ("cpu", "cores", "load", "date")})
    if a.write:
        write_results(_section(text, info, a, rows))
    return 0


def _verdicts(rows) -> str:
    out = []
    for r in rows:
        if "batch" in r:
            ratio = r["batch"] / r["match"]
            word = "met" if ratio >= GOAL[r["model"]] else "missed"
            how = (f"matched at rtol {r['match_rtol']:g}" if r["matched"] else
                   f"at its tightest rtol {r['match_rtol']:g}, still less accurate")
            out.append(f"{r['model']} {ratio:,.0f}x vs the baseline {how} "
                       f"({r['batch'] / r['baseline']:,.0f}x vs rtol {RTOL:g}): goal "
                       f"{GOAL[r['model']]}x {word}")
    return "; ".join(out) + "."


ANALYSIS = """### Where the time goes

* **MD-SLIP** (closed form, `engine/mdslip.py`): per stride the compiled
  liftoff scan (samples ``t_j = j pi/(32 w)`` by recurrences, ~30-40 per stance) and a
  Newton root, exact to rounding (~1e-15).  The baseline integrates the closed loop with
  the stance law evaluated in Python at every right-hand side; at scipy's smallest rtol
  it is still ~100x less accurate than the closed form, so "matched" is its tightest rtol.
* **SLIP / TD-SLIP** (compiled DOP853, `engine/ode_stance.py`): the engine
  runs the scalar map's rtol 1e-12 with the three work integrals in the error norm
  (its error ~1e-12 against the reference); TD-SLIP repeats the stance once per secant
  iteration on t_f (~5-7 stances).  The baseline's TD-SLIP error is not monotone in rtol:
  its steps cross the torque ramp's kink at t_f (the engine and the reference end a step
  there).  The engine has no tolerance option: running it at the baseline's rtol 1e-10
  would need an rtol argument through ``hopper.stride_into`` and the stance kernels.
* **Rough terrain** adds the toe-gap scan between the terrain's ``zmax`` and ``zmin``
  and the body-clearance samples (compiled ``terrain.height`` evaluations).
"""


def _section(text, info, a, rows=()) -> str:
    load = ", ".join(f"{x:.2f}" for x in info["load"])
    return f"""Measured by `python -m benchmarks.bench_models --write` on {info['date']}.

* Machine: `{info['uname']}`
* CPU: {info['cpu']}, {info['cores']} cores; load average at the start {load} (the
  machine is shared: rates are per process CPU second, `time.process_time`, and the
  ratios are measured in the same run; cache contention still adds ~20% noise)
* Python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}
* Inputs: random apexes z in [1.01, 2], ydot in [0.032, 3.2], theta_td in [0.25, 0.55];
  TD-SLIP alpha in [0, 0.4]; MD-SLIP C0, C1 in [-0.05, 0.05]; k = 36, c = 0 (SLIP) or
  0.96; flat ground.  Scalar and baseline timed for >= {a.seconds:g} s each, batch the
  best of {a.repeats} runs at N = {a.n:,}.
* Baseline: plain per-stride `solve_ivp` (DOP853, atol = rtol/100, TD-SLIP secant on
  t_f to min(1e-12, rtol)) with a terminal liftoff event and closed-form flight, at rtol
  {RTOL:g} and at the loosest rtol of {", ".join(f"{r:g}" for r in MATCH_RTOLS)} whose
  error against the reference is at most the batch engine's (matched accuracy).  The
  engine has no tolerance option (the integrated stance runs the scalar map's rtol
  1e-12), so it is not measured at the baseline's rtol.

{text}

Verdict: {_verdicts(rows)}

{ANALYSIS}"""


if __name__ == "__main__":
    sys.exit(main())
