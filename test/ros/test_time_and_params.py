"""Sim time, the one time base of stamps, integer values for float parameters, ``stack
--ros-args`` and the launch file's arguments (checked against stand-in launch modules,
since ``launch`` / ``launch_ros`` are not on PyPI)."""
import importlib.util
import sys
import types
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from lifecycle_msgs.msg import Transition  # noqa: E402
from rclpy.clock import ClockType  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from mdslip_ros import bag, topics  # noqa: E402
from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros.simulator_node import Simulator  # noqa: E402
from mdslip_ros.stack import Stack  # noqa: E402

from .ros_procs import Proc, executable, ros_context, spin_until  # noqa: E402
from .test_ros_nodes import TINY, robot, stack_params  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


# -- sim time ------------------------------------------------------------------------------------
class Stamps(Node):
    """Header stamps [ns] of every stamped topic of the stack, per topic."""

    STAMPED = (topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF, topics.LEG_COMMAND,
               topics.APEX, topics.ODOM, topics.PLAN, topics.PREDICTED_APEX,
               topics.TERRAIN_PROFILE, topics.DIAGNOSTICS, topics.HOPPER_MARKERS)

    def __init__(self, context):
        super().__init__("stamps", context=context)
        self.stamps = {t: [] for t in (*self.STAMPED, topics.CLOCK)}
        self.names = []
        for t in self.STAMPED:
            if t == topics.HOPPER_MARKERS:
                cb = self._markers
            elif t == topics.DIAGNOSTICS:
                cb = self._diag
            else:
                cb = self._stamped(t)
            raw = t not in (topics.HOPPER_MARKERS, topics.DIAGNOSTICS)
            self.create_subscription(topics.TYPES[t], t, cb, topics.qos(t), raw=raw)
        self.create_subscription(topics.TYPES[topics.CLOCK], topics.CLOCK,
                                 lambda m: self.stamps[topics.CLOCK].append(
                                     cv.from_stamp(m.clock)), topics.qos(topics.CLOCK))

    def _stamped(self, topic):
        def cb(raw):
            self.stamps[topic].append(cv.stamp_of_raw(raw))
        return cb

    def _markers(self, m):
        self.stamps[topics.HOPPER_MARKERS].extend(cv.from_stamp(k.header.stamp) for k in m.markers)

    def _diag(self, m):
        self.stamps[topics.DIAGNOSTICS].append(cv.from_stamp(m.header.stamp))
        self.names.extend(s.name for s in m.status)


def test_stack_runs_with_use_sim_time_on_every_node(ctx):
    """use_sim_time:=true on every node, the simulator (which publishes /clock) included:
    the run completes, because the simulator paces and times out on the steady clock (it
    used to wait on sim-time timers that only its own /clock could advance)."""
    params = stack_params(TINY, 1000.0, 3, lockstep_timeout=120.0, terrain_timeout=120.0)
    st = Stack(params, robot=robot(TINY), context=ctx, use_sim_time=True)
    try:
        for name, node in st.nodes.items():
            assert node.get_parameter("use_sim_time").value is True, name
            assert all(t.clock.clock_type == ClockType.STEADY_TIME for t in node.timers), name
        apexes = st.run(timeout=600.0)
        sim = st.simulator
        assert sim.done and len(apexes) == 4 and sim.falls == 0
        assert "lockstep_timeout" not in sim.diag.counts
        # the nodes' ROS clocks follow the simulator's /clock
        ctrl_now = st.nodes["stance_controller"].get_clock().now().nanoseconds
        assert 0 < ctrl_now <= sim.now_ns()
    finally:
        st.close()


def test_every_stamp_is_in_the_one_time_base(ctx):
    """Every header stamp the stack writes (samples, events, commands, plans, odometry,
    markers, the terrain profile, /diagnostics) is sim time: in [0, the end of the run],
    never wall time."""
    params = stack_params(TINY, 1000.0, 3, lockstep_timeout=120.0, terrain_timeout=120.0)
    for name in ("terrain", "apex_planner", "stance_controller", "simulator"):
        params.setdefault(name, {})["diagnostic_period"] = 0.05  # heartbeats during the run
    st = Stack(params, robot=robot(TINY), context=ctx)
    probe = Stamps(ctx)
    st.executor.add_node(probe)
    try:
        st.run(timeout=600.0)
        end = st.simulator.now_ns()
        st.spin_until(lambda: len(probe.stamps[topics.DIAGNOSTICS]) > 20, 60)
    finally:
        st.close()
    for topic, stamps in probe.stamps.items():
        if topic == topics.PREDICTED_APEX and not stamps:
            continue
        assert stamps, f"nothing on {topic}"
        assert all(0 <= s <= end for s in stamps), (topic, min(stamps), max(stamps), end)
    assert any(n.endswith(": status") for n in probe.names)


# -- float parameters accept integers --------------------------------------------------------------
def test_float_parameters_accept_integers(ctx):
    sim = Simulator(context=ctx, parameter_overrides=[
        Parameter("control_rate", value=500), Parameter("initial_apex_z", value=2),
        Parameter("terrain_timeout", value=0)])
    try:
        assert sim.cfg["control_rate"] == 500.0 and isinstance(sim.cfg["control_rate"], float)
        assert sim.get_parameter("initial_apex_z").value == 2.0
        assert sim.get_parameter("initial_apex_z").type_ == Parameter.Type.DOUBLE
        res = sim.set_parameters([Parameter("lockstep_timeout", value=3)])[0]
        assert res.successful and sim.get_parameter("lockstep_timeout").value == 3.0
        res = sim.set_parameters([Parameter("lockstep_timeout", value=100000)])[0]
        assert not res.successful and "Max: 600.0" in res.reason  # ranges still hold
        res = sim.set_parameters([Parameter("lockstep_timeout", value="fast")])[0]
        assert not res.successful  # and types other than int still fail
    finally:
        sim.destroy_node()


def test_integer_floats_from_the_command_line_and_a_params_file(tmp_path):
    """``-p flat_height:=1`` and ``rest_length: 1`` in a params file (YAML integers)."""
    params = tmp_path / "p.yaml"
    params.write_text("terrain:\n  ros__parameters:\n    rest_length: 2\n    profile_length: 10\n")
    profiles = []
    with ros_context() as (ctx, executor):
        node = rclpy.create_node("int_probe", context=ctx)
        executor.add_node(node)
        node.create_subscription(topics.TYPES[topics.TERRAIN_PROFILE], topics.TERRAIN_PROFILE,
                                 profiles.append, topics.qos(topics.TERRAIN_PROFILE))
        proc = Proc([executable("terrain"), "--ros-args", "-p", "terrain:=flat", "-p",
                     "flat_height:=1", "--params-file", str(params)], tmp_path / "log")
        try:
            assert spin_until(executor, lambda: profiles, 60), proc.output()
        finally:
            proc.stop()
        node.destroy_node()
    xs = [q.pose.position.x for q in profiles[0].poses]
    assert {q.pose.position.z for q in profiles[0].poses} == {1.0}
    assert xs == [-2.0, 8.0]  # profile_start -2 m, profile_length 10 (an integer) m


# -- stack --ros-args ------------------------------------------------------------------------------
def test_stack_takes_ros_args(tmp_path):
    """``stack ... --ros-args -r __ns:=/hx --params-file f -p name:=value``: the namespace,
    the params file and -p reach every node; the stack's own options still win."""
    from mdslip_ros.stack import main
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    rest_length: 1\n"
                 "/**/simulator:\n  ros__parameters:\n    initial_apex_z: 1.45\n"
                 "    control_rate: 2000.0\n")
    out = tmp_path / "run"
    status = main(["--terrain", "2", "--strides", "2", "--rate", "500", "--out", str(out),
                   "--ros-args", "-r", "__ns:=/hx", "--params-file", str(f),
                   "-p", "marker_rate:=0.0"])
    assert status == 0
    rows = (out / "apexes.csv").read_text().splitlines()
    assert rows[1].split(",")[2] == "1.45"  # initial apex from the params file
    counts = bag.topic_counts(out / "bag")
    assert counts["/hx/hopper/joint_states"] > 0 and "/hopper/joint_states" not in counts
    assert counts.get("/hx/hopper/markers", 0) == 0  # -p marker_rate:=0.0 reached the simulator
    assert "/hx/clock" in counts  # the namespaced hopper has its own clock
    # --rate 500 (the stack's option) won over control_rate 2000 from the file: 500 Hz
    info = bag.read_bag(out / "bag", ["/hx/hopper/joint_states"])
    dts = {b.msg.header.stamp.nanosec % 2_000_000 for b in info[:50]}
    assert dts == {0}


# -- the launch file ---------------------------------------------------------------------------
class Rec:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs

    def __eq__(self, other):
        return type(self) is type(other) and (self.args, self.kwargs) == (other.args,
                                                                            other.kwargs)

    def __repr__(self):
        return f"{type(self).__name__}{self.args}{self.kwargs}"


def _stand_in_launch(monkeypatch):
    """Minimal launch / launch_ros modules whose classes record their arguments."""
    c = {n: type(n, (Rec,), {}) for n in (
        "LaunchDescription", "DeclareLaunchArgument", "EmitEvent", "RegisterEventHandler",
        "IfCondition", "LaunchConfiguration", "PathJoinSubstitution", "Node", "LifecycleNode",
        "EqualsSubstitution",
        "OnStateTransition", "ChangeState", "ParameterValue", "FindPackageShare")}
    mods = {"launch": ["LaunchDescription"],
            "launch.actions": ["DeclareLaunchArgument", "EmitEvent", "RegisterEventHandler"],
            "launch.conditions": ["IfCondition"], "launch.events": [],
            "launch.substitutions": ["LaunchConfiguration", "PathJoinSubstitution",
                                     "EqualsSubstitution"],
            "launch_ros": [], "launch_ros.actions": ["Node", "LifecycleNode"],
            "launch_ros.event_handlers": ["OnStateTransition"], "launch_ros.events": [],
            "launch_ros.events.lifecycle": ["ChangeState"],
            "launch_ros.parameter_descriptions": ["ParameterValue"],
            "launch_ros.substitutions": ["FindPackageShare"]}
    for name, names in mods.items():
        m = types.ModuleType(name)
        m.__dict__.update({n: c[n] for n in names})
        monkeypatch.setitem(sys.modules, name, m)
    sys.modules["launch.events"].matches_action = lambda action: ("matches", action)
    return c


def _walk(x):
    yield x
    if isinstance(x, Rec):
        for v in (*x.args, *x.kwargs.values()):
            yield from _walk(v)
    elif isinstance(x, (list, tuple)):
        for v in x:
            yield from _walk(v)
    elif isinstance(x, dict):
        for v in x.values():
            yield from _walk(v)


def test_launch_file_arguments_sim_time_and_lifecycle(monkeypatch):
    c = _stand_in_launch(monkeypatch)
    spec = importlib.util.spec_from_file_location("hopper_launch", REPO / "launch" /
                                                  "hopper.launch.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ld = mod.generate_launch_description()
    entities = ld.args[0]
    declared = {e.args[0]: e.kwargs.get("default_value") for e in entities
                if isinstance(e, c["DeclareLaunchArgument"])}
    assert {"use_sim_time", "params_file", "bag", "record", "namespace"} <= set(declared)
    assert declared["use_sim_time"] == "true"
    lc = c["LaunchConfiguration"]
    managed = [e for e in entities if isinstance(e, c["LifecycleNode"])]
    plain = [e for e in entities if isinstance(e, c["Node"])]
    assert sorted(e.kwargs["executable"] for e in managed) == sorted(
        set(mod.GRAPH) | set(mod.PLANTS.values()))
    assert declared["plant"] == "analytic"  # the default graph stays the simulator's
    for node in managed:  # exactly one plant runs: the one plant:= names
        exe = node.kwargs["executable"]
        plant = {v: k for k, v in mod.PLANTS.items()}.get(exe)
        cond = node.kwargs.get("condition")
        assert (cond is None) == (plant is None), exe
        if plant is not None:
            assert cond.args[0] == c["EqualsSubstitution"](lc("plant"), plant)
    sim_time = c["ParameterValue"](lc("use_sim_time"), value_type=bool)
    for node in managed + plain:
        params = node.kwargs["parameters"]
        extra = {k: v for p in params if isinstance(p, dict) for k, v in p.items()}
        assert extra["use_sim_time"] == sim_time, node  # every node, the simulator included
        assert node.kwargs["namespace"] == lc("namespace")
    for node in managed:
        extra = {k: v for p in node.kwargs["parameters"] if isinstance(p, dict)
                 for k, v in p.items()}
        assert extra["autostart"] is False  # launch_ros drives the transitions
        emits = [e for e in entities if isinstance(e, c["EmitEvent"])
                 and e.kwargs["event"].kwargs["lifecycle_node_matcher"] == ("matches", node)]
        assert [e.kwargs["event"].kwargs["transition_id"] for e in emits] == [
            Transition.TRANSITION_CONFIGURE]
        handlers = [e.args[0] for e in entities if isinstance(e, c["RegisterEventHandler"])
                    and e.args[0].kwargs["target_lifecycle_node"] is node]
        assert len(handlers) == 1 and handlers[0].kwargs["goal_state"] == "inactive"
        (act,) = handlers[0].kwargs["entities"]
        assert act.kwargs["event"].kwargs["transition_id"] == Transition.TRANSITION_ACTIVATE
    # path arguments reach parameters as strings, never re-typed by YAML (bag:=2024)
    (recorder,) = plain
    out = {k: v for p in recorder.kwargs["parameters"] for k, v in p.items()}["output"]
    assert out == c["ParameterValue"](lc("bag"), value_type=str)
    for node in managed + plain:
        for p in node.kwargs["parameters"]:
            if isinstance(p, dict):
                for v in p.values():
                    assert not isinstance(v, lc), f"untyped launch argument {v} in {node}"
    used = {x.args[0] for x in _walk(entities) if isinstance(x, lc)}
    assert {"params_file", "bag", "use_sim_time", "namespace", "record"} <= used


def test_a_second_clock_publisher_is_detected_and_reported(ctx):
    """Two namespaced simulators started without their own ``<ns>/clock`` (plain ``ros2 run``
    with ``-r __ns:=``) both publish /clock: each reports ``clock`` ERROR naming the topic and
    the publisher count (sim time would step backwards)."""
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from mdslip_ros.simulator_node import Simulator

    from .ros_procs import spin_until
    sims = [Simulator(context=ctx, namespace=ns, parameter_overrides=[
        Parameter("diagnostic_period", value=0.1), Parameter("terrain_timeout", value=600.0)])
        for ns in ("h1", "h2")]
    ex = EventsExecutor(context=ctx)
    for s in sims:
        ex.add_node(s)
    try:
        assert spin_until(ex, lambda: all(s.clock_shared for s in sims), 60)
        assert all(s.diag.counts["clock"] == 1 for s in sims)
    finally:
        ex.shutdown()
        for s in sims:
            s.destroy_node()


def test_real_time_tick_catches_up_a_late_timer_call_without_a_burst(ctx, monkeypatch):
    """A real-time timer call that comes late (a loaded machine) advances the ticks the
    wall clock asks for, up to RT_MAX_TICKS, so the mean rate stays control_rate (it used to
    advance one tick per call: 450-750 samples/s at 1 kHz); a long lag never becomes a
    burst (the lag is reported instead)."""
    import time
    import types

    from rclpy.parameter import Parameter

    from mdslip_ros import simulator_node
    from mdslip_ros.simulator_node import Simulator
    sim = Simulator(context=ctx, parameter_overrides=[
        Parameter("real_time_factor", value=1.0), Parameter("terrain_timeout", value=0.0)])
    now = time.monotonic()  # the wall clock the tick reads, frozen for the two calls
    monkeypatch.setattr(simulator_node, "time", types.SimpleNamespace(monotonic=lambda: now))
    try:
        sim._start()
        dt_s = 1.0 / sim.cfg["control_rate"]
        tick = sim.tick
        sim.rt_origin = (now - 2.5 * dt_s, sim.plant.t)  # 2.5 ticks behind
        sim._real_time_tick()
        assert sim.tick - tick == 3
        tick = sim.tick
        sim.rt_origin = (now - 100 * dt_s, sim.plant.t)  # far behind
        sim._real_time_tick()
        assert sim.tick - tick == simulator_node.RT_MAX_TICKS > 1
        assert sim.diag.counts["real_time_lag"] == 1
    finally:
        sim.destroy_node()
