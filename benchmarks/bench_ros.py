"""Sim-time over wall-time of the ROS stack in lockstep (not a test; figures go to RESULTS.md).

    ./dev python -m benchmarks.bench_ros [--strides 10] [--rate 1000] [--modes ...]

Modes: ``in_process`` (mdslip_ros.stack.Stack on one EventsExecutor), ``in_process_bag``
(the same plus the recorder), ``cross_process`` (the four installed executables as
subprocesses, watched by a probe node) and ``cross_process_bag`` (plus the recorder
executable). The factor is measured in steady hopping over ``--strides`` strides after the
first one (start-up is not counted): (sim time between the apexes) / (wall time between
them). Goals: >= 10x in one process,
>= 2x across processes. DDS stays on loopback in a private domain (test/ros/conftest.py).

The CPU column is sim time over the CPU time the stack's processes used in the same
interval (this process in one-process modes; the four, or five, node processes across
processes): what the factor would be with a core to itself, independent of the load that
other jobs put on a shared machine.  The topics and the lockstep protocol are the
production ones (no in-process shortcut): every sample is a DDS publish and take.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import rclpy  # noqa: E402

import test.ros.ros_env  # noqa: E402,F401  (ROS env: loopback discovery, private domain, log dir)
from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros.stack import Stack, job_params, parse_args  # noqa: E402
from test.ros.domains import private_domain  # noqa: E402
from test.ros.ros_procs import (  # noqa: E402
    Probe,
    Proc,
    executable,
    logs,
    processes,
    ros_context,
    spin_until,
    start_graph,
)

NS = 1e9


def cpu_seconds(pids=None) -> float:
    """CPU time [s] (user + system) of this process, or of the processes ``pids``."""
    if pids is None:
        return time.process_time()
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / tick  # utime, stime
    return total


def _job(strides: int, rate: float):
    return job_params(parse_args(["--strides", str(strides), "--rate", str(rate)]))


def in_process(strides: int, rate: float, bag: str | None = None) -> dict:
    """Stack in this process, spun as the main job spins it (``Stack.run``); each apex
    event is marked as the simulator publishes it (a wrapper around its apex method)."""
    with ros_context() as (ctx, _):
        stack = Stack(_job(strides + 1, rate), context=ctx, bag=bag)
        try:
            sim, marks = stack.simulator, []
            publish_apex = sim._publish_apex

            def marked():
                marks.append((time.monotonic(), cv.si(sim.plant.t, "time", sim.p),
                              cpu_seconds()))
                publish_apex()
            sim._publish_apex = marked
            stack.run(600.0)
        finally:
            stack.close()
    return _factor(marks[1:strides + 2], sim.falls)  # from the end of the first stride


def _transition(executor, node, target: str, transition_id: int) -> None:
    """Drive lifecycle node ``target`` through ``transition_id`` (its change_state service)."""
    from lifecycle_msgs.srv import ChangeState
    cli = node.create_client(ChangeState, f"/{target}/change_state")
    if not spin_until(executor, cli.service_is_ready, 120.0):
        raise RuntimeError(f"/{target}/change_state never appeared")
    req = ChangeState.Request()
    req.transition.id = transition_id
    future = cli.call_async(req)
    if not spin_until(executor, future.done, 120.0) or not future.result().success:
        raise RuntimeError(f"{target}: transition {transition_id} failed")
    node.destroy_client(cli)


def cross_process(strides: int, rate: float, bag: str | None = None) -> dict:
    """The installed executables as subprocesses; apex stamps (sim time) seen by a probe.
    The simulator starts unconfigured (``autostart:=false``) and is activated once the
    probe (and the recorder) listen to it, so no apex is missed."""
    from lifecycle_msgs.msg import Transition

    from mdslip_ros import topics
    job = _job(strides + 2, rate)  # apexes 0 .. strides + 1 are published
    job["simulator"]["autostart"] = "false"
    with tempfile.TemporaryDirectory() as tmp, ros_context() as (ctx, executor), \
            processes() as procs:
        node = rclpy.create_node("bench_probe", context=ctx)
        executor.add_node(node)
        probe, marks = Probe(node), []
        if bag:
            procs.append(Proc([executable("recorder"), "--ros-args", "-p", f"output:={bag}"],
                              Path(tmp) / "recorder.log"))
        nodes = start_graph(procs, tmp, job)
        pids = [p.popen.pid for p in procs]
        _transition(executor, node, "simulator", Transition.TRANSITION_CONFIGURE)
        listeners = 2 + bool(bag)  # the planner, the probe (and the recorder)
        if not spin_until(executor, lambda: node.count_subscribers("/" + topics.APEX)
                          >= listeners and node.count_publishers("/" + topics.APEX) >= 1, 120.0):
            raise RuntimeError(f"the apex topic never matched\n{logs(nodes)}")
        if bag and not spin_until(executor, lambda: node.count_subscribers(
                "/" + topics.LEG_STATE) >= 2, 120.0):
            raise RuntimeError(f"the recorder never subscribed\n{logs(nodes)}")
        _transition(executor, node, "simulator", Transition.TRANSITION_ACTIVATE)
        while len(marks) <= strides + 1 and spin_until(
                executor, lambda: len(probe.apexes) > len(marks), 120.0):
            marks.append((time.monotonic(), probe.apexes[len(marks)][0] / NS, cpu_seconds(pids)))
        node.destroy_node()
        falls = len(probe.reports("simulator/fall"))
        if len(marks) <= strides + 1:
            raise RuntimeError(f"only {len(marks)} apex events in 120 s\n{logs(nodes)}")
    return _factor(marks[1:], falls)  # from the end of the first stride


def _factor(marks, falls) -> dict:
    (w0, s0, c0), (w1, s1, c1) = marks[0], marks[-1]
    return {"strides": len(marks) - 1, "sim_s": s1 - s0, "wall_s": w1 - w0,
            "factor": (s1 - s0) / (w1 - w0), "cpu_s": c1 - c0,
            "cpu_factor": (s1 - s0) / max(c1 - c0, 1e-9), "falls": falls}


def machine() -> str:
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo")
                if ln.startswith("model name")), platform.processor())
    rmw = os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp (default)")
    return (f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, rclpy (PyPI Jazzy wheels), {rmw}")


MODES = {"in_process": lambda n, r, bag: in_process(n, r),
         "in_process_bag": lambda n, r, bag: in_process(n, r, bag),
         "cross_process": lambda n, r, bag: cross_process(n, r),
         "cross_process_bag": lambda n, r, bag: cross_process(n, r, bag)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--strides", type=int, default=10, help="strides measured per mode")
    ap.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    ap.add_argument("--modes", nargs="+", choices=sorted(MODES), default=list(MODES))
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs per mode, interleaved (rows per run, then median and best)")
    a = ap.parse_args(argv)
    if a.strides < 2:
        ap.error("--strides must be >= 2")
    print(f"machine: {machine()}\ndate: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print("load average before (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    print(f"lockstep, control {a.rate:g} Hz, README main job (paper terrain 3, deadbeat)\n")
    print("| mode | strides | sim time [s] | wall time [s] | sim/wall | CPU time [s] | sim/CPU "
          "| falls |")
    print("|---|---|---|---|---|---|---|---|")
    results = {m: [] for m in a.modes}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(a.repeat):
            for mode in a.modes:
                with private_domain():  # a fresh graph per mode: no endpoint of the last left
                    r = MODES[mode](a.strides, a.rate, os.path.join(tmp, f"{mode}_{rep}_bag"))
                results[mode].append(r)
                print(f"| {mode} | {r['strides']} | {r['sim_s']:.3f} | {r['wall_s']:.2f} | "
                      f"{r['factor']:.3f}x | {r['cpu_s']:.2f} | {r['cpu_factor']:.2f}x | "
                      f"{r['falls']} |", flush=True)
    if a.repeat > 1:
        print("\n| mode | runs | sim/wall median | sim/wall best | sim/CPU median | sim/CPU best |")
        print("|---|---|---|---|---|---|")
        for mode, rs in results.items():
            f = sorted(r["factor"] for r in rs)
            c = sorted(r["cpu_factor"] for r in rs)
            print(f"| {mode} | {len(rs)} | {f[len(f) // 2]:.2f}x | {f[-1]:.2f}x | "
                  f"{c[len(c) // 2]:.2f}x | {c[-1]:.2f}x |")
    print("load average after: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
