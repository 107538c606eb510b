"""``stack``: every node in one process on ``rclpy.experimental.EventsExecutor``.

The README's main job: hop over a paper terrain toward a target apex (lockstep
sim time), record a bag when the recorder is available, print the apex tracking
errors P_z, P_ydot, P_a (eqs 44-46) and plot the apex sequence (PNG).

:class:`Stack` is also the in-process harness of the integration tests.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.task import Future

from mdslip_core.analysis.deadbeat import tracking_errors
from mdslip_core.state import Apex

from . import conversions as cv
from .apex_planner_node import ApexPlanner
from .simulator_node import Simulator
from .stance_controller_node import StanceController
from .terrain_node import TerrainNode

NODES = {"terrain": TerrainNode, "apex_planner": ApexPlanner,
         "stance_controller": StanceController, "simulator": Simulator}
MODEL_NODES = ("apex_planner", "stance_controller")


def _overrides(values: dict) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


class Stack:
    """All nodes in one context.  ``params`` maps node name -> parameter dict; ``robot``
    (SI RobotParams fields) and ``model`` go to every node that declares them."""

    def __init__(self, params: dict | None = None, robot: dict | None = None,
                 model: str = "MDSLIP", context=None, bag: str | None = None):
        self.context = context
        self.nodes = {}
        params = params or {}
        try:
            for name, cls in NODES.items():
                values = {**(robot or {}), **params.get(name, {})}
                if name in MODEL_NODES:
                    values.setdefault("model", model)
                self.nodes[name] = cls(name, context=context,
                                       parameter_overrides=_overrides(values))
            self.recorder = self._recorder(bag, robot)
        except Exception:
            self.close()
            raise
        self.executor = EventsExecutor(context=context)
        for node in self.nodes.values():
            self.executor.add_node(node)

    def _recorder(self, bag, robot):
        if bag is None:
            return None
        try:
            from .recorder_node import RecorderNode
        except ImportError:  # the recorder is optional
            return None
        node = RecorderNode("recorder", context=self.context,
                            parameter_overrides=_overrides({"output": bag}))
        self.nodes["recorder"] = node
        return node

    @property
    def simulator(self) -> Simulator:
        return self.nodes["simulator"]

    def spin_until(self, done, timeout: float) -> bool:
        """Spin until ``done()`` or ``timeout`` wall seconds; returns done()."""
        future = Future()

        def check():
            if done() and not future.done():
                future.set_result(True)
        node = self.nodes["simulator"]
        timer = node.create_timer(0.02, check)
        try:
            self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        finally:
            node.destroy_timer(timer)
        return bool(done())

    def run(self, timeout: float = 600.0) -> list[Apex]:
        """Spin until the simulator's ``max_strides`` are done; the apexes (dimensionless)."""
        self.spin_until(lambda: self.simulator.done, timeout)
        return list(self.simulator.apexes)

    def close(self):
        if getattr(self, "recorder", None) is not None:
            self.recorder.drain(self.executor)
            self.recorder.close()
        if hasattr(self, "executor"):
            self.executor.shutdown()
        for node in self.nodes.values():
            node.destroy_node()
        self.nodes = {}


# -- the main job -------------------------------------------------------------------------------
def parse_args(argv=None):
    ap = argparse.ArgumentParser(prog="stack", description=__doc__.split("\n\n")[0])
    ap.add_argument("--terrain", type=int, default=3, help="paper terrain 1-7 (default 3)")
    ap.add_argument("--target-z", type=float, default=1.5, help="target apex height [m]")
    ap.add_argument("--target-ydot", type=float, default=3.2 * math.sqrt(9.81),
                    help="target apex forward speed [m/s] (default: 3.2 sqrt(g r0))")
    ap.add_argument("--strides", type=int, default=20, help="number of strides")
    ap.add_argument("--model", choices=("MDSLIP", "TDSLIP", "SLIP"), default="MDSLIP")
    ap.add_argument("--planner", choices=("blind", "terrain", "fixed"), default="blind")
    ap.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    ap.add_argument("--out", default="stack_out", help="output directory (bag, PNG, CSV)")
    ap.add_argument("--no-bag", action="store_true", help="do not record a bag")
    ap.add_argument("--timeout", type=float, default=600.0, help="wall-time limit [s]")
    return ap.parse_args(argv)


def job_params(a) -> dict:
    """Per-node parameters of the main job from the CLI arguments."""
    return {
        "terrain": {"terrain": "paper", "terrain_number": a.terrain,
                    "profile_length": 20.0 + a.strides * a.target_ydot * (
                        2.0 * math.sqrt(2.0 * a.target_z / 9.81) + 0.5)},
        "apex_planner": {"planner_mode": a.planner, "target_z": a.target_z,
                         "target_xdot": a.target_ydot},
        "simulator": {"control_rate": a.rate, "max_strides": a.strides,
                      "initial_apex_z": a.target_z, "initial_apex_xdot": a.target_ydot},
    }


def report(apexes, target: Apex, p, out: str) -> dict:
    """Print the apex table and the eqs 44-46 errors; write CSV and PNG to ``out``."""
    err = tracking_errors(apexes[1:], target)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "apexes.csv"), "w") as f:
        f.write("stride,x_m,z_m,xdot_mps\n")
        for i, a in enumerate(apexes):
            f.write(f"{i},{cv.si(a.y, 'length', p):.9g},{cv.si(a.z, 'length', p):.9g},"
                    f"{cv.si(a.ydot, 'velocity', p):.9g}\n")
    print(f"{'stride':>6} {'x [m]':>10} {'z [m]':>9} {'xdot [m/s]':>11}")
    for i, a in enumerate(apexes):
        print(f"{i:6d} {cv.si(a.y, 'length', p):10.4f} {cv.si(a.z, 'length', p):9.5f} "
              f"{cv.si(a.ydot, 'velocity', p):11.5f}")
    print("P_z = {P_z:.4f} %, P_ydot = {P_ydot:.4f} %, P_a = {P_a:.4f} %".format(**err))
    _plot(apexes, target, p, err, os.path.join(out, "apex_tracking.png"))
    return err


def _plot(apexes, target, p, err, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = range(len(apexes))
    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    for axis, vals, ref, label in (
            (ax[0], [cv.si(a.z, "length", p) for a in apexes], cv.si(target.z, "length", p),
             "apex height z [m]"),
            (ax[1], [cv.si(a.ydot, "velocity", p) for a in apexes],
             cv.si(target.ydot, "velocity", p), "apex speed xdot [m/s]")):
        axis.plot(n, vals, "o-", label="ROS stack")
        axis.axhline(ref, ls="--", color="k", label="target")
        axis.set_ylabel(label)
        axis.legend()
    ax[1].set_xlabel("stride")
    ax[0].set_title("P_z = {P_z:.3g} %, P_ydot = {P_ydot:.3g} %, P_a = {P_a:.3g} %".format(**err))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    a = parse_args(sys.argv[1:] if argv is None else argv)
    os.makedirs(a.out, exist_ok=True)
    bag = None if a.no_bag else os.path.join(a.out, "bag")
    if bag and os.path.exists(bag):
        print(f"stack: {bag} exists; choose another --out or remove it", file=sys.stderr)
        return 2
    rclpy.init()
    stack = None
    try:
        stack = Stack(job_params(a), model=a.model, bag=bag)
        t0 = time.monotonic()
        apexes = stack.run(a.timeout)
        wall = time.monotonic() - t0
        sim = stack.simulator
        target = stack.nodes["apex_planner"].target
        report(apexes, target, sim.p, a.out)
        sim_s = cv.si(sim.plant.t, "time", sim.p)
        print(f"{len(apexes) - 1} strides, {sim.falls} falls, sim time {sim_s:.3f} s in "
              f"{wall:.2f} s wall; output in {a.out}")
        return 0 if sim.done and sim.falls == 0 else 1
    except KeyboardInterrupt:
        return 130
    finally:
        if stack is not None:
            stack.close()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
