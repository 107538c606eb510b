"""Wall time of the README main job (``stack`` on terrain 3, 20 strides), alternating
between source trees, for the issue 8 JIT goal ("./dev demo no slower than today").

    ./dev python benchmarks/bench_demo.py --rounds 7 . /tmp/pre

Each tree (a checkout or a ``git archive`` copy) runs in a fresh process of this venv
with ``PYTHONPATH`` set to it; a tree needs a warm numba cache if it has the engine (run
the job once first).  Prints per run: the whole command [s] and the hopping [s] (the
``stack`` "s wall" figure), then the means.  Results: ``benchmarks/RESULTS.md``.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

JOB = ["--terrain", "3", "--target-z", "1.5", "--target-ydot", "6.89", "--strides", "20"]


def run(tree: str) -> tuple[float, float]:
    out = tempfile.mkdtemp(prefix="bench_demo_")
    shutil.rmtree(out)
    code = "import sys; from mdslip_ros.stack import main; sys.exit(main(sys.argv[1:]))"
    env = {**os.environ, "PYTHONPATH": os.path.abspath(tree)}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code, *JOB, "--out", out], env=env,
                       capture_output=True, text=True, check=True)
    total = time.perf_counter() - t0
    shutil.rmtree(out, ignore_errors=True)
    return total, float(re.search(r"in ([0-9.]+) s wall", p.stdout).group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", help="source trees to compare")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    times = {t: [] for t in a.trees}
    for _ in range(a.rounds):
        for t in a.trees:
            times[t].append(run(t))
            print(f"{t}: total {times[t][-1][0]:.2f} s, hopping {times[t][-1][1]:.2f} s")
    for t, v in times.items():
        print(f"{t}: mean total {sum(x for x, _ in v) / len(v):.2f} s, mean hopping "
              f"{sum(y for _, y in v) / len(v):.2f} s over {len(v)} runs")


if __name__ == "__main__":
    main()
