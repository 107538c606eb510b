"""Issue 8 P2: what one TD-SLIP stance costs on the engine, and the floor under it.

Usage::

    ./dev python benchmarks/td_slip_floor.py            # 40 x 40 ICs of the paper's box

TD-SLIP is 80 % of the paper-size open loop (RESULTS.md, P2).  For the TD-SLIP
fixed-point gaits of an IC grid (``gait_controls``), each gait's flat-ground touchdown
(``models.mdslip.touchdown_state``) is integrated on one thread (``engine.ode.batch_stance``,
least thread CPU time of 5 runs) as:

* ``td-slip``: the TD-SLIP stance the campaigns run (Newton on t_f, work integrals);
* ``passive``: the same touchdowns with alpha = 0, one full-accuracy integration of the
  7 components: the cost of a TD-SLIP stance whose t_f were known for free;
* ``passive-4``: the same with the 4 states only (``work=False``).

Prints one JSON line: microseconds and integrator steps per stance, nanoseconds per step,
Newton rounds, and ``floor_ratio`` = passive / td-slip, the most any t_f method could
save while keeping the integrator and its tolerances.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import datetime, timezone

import numpy as np

from mdslip_core.campaigns.common import ic_grid
from mdslip_core.campaigns.gaits import gait_controls
from mdslip_core.engine.ode import batch_stance
from mdslip_core.models.mdslip import touchdown_state
from mdslip_core.state import Apex


def _touchdowns(n):
    z, yd = ic_grid(n, n)
    g = gait_controls("TD-SLIP", z, yd)
    ok = np.isfinite(g["theta_td"])
    tds = [touchdown_state(Apex(a, b), th) for a, b, th in
           zip(z[ok], yd[ok], g["theta_td"][ok], strict=True)]
    keep = [i for i, td in enumerate(tds) if td is not None]
    td = [tds[i] for i in keep]
    return (np.array([s.theta for s in td]), np.array([s.rdot for s in td]),
            np.array([s.thetadot for s in td]), g["alpha"][ok][keep])


def _best(fn, repeats=5):
    """Least thread CPU time of ``repeats`` calls (a shared machine preempts wall time)."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.thread_time()
        out = fn()
        best = min(best, time.thread_time() - t0)
    return best, out


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--grid", type=int, default=40, help="ICs per axis (default 40)")
    a = p.parse_args()
    th, rd, thd, alpha = _touchdowns(a.grid)
    runs = {"td-slip": dict(alpha=alpha), "passive": dict(alpha=0.0),
            "passive-4": dict(alpha=0.0, work=False)}
    batch_stance(th[:2], rd[:2], thd[:2], c=0.96, alpha=alpha[:2], threads=1)  # JIT warm
    rows = {}
    for name, kw in runs.items():
        sec, res = _best(lambda kw=kw: batch_stance(th, rd, thd, k=36.0, c=0.96, threads=1,
                                                    **kw))
        ok = res.failure == 0
        steps = float(np.mean(res.steps[ok]))
        rows[name] = {"us_per_stance": 1e6 * sec / th.size, "steps": steps,
                      "ns_per_step": 1e9 * sec / float(np.sum(res.steps)),
                      "rounds": float(np.mean(res.iterations[ok])), "ok": int(ok.sum())}
    out = {"date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
           "machine": platform.node(), "cpus": os.cpu_count(), "load": os.getloadavg(),
           "stances": int(th.size), **rows,
           "floor_ratio": rows["passive"]["us_per_stance"] / rows["td-slip"]["us_per_stance"]}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
