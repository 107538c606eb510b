"""Measure the stacks on the MuJoCo robot against the analytic simulator; writes docs/robot.md.

    ./dev python benchmarks/mujoco_robot.py [--strides 12] [--quick]

Every run is the ROS stack in one process (``mdslip_ros.stack.Stack``, lockstep, 1 kHz):
terrain, apex_planner (blind or terrain-aware deadbeat), stance_controller and the plant,
``simulator`` (analytic) or ``mujoco_driver`` (urdf/hopper.urdf in MuJoCo behind the
ros2_control streams).  Target apex (1.3, 1.5) dimensionless = 1.3 m at 4.70 m/s (1 m leg,
10 kg), started at the target.  Reported per run: falls per 100 strides and P_a (eqs
44-46, over the apexes after the first).  Sweeps (MD-SLIP, blind, flat ground): leg mass,
friction, servo bandwidth, touchdown debounce.  The run sizes are REDUCED (``--strides``,
default 12, against the paper's 100-stride campaigns): the numbers show the order of the
effects, not campaign statistics.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import rclpy

from mdslip_core.analysis.deadbeat import tracking_errors
from mdslip_ros import plants
from mdslip_ros.stack import Stack, _per_node

REPO = Path(__file__).resolve().parents[1]
Z, XDOT = 1.3, 1.5 * math.sqrt(9.81)


def run(plant: str, model: str = "MDSLIP", terrain: int = 1, planner: str = "blind",
        strides: int = 12, **driver) -> dict:
    """One stack run; {falls_per_100, P_a, P_z, P_ydot, strides, wall_s}."""
    job = _per_node({"terrain": terrain, "target_z": Z, "target_ydot": XDOT,
                     "strides": strides, "model": model, "planner": planner, "rate": 1000.0,
                     "wait": 60.0})
    params = plants.plant_params(job, plant, defaults=True)
    params.setdefault(plants.PLANT_NODE[plant], {}).update(driver)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    stack = None
    try:
        stack = Stack(params, model=None, context=ctx, plant=plant)
        t0 = time.monotonic()
        apexes = stack.run(1200.0)
        wall = time.monotonic() - t0
        falls = stack.simulator.falls
        target = stack.nodes["apex_planner"].target
    finally:
        if stack is not None:
            stack.close()
        rclpy.try_shutdown(context=ctx)
    err = tracking_errors(apexes[1:], target)
    return {"falls_per_100": 100.0 * falls / strides, "strides": strides, "wall_s": wall,
            **{k: err[k] for k in ("P_z", "P_ydot", "P_a")}}


def campaign(strides: int, quick: bool) -> dict:
    out = {"models": [], "leg_mass": [], "friction": [], "bandwidth": [], "debounce": []}
    terrains = (1, 3) if quick else (1, 3, 6)
    for model in ("MDSLIP", "TDSLIP", "SLIP"):
        for terrain in terrains:
            for planner in ("blind", "terrain"):
                if terrain == 1 and planner == "terrain":
                    continue  # flat ground: the terrain-aware plan is the blind one
                for plant in ("analytic", "mujoco"):
                    r = run(plant, model, terrain, planner, strides)
                    out["models"].append({"model": model, "terrain": terrain,
                                          "planner": planner, "plant": plant, **r})
                    print(out["models"][-1], flush=True)
    sweeps = (("leg_mass", "leg_mass_fraction", (0.005, 0.02, 0.05, 0.1, 0.2)),
              ("friction", "friction", (0.5, 0.8, 1.2)),
              ("bandwidth", "servo_bandwidth", (10.0, 20.0, 40.0, 160.0)))
    for key, param, values in sweeps:
        for v in values:
            out[key].append({param: v, **run("mujoco", strides=strides, **{param: v})})
            print(key, out[key][-1], flush=True)
    for d in (0.0, 0.002, 0.005, 0.01):
        for stamp in ("detection", "contact"):
            if d == 0.0 and stamp == "contact":
                continue  # the same run: with no debounce both stamps are the contact's
            r = run("mujoco", strides=strides, debounce=d, event_stamp=stamp,
                    lockstep_timeout=0.05)
            out["debounce"].append({"debounce": d, "event_stamp": stamp, **r})
            print("debounce", out["debounce"][-1], flush=True)
    return out


def plot(data: dict, path: str):
    """The four sweeps (P_a and falls per 100 strides) in one figure."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = (("leg_mass", "leg_mass_fraction", "leg mass / body mass", 100.0, "%"),
              ("friction", "friction", "toe friction mu", 1.0, ""),
              ("bandwidth", "servo_bandwidth", "leg servo bandwidth", 1.0, "Hz"),
              ("debounce", "debounce", "touchdown debounce", 1000.0, "ms"))
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4))
    for ax, (key, param, label, scale, unit) in zip(axes, panels, strict=True):
        rows = data[key]
        for stamp, style in ((None, "o-"), ("detection", "o-"), ("contact", "s--")):
            sel = [r for r in rows if r.get("event_stamp") == stamp]
            if sel:
                ax.plot([r[param] * scale for r in sel], [r["P_a"] for r in sel], style,
                        label=f"P_a{'' if stamp is None else ', ' + stamp + ' stamp'}")
                ax.plot([r[param] * scale for r in sel], [r["falls_per_100"] for r in sel],
                        style, color="C3", alpha=0.6 if stamp != "contact" else 0.9,
                        label="falls / 100 strides" if stamp != "contact" else None)
        ax.set_xlabel(f"{label} [{unit}]" if unit else label)
        ax.set_ylabel("%  |  falls per 100 strides")
        ax.legend(fontsize=7)
    fig.suptitle(f"MD-SLIP stack on the MuJoCo robot, flat ground, target (1.3, 1.5); "
                 f"REDUCED: {data['meta']['strides']} strides a run", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--strides", type=int, default=12)
    ap.add_argument("--quick", action="store_true", help="terrains 1 and 3 only")
    ap.add_argument("--out", default=str(REPO / "docs" / "figures" / "robot.json"))
    ap.add_argument("--plot-only", action="store_true", help="redraw the figure from --out")
    a = ap.parse_args(argv)
    figure = str(REPO / "docs" / "figures" / "robot_sweeps.png")
    if a.plot_only:
        plot(json.loads(Path(a.out).read_text()), figure)
        return 0
    meta = {"date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                       f"Python {platform.python_version()}",
            "load_start": os.getloadavg()[0], "strides": a.strides, "quick": a.quick}
    results = campaign(a.strides, a.quick)
    meta["load_end"] = os.getloadavg()[0]
    Path(a.out).write_text(json.dumps({"meta": meta, **results}, indent=1))
    plot({"meta": meta, **results}, figure)
    print(f"wrote {a.out} and {figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
