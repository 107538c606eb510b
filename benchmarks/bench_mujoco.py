"""Lockstep sim-time over wall-time with the MuJoCo driver (not a test; figures go to RESULTS.md).

    ./dev python -m benchmarks.bench_mujoco [--strides 10] [--repeat 3]

Modes: ``in_process`` (``Stack(plant="mujoco")`` on one EventsExecutor), ``cross_process``
(terrain, stance_controller, command_guard, apex_planner and mujoco_driver as five installed
executables on sim time, watched by a probe node) and ``robot_process`` (the same with the
guard in the driver's process: ``mujoco_robot``, four executables). Flat ground, MD-SLIP,
blind deadbeat planner, target apex 1.3 m at 4.70 m/s (1 m leg, 10 kg), 1 kHz control, MuJoCo
step 0.25 ms. The factor is (sim time between apexes) / (wall time between them) over
``--strides`` strides after the first (start-up not counted), as in bench_ros.py; the CPU
column is the factor against the CPU time of the stack's processes. Goal (issue 21): >= 2x
across processes.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from datetime import datetime, timezone

import rclpy  # noqa: E402

from benchmarks.bench_ros import _factor, cpu_seconds, machine  # noqa: E402  (sets up the ROS env)
from mdslip_ros import plants  # noqa: E402
from mdslip_ros.stack import Stack, _per_node  # noqa: E402
from test.ros.domains import private_domain  # noqa: E402
from test.ros.ros_procs import Probe, logs, processes, ros_context, spin_until, start_node  # noqa: E402

Z, XDOT = 1.3, 1.5 * math.sqrt(9.81)


def _job(strides: int) -> dict:
    job = _per_node({"terrain": 1, "target_z": Z, "target_ydot": XDOT, "strides": strides,
                     "model": "MDSLIP", "planner": "blind", "rate": 1000.0, "wait": 120.0})
    return plants.plant_params(job, "mujoco", defaults=True)


def in_process(strides: int) -> dict:
    with ros_context() as (ctx, _):
        stack = Stack(_job(strides + 1), context=ctx, plant="mujoco")
        try:
            drv, marks = stack.simulator, []
            publish_apex = drv._publish_apex

            def marked():
                marks.append((time.monotonic(), drv.sim_time_s(), cpu_seconds()))
                publish_apex()
            drv._publish_apex = marked
            stack.run(600.0)
        finally:
            stack.close()
    return _factor(marks[1:strides + 2], drv.falls)


def cross_process(strides: int, robot: bool = False) -> dict:
    """The probe may miss the first apexes (discovery): the driver hops strides + 4 and the
    factor is taken over the strides + 1 apexes received after the first one received.
    ``robot``: the guard and the driver in one process (``mujoco_robot``), four in all."""
    job = _job(strides + 4)
    names = ("terrain", "stance_controller", "command_guard", "apex_planner", "mujoco_driver")
    if robot:
        job["mujoco_robot"] = {**job.get("command_guard", {}), **job.get("mujoco_driver", {})}
        names = ("terrain", "stance_controller", "apex_planner", "mujoco_robot")
    with tempfile.TemporaryDirectory() as tmp, ros_context() as (ctx, executor), \
            processes() as procs:
        node = rclpy.create_node("bench_probe", context=ctx)
        executor.add_node(node)
        probe, marks = Probe(node), []
        nodes = {n: start_node(procs, n, tmp, {**job.get(n, {}), "use_sim_time": True})
                 for n in names}  # one time base, as launched
        pids = [p.popen.pid for p in procs]
        per_node = []  # CPU [s] of each node at the factor's first and last apex
        while len(marks) <= strides + 1 and spin_until(
                executor, lambda: len(probe.apexes) > len(marks), 60.0):
            marks.append((time.monotonic(), probe.apexes[len(marks)][0] / 1e9, cpu_seconds(pids)))
            if len(marks) in (2, strides + 2):
                per_node.append({n: cpu_seconds([p.popen.pid]) for n, p in nodes.items()})
        node.destroy_node()
        falls = len(probe.reports("mujoco_driver/fall"))
        if len(marks) <= strides + 1:
            raise RuntimeError(f"only {len(marks)} apex events\n{logs(nodes)}")
    out = _factor(marks[1:], falls)
    out["per_node"] = {n: per_node[1][n] - per_node[0][n] for n in nodes}  # CPU [s] per node
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--strides", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    print(f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC; {machine()}; load average "
          f"{os.getloadavg()[0]:.2f} at the start")
    print("| mode | strides | sim time [s] | wall time [s] | sim/wall | CPU time [s] | sim/CPU "
          "| falls |\n|---|---|---|---|---|---|---|---|")
    results = {"in_process": [], "cross_process": [], "robot_process": []}
    modes = (("in_process", in_process), ("cross_process", cross_process),
             ("robot_process", lambda n: cross_process(n, robot=True)))
    for _ in range(a.repeat):
        for mode, fn in modes:
            with private_domain():
                r = fn(a.strides)
            results[mode].append(r)
            print(f"| {mode} | {r['strides']} | {r['sim_s']:.3f} | {r['wall_s']:.2f} | "
                  f"{r['factor']:.2f}x | {r['cpu_s']:.2f} | {r['cpu_factor']:.2f}x | "
                  f"{r['falls']} |", flush=True)
    print("\n| mode | runs | sim/wall median | sim/wall best | sim/CPU median |\n"
          "|---|---|---|---|---|")
    for mode, rs in results.items():
        f = sorted(r["factor"] for r in rs)
        c = sorted(r["cpu_factor"] for r in rs)
        print(f"| {mode} | {len(rs)} | {f[len(f) // 2]:.2f}x | {f[-1]:.2f}x | "
              f"{c[len(c) // 2]:.2f}x |")
    for mode in ("cross_process", "robot_process"):
        per = results[mode][-1]["per_node"]
        print(f"{mode} CPU per process over the last run's strides [s]: " + ", ".join(
            f"{n} {c:.2f}" for n, c in per.items()))
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
