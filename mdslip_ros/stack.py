"""``stack``: every node in one process on ``rclpy.experimental.EventsExecutor``.

The README's main job: hop over a paper terrain toward a target apex (lockstep
sim time), record a bag when the recorder is available, print the apex tracking
errors P_z, P_ydot, P_a (eqs 44-46) and plot the apex sequence and the body path over
the ground (PNG).

``stack [options] [--ros-args ...]``: the ROS arguments apply to every node of the
stack, as for any ROS executable: ``-r __ns:=/h1`` runs the whole hopper in a
namespace, ``-r from:=to`` remaps, ``--params-file f.yaml`` and ``-p name:=value`` set
parameters.  Precedence: an option given on the stack's own command line (``--rate``,
``--target-z``, ...) > ``--ros-args`` parameters > the job's defaults > the nodes'
declared defaults.

:class:`Stack` is also the in-process harness of the integration tests.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rclpy.utilities import remove_ros_args

from mdslip_core.state import Apex

from . import conversions as cv
from . import paramfile, plants, topics
from .apex_planner_node import ApexPlanner
from .command_guard_node import CommandGuard
from .job_report import report
from .simulator_node import Simulator
from .stance_controller_node import StanceController
from .terrain_node import TerrainNode

NODES = {"terrain": TerrainNode, "apex_planner": ApexPlanner,
         "stance_controller": StanceController, "simulator": Simulator}
MODEL_NODES = ("apex_planner", "stance_controller")


def _overrides(values: dict) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


def clock_remap(namespace: str) -> list[str]:
    """ROS arguments giving a namespaced hopper its own /clock (its own sim time)."""
    ns = "/" + namespace.strip("/") if namespace and namespace.strip("/") else ""
    return ["--ros-args", "-r", f"/clock:={ns}/clock"] if ns else []


class Trail(Node):
    """Listens to the body path (``hopper/odom``), the touchdowns (``hopper/touchdown``) and
    the ground (``terrain/profile``), for the plots."""

    def __init__(self, **kwargs):
        super().__init__("trail", **kwargs)
        self.path, self.touchdowns, self.profile = [], [], None
        self.create_subscription(topics.TYPES[topics.ODOM], topics.ODOM, self._odom,
                                 topics.qos(topics.ODOM))
        self.create_subscription(topics.TYPES[topics.TOUCHDOWN], topics.TOUCHDOWN,
                                 self._touchdown, topics.qos(topics.TOUCHDOWN), raw=True)
        self.create_subscription(topics.TYPES[topics.TERRAIN_PROFILE], topics.TERRAIN_PROFILE,
                                 self._profile, topics.qos(topics.TERRAIN_PROFILE))

    def _odom(self, m):
        t, tw = m.pose.pose.position, m.twist.twist.linear
        try:
            self.path.append((cv.from_stamp(m.header.stamp), t.x, t.z, tw.x, tw.z))
        except ValueError as e:
            self._skip(topics.ODOM, e)

    def _touchdown(self, raw):
        try:
            ns, names, position, _, _ = cv.decode_joint_state(raw)
        except ValueError as e:
            self._skip(topics.TOUCHDOWN, e)
            return
        by = dict(zip(names, position, strict=False))
        if self.path and topics.LEG_JOINT in by and topics.HIP_JOINT in by:
            self.touchdowns.append((ns, self.path[-1], by[topics.LEG_JOINT], by[topics.HIP_JOINT]))

    def _profile(self, m):
        self.profile = [(q.pose.position.x, q.pose.position.z) for q in m.poses]

    def _skip(self, topic: str, error: Exception):
        """A message the plots cannot use: logged and left out of the plots."""
        self.get_logger().warning(f"bad_input: ignored a message on {topic}: {error}",
                                  throttle_duration_sec=1.0)

    def toes(self, gravity: float) -> list[tuple[float, float]]:
        """(x, z) of the toe at each touchdown [m]: the last body state before it carried
        ballistically to the touchdown stamp (flight is exact ballistics), plus the leg."""
        out = []
        for ns, (t0, x, z, xd, zd), r, th in self.touchdowns:
            dt = (ns - t0) * 1e-9
            out.append((x + xd * dt + r * math.sin(th),
                        z + zd * dt - 0.5 * gravity * dt * dt - r * math.cos(th)))
        return out


class Stack:
    """All nodes in one context.

    ``params`` maps node name -> parameter dict (overrides: win over everything);
    ``defaults`` node name -> parameter dict (used unless the ROS arguments of the
    context, e.g. ``--params-file``, set the parameter); ``robot`` (SI RobotParams
    fields) and ``model`` go to every node that declares them; ``cli`` ({name: value}, the
    ``-p`` of the command line, :func:`paramfile.cli_parameters`) to every node, below
    ``params`` and above ``robot`` and any ``--params-file``; ``namespace`` puts the
    whole hopper in a namespace (with its own /clock); ``use_sim_time`` is set on every
    node (default true: one time base, the simulator's /clock)."""

    def __init__(self, params: dict | None = None, robot: dict | None = None,
                 model: str | None = "MDSLIP", context=None, bag: str | None = None,
                 defaults: dict | None = None, namespace: str | None = None,
                 use_sim_time: bool | None = True, trail: bool = False,
                 cli: dict | None = None, plant: str | None = "analytic"):
        self.context = context
        self.plant_node = plants.PLANT_NODE.get(plant)  # None: an external driver
        self.nodes = {}
        params, defaults = params or {}, defaults or {}
        kw = {"context": context}
        if namespace:
            kw.update(namespace=namespace, cli_args=clock_remap(namespace))
        self.trail = None
        try:
            for name, cls in plants.node_classes(NODES, plant).items():
                values = {**(robot or {}), **(cli or {}), **params.get(name, {})}
                if name in MODEL_NODES and model is not None:
                    values.setdefault("model", model)
                if use_sim_time is not None:
                    values.setdefault("use_sim_time", use_sim_time)
                self.nodes[name] = cls(name, parameter_overrides=_overrides(values),
                                       defaults=defaults.get(name), **kw)
            sim = self.nodes.get("simulator")  # the MuJoCo plant brings its guard along
            if sim is not None and sim.cfg["command_source"] == "ros2_control":
                self._guard(params, defaults, use_sim_time, kw)
            self.recorder = self._recorder(bag, use_sim_time, kw)
            if trail:
                self.trail = Trail(**kw)
        except Exception:
            self.close()
            raise
        self.executor = EventsExecutor(context=context)
        for node in self.all_nodes():
            self.executor.add_node(node)

    def all_nodes(self):
        return list(self.nodes.values()) + ([self.trail] if self.trail else [])

    def _guard(self, params, defaults, use_sim_time, kw):
        """The command guard between the controller and the streams the simulator reads."""
        values = dict(params.get("command_guard", {}))
        if use_sim_time is not None:
            values.setdefault("use_sim_time", use_sim_time)
        self.nodes["command_guard"] = CommandGuard(
            "command_guard", parameter_overrides=_overrides(values),
            defaults=defaults.get("command_guard"), **kw)

    def _recorder(self, bag, use_sim_time, kw):
        if bag is None:
            return None
        try:
            from .recorder_node import RecorderNode
        except ImportError:  # the recorder is optional
            return None
        values = {"output": bag}
        if use_sim_time is not None:
            values["use_sim_time"] = use_sim_time
        node = RecorderNode("recorder", parameter_overrides=_overrides(values), **kw)
        self.nodes["recorder"] = node
        return node

    @property
    def simulator(self) -> Simulator:
        """The plant node (the simulator, or the MuJoCo driver)."""
        return self.nodes[self.plant_node]

    def spin_until(self, done, timeout: float) -> bool:
        """Spin until ``done()`` or ``timeout`` wall seconds; returns done().  The check
        runs on a steady-clock timer (sim time may stand still, e.g. before /clock)."""
        future = Future()

        def check():
            if done() and not future.done():
                future.set_result(True)
        node = self.nodes[self.plant_node or "stance_controller"]
        timer = node.create_timer(0.02, check, clock=Clock(clock_type=ClockType.STEADY_TIME))
        try:
            check()
            self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        finally:
            node.destroy_timer(timer)
        return bool(done())

    def run(self, timeout: float = 600.0) -> list[Apex]:
        """Spin until the simulator's ``max_strides`` are done; the apexes (dimensionless)."""
        self.spin_until(lambda: self.simulator.done, timeout)
        return list(self.simulator.apexes)

    def close(self):
        if getattr(self, "recorder", None) is not None and hasattr(self, "executor"):
            self.recorder.drain(self.executor)
            self.recorder.close()
        if hasattr(self, "executor"):
            self.executor.shutdown()
        for node in self.all_nodes():
            node.destroy_node()
        self.nodes, self.trail = {}, None


# -- the main job -------------------------------------------------------------------------------
#: the main job: paper terrain 3 (period 8 r0); at this target a stride is about 5.3 r0
#: long, so successive touchdowns land on different parts of the ground
JOB = {"terrain": 3, "target_z": 1.5, "target_ydot": 2.2 * math.sqrt(9.81), "strides": 20,
       "model": "MDSLIP", "planner": "blind", "rate": 1000.0, "wait": 60.0}


def parse_args(argv=None):
    ap = argparse.ArgumentParser(prog="stack", description=__doc__.split("\n\n")[0],
                                 epilog="ROS arguments (--ros-args -r __ns:=/h1 --params-file "
                                 "f.yaml -p name:=value) go to every node.")
    ap.add_argument("--terrain", type=int, help=f"paper terrain 1-7 (default {JOB['terrain']})")
    ap.add_argument("--target-z", type=float, help="target apex height [m] "
                    f"(default {JOB['target_z']})")
    ap.add_argument("--target-ydot", type=float, help="target apex forward speed [m/s] "
                    "(default: 2.2 sqrt(g r0))")
    ap.add_argument("--strides", type=int, help=f"number of strides (default {JOB['strides']})")
    ap.add_argument("--model", choices=("MDSLIP", "TDSLIP", "SLIP"), help="hopper model "
                    "(default MDSLIP)")
    ap.add_argument("--planner", choices=("blind", "terrain", "fixed"), help="planner mode "
                    "(default blind)")
    ap.add_argument("--rate", type=float, help="control rate [Hz] (default 1000)")
    ap.add_argument("--plan-friction", type=float, help="the planner's ground friction mu: "
                    "contact-feasible plans only, a target whose gait needs more is refused "
                    "(default 0 = off, the paper's bilateral contact)")
    ap.add_argument("--out", default="stack_out", help="output directory (bag, PNG, CSV)")
    ap.add_argument("--no-bag", action="store_true", help="do not record a bag")
    ap.add_argument("--timeout", type=float, default=600.0, help="wall-time limit [s]")
    plants.add_arguments(ap)
    return ap.parse_args(argv)


def _given(a) -> dict:
    """The job options given on the command line (argparse leaves the others None)."""
    keys = ("terrain", "target_z", "target_ydot", "strides", "model", "planner", "rate",
            "plan_friction")
    return {k: getattr(a, k) for k in keys if getattr(a, k) is not None}


def _per_node(v: dict) -> dict:
    """Job options -> per-node parameters."""
    out = {"terrain": {}, "apex_planner": {}, "simulator": {}, "stance_controller": {}}
    if "wait" in v:  # in one process the peers come for sure: wait for them, however slow
        out["simulator"]["terrain_timeout"] = v["wait"]
    if "terrain" in v:
        out["terrain"].update(terrain="paper", terrain_number=v["terrain"])
    if {"strides", "target_z", "target_ydot"} <= set(v):
        out["terrain"]["profile_length"] = 20.0 + v["strides"] * v["target_ydot"] * (
            2.0 * math.sqrt(2.0 * v["target_z"] / 9.81) + 0.5)
    if "planner" in v:
        out["apex_planner"]["planner_mode"] = v["planner"]
    if "model" in v:
        out["apex_planner"]["model"] = out["stance_controller"]["model"] = v["model"]
    for key, node, name in (("target_z", "apex_planner", "target_z"),
                            ("target_ydot", "apex_planner", "target_xdot"),
                            ("target_z", "simulator", "initial_apex_z"),
                            ("target_ydot", "simulator", "initial_apex_xdot"),
                            ("rate", "simulator", "control_rate"),
                            ("plan_friction", "apex_planner", "friction"),
                            ("strides", "simulator", "max_strides")):
        if key in v:
            out[node][name] = v[key]
    return out


def job_params(a) -> dict:
    """Per-node parameters of the main job: JOB completed by the options given."""
    return _per_node({**JOB, **_given(a)})


def ros_namespace(argv) -> str | None:
    """The ``-r __ns:=<ns>`` of the ROS arguments in ``argv``, if any."""
    ros, ns = False, None
    for i, tok in enumerate(argv):
        if tok == "--ros-args":
            ros = True
        elif tok == "--":
            ros = False
        elif ros and tok in ("-r", "--remap") and i + 1 < len(argv):
            if argv[i + 1].startswith("__ns:="):
                ns = argv[i + 1].split(":=", 1)[1]
    return ns


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not paramfile.args_ok("stack", argv):  # before rcl reads the files (remove_ros_args)
        return 1
    a = parse_args(remove_ros_args(["stack", *argv])[1:])
    if plants.check(a):
        print(f"stack: {plants.check(a)}", file=sys.stderr)
        return 2
    os.makedirs(a.out, exist_ok=True)
    bag = None if a.no_bag else os.path.join(a.out, "bag")
    if bag and os.path.exists(bag):
        print(f"stack: {bag} exists; choose another --out or remove it", file=sys.stderr)
        return 2
    from .compile_notice import notice
    notice("stack")  # a fresh checkout compiles the kernels first: say so, with progress
    context = rclpy.Context()
    try:
        rclpy.init(args=["stack", *argv], context=context)
    except RCLError as e:  # ROS arguments rcl refuses
        print(f"stack: {e}", file=sys.stderr)
        return 1
    stack = None
    try:
        job = plants.plant_params(_per_node(JOB), a.plant, defaults=True)
        stack = Stack(plants.plant_params(_per_node(_given(a)), a.plant, a), model=None, bag=bag,
                      context=context, defaults=job, trail=True,
                      namespace=ros_namespace(argv), cli=paramfile.cli_parameters(argv),
                      plant=a.plant)
        video = plants.attach_video(stack, a)
        t0 = time.monotonic()
        apexes = stack.run(a.timeout)
        wall = time.monotonic() - t0
        if video is not None:
            print(video.close())
        sim = stack.simulator
        target = stack.nodes["apex_planner"].target
        report(apexes, target, sim.p, a.out, stack.trail)
        sim_s = sim.sim_time_s() if a.plant == "mujoco" else cv.si(sim.plant.t, "time", sim.p)
        print(f"{len(apexes) - 1} strides, {sim.falls} falls, sim time {sim_s:.3f} s in "
              f"{wall:.2f} s wall; output in {a.out}")
        return 0 if sim.done and sim.falls == 0 else 1
    except (ValueError, ParameterException) as e:
        print(f"stack: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        if stack is not None:
            stack.close()
        rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    sys.exit(main())
