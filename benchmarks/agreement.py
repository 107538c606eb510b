"""Compare the compiled stride with the Python reference ``model.apex_map_reference``.

``python benchmarks/agreement.py [n_per_terrain] [seed] [terrains] [model]``
draws inputs in the paper's box (z in [1.01, 2], ydot in [0.032, 3.2], k in [15, 100],
c in [0, 2], theta_td = MD-SLIP's symmetric angle +- 0.2, C0, C1 in +-0.3, TD-SLIP
alpha in [-0.3, 0.8], apex y in [0, 8)) and prints, per terrain, the failure-code
histogram, the number of code mismatches and the largest relative differences of the
next apex and the stance time.  ``model``: MD-SLIP (default), SLIP or TD-SLIP (the
conservative SLIP uses c = 0 for half the draws).

Known limitation shared by the scalar map and the engine (so not a disagreement):
the liftoff search reports NO_FLIGHT only if the leg force is non-positive at the
first sample ``t = h = pi / (32 sqrt k)``.  When dF/dt(0) < 0 (the leg goes tensile
right after touchdown; happens when C0 > r'_td, i.e. slow compression) and F is
positive again by ``t = h``, both carry on with a stance that a unilateral toe
contact cannot have (physically: immediate liftoff, NO_FLIGHT).  Example, flat
ground, both say success: z=1.1780958466722276, ydot=2.6060227508919516,
theta_td=-0.008604876592012978, k=17.429433463104303, c=1.637220064357,
C0=0.0017983280011532043, C1=0.0316832176343706 (dF/dt(0) = -1.77, F < 0 until
t = 0.0022, first sample at t = 0.0235).  A fix belongs in both: test dF/dt(0) <= 0.

Units: dimensionless (paper Table 1).  What it checks is the engine's bit-identity
contract: failure codes identical, touchdown times the scalar map's bits, stance values
(hence next apexes) equal to rounding.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from mdslip_core.engine.api import batch_mdslip
from mdslip_core.engine.terrain import encode
from mdslip_core.models.bridge import model_stride

FIELDS = ("z", "ydot", "y", "t_stance")


def draw(n, seed=0, sym_scan=400):
    """Random inputs (dict of arrays); theta_td is the symmetric angle + U(-0.2, 0.2).

    Where the symmetric angle does not exist (nan) the centre is U(0.1, 0.7) instead;
    ``has_sym`` marks which.
    """
    from mdslip_core import MDSLIP, Apex

    rng = np.random.default_rng(seed)
    z = rng.uniform(1.01, 2.0, n)
    ydot = rng.uniform(0.032, 3.2, n)
    k = rng.uniform(15.0, 100.0, n)
    c = rng.uniform(0.0, 2.0, n)
    sym = np.array([MDSLIP(k[i], c[i]).symmetric_theta_td(Apex(z[i], ydot[i]), sym_scan)
                    for i in range(n)])
    has = np.isfinite(sym)
    centre = np.where(has, sym, rng.uniform(0.1, 0.7, n))
    theta = np.clip(centre + rng.uniform(-0.2, 0.2, n), -math.pi / 2, math.pi / 2)
    return {"z": z, "ydot": ydot, "k": k, "c": c, "theta_td": theta, "has_sym": has,
            "C0": rng.uniform(-0.3, 0.3, n), "C1": rng.uniform(-0.3, 0.3, n),
            "y": rng.uniform(0.0, 8.0, n), "alpha": rng.uniform(-0.3, 0.8, n)}


def _model(name, k, c):
    from mdslip_core.models import make_model

    return make_model(name, k, c)


def scalar_map(inp, terrain, model="MD-SLIP"):
    """The Python reference map's (z, ydot, y, t_stance) rows and failure codes."""
    from mdslip_core import Apex

    n = inp["z"].size
    vals = np.full((4, n), np.nan)
    fail = np.empty(n, np.int64)
    for i in range(n):
        m = _model(model, inp["k"][i], inp["c"][i])
        r = m.apex_map_reference(Apex(inp["z"][i], inp["ydot"][i], inp["y"][i]),
                                 theta_td=inp["theta_td"][i], terrain=terrain,
                                 **{key: inp[key][i] for key in m.controls})
        fail[i] = int(r.failure)
        vals[3, i] = r.t_stance
        if r.apex is not None:
            vals[:3, i] = r.apex.z, r.apex.ydot, r.apex.y
    return vals, fail


def engine_map(inp, terrain, model="MD-SLIP"):
    """The engine's (z, ydot, y, t_stance) rows and failure codes (one kernel call per
    hopper, as a batch would: every hopper gets its own k and c)."""
    if model == "MD-SLIP":
        b = batch_mdslip(inp["z"], inp["ydot"], inp["theta_td"], inp["k"], inp["c"],
                         inp["C0"], inp["C1"], inp["y"], terrain=encode(terrain))
        return np.array([b.z, b.ydot, b.y, b.t_stance]), b.failure

    code = encode(terrain)
    n = inp["z"].size
    vals = np.full((4, n), np.nan)
    fail = np.empty(n, np.int64)
    for i in range(n):
        m = _model(model, inp["k"][i], inp["c"][i])
        row, fail[i] = model_stride(m, inp["z"][i], inp["ydot"][i], inp["theta_td"][i], code,
                                    inp["y"][i], **{key: inp[key][i] for key in m.controls})
        vals[:, i] = row[0], row[1], row[2], row[3]
    return vals, fail


def compare(inp, terrain, model="MD-SLIP"):
    """Per-terrain comparison: dict with mismatching indices and max relative errors."""
    ref, f_ref = scalar_map(inp, terrain, model)
    got, got_fail = engine_map(inp, terrain, model)
    same = f_ref == got_fail
    rel = {}
    for j, name in enumerate(FIELDS):
        both = same & np.isfinite(ref[j]) & np.isfinite(got[j])
        nan_mismatch = int(np.sum(same & (np.isfinite(ref[j]) != np.isfinite(got[j]))))
        ad = np.abs(got[j, both] - ref[j, both])
        d = ad / np.maximum(np.abs(ref[j, both]), 1e-300)
        w = int(np.argmax(d)) if d.size else 0
        rel[name] = (float(d.max()) if d.size else 0.0, nan_mismatch,
                     float(ad.max()) if d.size else 0.0,
                     float(ref[j, both][w]) if d.size else math.nan,
                     int(np.flatnonzero(both)[w]) if d.size else -1)
    codes, counts = np.unique(f_ref, return_counts=True)
    return {"n": int(f_ref.size), "mismatch": np.flatnonzero(~same), "ref_fail": f_ref,
            "got_fail": got_fail, "rel": rel,
            "hist": dict(zip(codes.tolist(), counts.tolist(), strict=True))}


def main(argv=None):
    from mdslip_core import paper_terrain

    argv = sys.argv[1:] if argv is None else argv
    n = int(argv[0]) if argv else 1000
    seed = int(argv[1]) if len(argv) > 1 else 0
    numbers = [int(v) for v in argv[2].split(",")] if len(argv) > 2 else range(1, 8)
    model = argv[3] if len(argv) > 3 else "MD-SLIP"
    t0 = time.time()
    inp = draw(n, seed)
    if model == "SLIP":
        inp["c"][::2] = 0.0  # the paper's conservative SLIP, and the dissipative one
    print(f"model {model}")
    print(f"{n} inputs per terrain (seed {seed}); symmetric angle exists for "
          f"{int(inp['has_sym'].sum())}; drawn in {time.time() - t0:.1f} s", flush=True)
    worst = 0.0
    total_mis = 0
    for num in numbers:
        rng = np.random.default_rng(seed * 100 + num)  # fresh y per terrain
        inp["y"] = rng.uniform(0.0, 8.0, n)
        res = compare(inp, paper_terrain(num), model)
        w = max(v[0] for v in res["rel"].values())
        worst = max(worst, w)
        total_mis += res["mismatch"].size
        print(f"terrain {num}: codes {res['hist']}  code mismatches {res['mismatch'].size}  "
              "max rel " + "  ".join(f"{k}={v[0]:.2e}" + (f"(nan-mismatch {v[1]})" if v[1]
                                                          else "")
                                     for k, v in res["rel"].items()), flush=True)
        print("    max abs " + "  ".join(f"{k}={v[2]:.1e}" for k, v in res["rel"].items())
              + "; value at the worst relative: " + "  ".join(
                  f"{k}={v[3]:.3g} (#{v[4]}, code {res['ref_fail'][v[4]]})"
                  for k, v in res["rel"].items()))
        for i in res["mismatch"][:10]:
            print(f"   #{i}: scalar {res['ref_fail'][i]} engine {res['got_fail'][i]}  "
                  + ", ".join(f"{k}={inp[k][i]!r}" for k in ("z", "ydot", "y", "theta_td",
                                                            "k", "c", "C0", "C1")))
    print(f"all terrains: worst rel {worst:.3e}, code mismatches {total_mis}, "
          f"{time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
