"""Samples per wall second of the real-time simulator (not a test; figures go to RESULTS.md).

    ./dev python -m benchmarks.bench_realtime [--seconds 10] [--rate 1000]

The whole stack in one process (``mdslip_ros.stack.Stack``) with ``real_time_factor`` 1.0 on
flat ground: after the first apex, the simulator's ticks over ``--seconds`` of wall time
(goal: ``--rate`` samples/s), and the CPU time per tick of this process.  With
``--profile`` the interval runs under cProfile and the top functions are printed.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import test.ros.ros_env  # noqa: E402,F401  (ROS env: loopback discovery, private domain, log dir)
from mdslip_core.units import RobotParams  # noqa: E402
from mdslip_ros.stack import Stack  # noqa: E402
from test.ros.domains import private_domain  # noqa: E402
from test.ros.ros_procs import ros_context  # noqa: E402


def params(rate: float) -> dict:
    return {"terrain": {"terrain": "flat"},
            "apex_planner": {"target_z": 1.2, "target_xdot": 3.13},
            "simulator": {"control_rate": rate, "real_time_factor": 1.0,
                          "initial_apex_z": 1.2, "initial_apex_xdot": 3.13,
                          "terrain_timeout": 60.0}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args()
    p = RobotParams()
    robot = {"mass": p.mass, "rest_length": p.rest_length, "stiffness": p.stiffness,
             "damping": p.damping, "gravity": p.gravity}
    print(f"{platform.node()} {platform.machine()} {os.cpu_count()} cpus, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load "
          f"{os.getloadavg()[0]:.1f}")
    with private_domain(), ros_context() as (ctx, _):
        st = Stack(params(a.rate), robot=robot, context=ctx)
        try:
            sim = st.simulator
            st.spin_until(lambda: len(sim.apexes) >= 2, 120.0)
            tick0, wall0, cpu0 = sim.tick, time.monotonic(), time.process_time()
            prof = None
            if a.profile:
                import cProfile
                prof = cProfile.Profile()
                prof.enable()
            st.spin_until(lambda: time.monotonic() - wall0 >= a.seconds, a.seconds + 5.0)
            if prof:
                prof.disable()
            ticks, wall = sim.tick - tick0, time.monotonic() - wall0
            cpu = time.process_time() - cpu0
            print(f"rate {a.rate:g} Hz: {ticks} ticks in {wall:.2f} s = {ticks / wall:.0f} "
                  f"samples/s; CPU {cpu / max(ticks, 1) * 1e6:.0f} us per tick; falls "
                  f"{sim.falls}; load {os.getloadavg()[0]:.1f}")
            if prof:
                import pstats
                pstats.Stats(prof).sort_stats("tottime").print_stats(18)
        finally:
            st.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
