"""Compile the stride engine's kernels once, up front (``python -m mdslip_core.cli.warmup``).

numba compiles a kernel the first time it runs and keeps it in its disk cache
(``mdslip_core.engine``'s keyed ``__pycache__`` folder, or ``NUMBA_CACHE_DIR``).  On a fresh
clone that first run costs minutes; this runs a tiny copy of every compiled path (the
campaigns' open loop with and without contact, Table 7 with both planners, the terrain
family, the scalar maps, the friction analysis, the ROS plant's stance) so the cost lands
here, with a visible line, and not inside whichever test or node happens to run first.
Every workload is a few strides on a 2 x 2 IC grid: the results are thrown away.
"""
from __future__ import annotations

import contextlib
import io
import sys
import tempfile
import time

import numba.core.event as numba_event


class CompileCounter(numba_event.Listener):
    """Counts numba compilations (one per kernel and signature) while installed."""

    def __init__(self):
        self.count, self.kernels = 0, set()

    def on_start(self, event):
        pass

    def on_end(self, event):
        self.count += 1
        dispatcher = (event.data or {}).get("dispatcher")
        self.kernels.add(getattr(dispatcher, "__qualname__", None)
                         or getattr(getattr(dispatcher, "py_func", None), "__qualname__", "?"))


def _campaigns(folder: str):
    from mdslip_core.cli import main
    tiny = ["--grid", "2", "2", "--workers", "1"]
    runs = [["--table", "4", "--strides", "3", "--flat-strides", "3"],
            ["--table", "4", "--strides", "3", "--flat-strides", "3", "--mu", "0.8"],
            ["--table", "7", "--deadbeat-strides", "2"],
            ["--table", "7", "--deadbeat-strides", "2", "--mu", "0.8"],
            ["--table", "4", "--strides", "2", "--flat-strides", "2", "--terrain-family", "1"]]
    for i, run in enumerate(runs):
        with contextlib.redirect_stdout(io.StringIO()):
            if main(["campaign", *run, *tiny, "--out", f"{folder}/{i}"]) != 0:
                raise RuntimeError(f"warm-up campaign {run} failed")


def _maps():
    from mdslip_core import Apex
    from mdslip_core.analysis.contact import gait_friction
    from mdslip_core.models import paper_model
    from mdslip_core.plant import warm_up
    from mdslip_core.terrain import paper_terrain
    apex = Apex(z=1.3, ydot=1.5)
    for name, controls in (("SLIP", {}), ("TD-SLIP", {"alpha": 0.0}),
                           ("MD-SLIP", {"C0": 0.0, "C1": 0.0})):
        model = paper_model(name)
        for mu in (None, 0.8):
            model.apex_map(apex, theta_td=0.3, terrain=paper_terrain(3), mu=mu, **controls)
    mdslip = paper_model("MD-SLIP")
    gait_friction(mdslip, apex, mdslip.symmetric_theta_td(apex), C0=0.0, C1=0.0)
    warm_up()


def _stderr(line: str):
    print(line, file=sys.stderr, flush=True)


def compile_kernels(say=_stderr) -> int:
    """Run the tiny workloads; ``say`` one line before and one after.  Returns the number
    of kernel compilations it did (0 when every kernel came from the disk cache)."""
    say("mdslip: compiling the stride engine's kernels once (a few minutes on a cold "
        "cache, a few seconds on a warm one) ...")
    start, counter = time.perf_counter(), CompileCounter()
    with numba_event.install_listener("numba:compile", counter):
        with tempfile.TemporaryDirectory(prefix="mdslip-warmup-") as folder:
            _campaigns(folder)
        _maps()
    say(f"mdslip: kernels ready ({counter.count} compiled, "
        f"{time.perf_counter() - start:.0f} s)")
    return counter.count


if __name__ == "__main__":
    compile_kernels()
