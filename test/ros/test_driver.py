"""Driver integration: joints by name, namespaces, QoS overrides and incompatible-QoS
reports, the ros2_control command streams, and the URDF / controllers.yaml description."""
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import serialize_message as raw  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from mdslip_core import MDSLIP  # noqa: E402
from mdslip_core.state import Command, PolarState  # noqa: E402
from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros import topics  # noqa: E402
from mdslip_ros.simulator_node import Simulator  # noqa: E402
from mdslip_ros.stack import Stack  # noqa: E402
from mdslip_ros.stance_controller_node import StanceController  # noqa: E402

from .ros_procs import spin_until  # noqa: E402
from .test_ros_nodes import TINY, P, bits, robot, stack_params  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def _executor(ctx, *nodes):
    from rclpy.experimental import EventsExecutor
    ex = EventsExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    return ex


# -- joints by name ----------------------------------------------------------------------------
def test_controller_reads_joints_by_name_ignoring_extra_joints(ctx):
    """A driver's joint state with its own joint names, other joints and another order."""
    names = [Parameter("leg_joint", value="knee_slider"), Parameter("hip_joint", value="hip_pitch"),
             Parameter("leg_actuator_joint", value="ballscrew")]
    ctrl = StanceController(context=ctx, parameter_overrides=names)
    probe = Node("probe", context=ctx)
    got = []
    pubs = {t: probe.create_publisher(JointState, t, topics.qos(t))
            for t in (topics.TOUCHDOWN, topics.LEG_STATE)}
    probe.create_subscription(JointState, topics.LEG_COMMAND, got.append,
                              topics.qos(topics.LEG_COMMAND))
    ex = _executor(ctx, ctrl, probe)
    try:
        assert spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values())
                          and ctrl.pub.get_subscription_count(), 60), "never matched"
        td = PolarState(1.0, 0.25, -0.6, -1.1)

        def driver_msg(x, ns):
            m = JointState(name=["wheel", "hip_pitch", "imu_yaw", "knee_slider"])
            m.header.stamp = cv.to_stamp(ns)
            m.position = [9.0, x.theta, 0.1, cv.si(x.r, "length", P)]
            m.velocity = [math.nan, cv.si(x.thetadot, "angular_velocity", P), 0.0,
                          cv.si(x.rdot, "velocity", P)]  # NaN on a joint nobody needs
            m.effort = [0.0, 0.0, 0.0, 0.0]
            return m

        pubs[topics.TOUCHDOWN].publish(driver_msg(td, 1_000_000))
        x = PolarState(0.99, 0.2, -0.5, -1.1)
        assert spin_until(ex, lambda: len(got) >= 1, 60), "no answer to the touchdown"
        pubs[topics.LEG_STATE].publish(driver_msg(x, 2_000_000))
        assert spin_until(ex, lambda: len(got) >= 2, 60), "no answer to the leg state"
    finally:
        ex.shutdown()
        ctrl.destroy_node()
        probe.destroy_node()
    assert ctrl.diag.counts["bad_input"] == 0
    law = MDSLIP(P.k, P.c).stance_law(td)
    dr, tau = law(cv.core(1e-3, "time", P), x.as_array())
    cmd = cv.command_from_msg(got[1], P, names=("ballscrew", "hip_pitch"))
    assert list(got[1].name) == ["ballscrew", "hip_pitch"]
    assert (cmd.dr_act, cmd.tau) == pytest.approx((dr, tau), abs=1e-9)


def test_missing_joint_is_bad_input_and_gets_the_safe_command(ctx):
    ctrl = StanceController(context=ctx)
    try:
        sent = []
        ctrl.send = lambda cmd, ns: sent.append((cmd, ns))
        m = cv.leg_state_msg(PolarState(1.0, 0.2, -0.5, -1.1), 0.0, 0.0, 5, P,
                             names=("leg", "knee"))
        ctrl._on_leg_state(raw(m), topics.LEG_STATE)
        assert ctrl.diag.counts["bad_input"] == 1 and sent[0][1] == 5
        assert sent[0][0].tau == 0.0
        ctrl._on_leg_state(b"\x00\x01\x00\x00garbage", topics.LEG_STATE)  # not a JointState
        assert ctrl.diag.counts["bad_input"] == 2
    finally:
        ctrl.destroy_node()


def test_simulator_reads_command_joints_by_name(ctx):
    sim = Simulator(context=ctx, parameter_overrides=[Parameter("terrain_timeout", value=0.0)])
    try:
        sim._start()
        sim._on_plan(cv.plan_msg("MDSLIP", 0.3, {"C0": 0.0, "C1": 0.0}, sim.awaiting[0], sim.p))
        m = JointState(name=["hip", "gripper", "leg_actuator"])
        m.header.stamp = cv.to_stamp(sim.awaiting[0])
        m.position, m.effort = [0.3, 1.0, 0.0], [0.0, 5.0, 0.0]
        tick = sim.tick
        sim._on_command(raw(m))
        assert sim.tick == tick + 1 and sim.diag.counts["bad_input"] == 0
        assert sim.plant.cmd == Command(0.0, 0.0, 0.3)
    finally:
        sim.destroy_node()


def test_raw_codec_matches_rclpy():
    """The nodes' CDR bytes are what rclpy serialises, and decode back the same."""
    from rclpy.serialization import deserialize_message
    w = cv.JointStateWriter(("leg", "hip"), topics.BODY_FRAME)
    data = w.encode(1_234_567_891_011, (1.0, -0.25), (0.5, 2.0), (10.0, -3.0))
    m = deserialize_message(data, JointState)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (1234, 567_891_011)
    assert list(m.name) == ["leg", "hip"] and m.header.frame_id == topics.BODY_FRAME
    assert (list(m.position), list(m.velocity), list(m.effort)) == (
        [1.0, -0.25], [0.5, 2.0], [10.0, -3.0])
    odd = JointState(name=["a", "bbbbbb", "c"], position=[1.0, 2.0, 3.0], effort=[4.0, 5.0, 6.0])
    odd.header.frame_id = "xy"
    ns, names, pos, vel, eff = cv.decode_joint_state(raw(odd))
    assert (names, pos, vel, eff) == (("a", "bbbbbb", "c"), (1.0, 2.0, 3.0), (), (4.0, 5.0, 6.0))
    odom = cv.odom_template().encode(5, x=1.0, z=2.0, xdot=3.0, zdot=4.0)
    from nav_msgs.msg import Odometry
    o = deserialize_message(odom, Odometry)
    assert (o.pose.pose.position.x, o.pose.pose.position.z, o.twist.twist.linear.x,
            o.twist.twist.linear.z, o.header.stamp.nanosec) == (1.0, 2.0, 3.0, 4.0, 5)
    for bad in (b"", b"\x00\x01", b"\x00\x01\x00\x00\x01\x00\x00\x00", b"\x01\x02\x00\x00" * 8):
        with pytest.raises(ValueError):
            cv.decode_joint_state(bad)


# -- namespaces --------------------------------------------------------------------------------
def _two_way(stacks, timeout=900.0):
    import time
    end = time.monotonic() + timeout
    while not all(s.simulator.done for s in stacks) and time.monotonic() < end:
        for s in stacks:
            s.executor.spin_once(timeout_sec=0.0005)
    return [list(s.simulator.apexes) for s in stacks]


def test_two_hoppers_in_two_namespaces_on_one_graph():
    """Two whole stacks on one DDS graph (same domain), in /h1 and /h2, with different
    targets: each is bit-identical to the same hopper run alone (no cross-talk)."""
    from mdslip_core import Apex
    targets = {"h1": Apex(1.1, 1.0), "h2": Apex(1.2, 0.9)}

    def params(ns):
        return stack_params(TINY, 1000.0, 3, target=targets[ns], lockstep_timeout=120.0,
                            terrain_timeout=120.0)

    alone = {}
    for ns in targets:
        c = rclpy.Context()
        rclpy.init(context=c)
        st = Stack(params(ns), robot=robot(TINY), context=c)
        try:
            alone[ns] = bits(st.run(600.0))
        finally:
            st.close()
            rclpy.shutdown(context=c)
    contexts, stacks = [], []
    try:
        for ns in targets:
            c = rclpy.Context()
            rclpy.init(context=c)
            contexts.append(c)
            stacks.append(Stack(params(ns), robot=robot(TINY), context=c, namespace=ns))
        sims = [s.simulator for s in stacks]
        assert [s.get_fully_qualified_name() for s in sims] == ["/h1/simulator", "/h2/simulator"]
        assert sims[0].pubs[topics.LEG_STATE].topic_name == "/h1/hopper/joint_states"
        runs = _two_way(stacks)
        for s in sims:
            assert s.done and "lockstep_timeout" not in s.diag.counts, dict(s.diag.counts)
            assert "stale_command" not in s.diag.counts  # nothing from the other hopper
    finally:
        for s in stacks:
            s.close()
        for c in contexts:
            rclpy.shutdown(context=c)
    assert bits(runs[0]) == alone["h1"] and bits(runs[1]) == alone["h2"]
    assert alone["h1"] != alone["h2"]


# -- QoS ------------------------------------------------------------------------------------------
def test_qos_overrides_and_incompatible_qos_reports(ctx):
    override = "qos_overrides./hopper/joint_states.subscription.reliability"
    ctrl = StanceController(context=ctx, parameter_overrides=[
        Parameter(override, value="best_effort")])
    ctrl2 = StanceController("stance_controller_2", context=ctx)
    probe = Node("qos_probe", context=ctx)
    reports = []
    probe.create_subscription(topics.TYPES[topics.DIAGNOSTICS], topics.DIAGNOSTICS,
                              lambda m: reports.extend(m.status), topics.qos(topics.DIAGNOSTICS))
    best = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
    pub = probe.create_publisher(JointState, topics.LEG_STATE, best)
    ex = _executor(ctx, ctrl, ctrl2, probe)
    try:
        infos = {i.node_name: i.qos_profile for i in
                 probe.get_subscriptions_info_by_topic("/" + topics.LEG_STATE)}
        assert spin_until(ex, lambda: len({i.node_name for i in
                          probe.get_subscriptions_info_by_topic("/" + topics.LEG_STATE)}) >= 2,
                          60)
        infos = {i.node_name: i.qos_profile for i in
                 probe.get_subscriptions_info_by_topic("/" + topics.LEG_STATE)}
        assert infos["stance_controller"].reliability == ReliabilityPolicy.BEST_EFFORT
        assert infos["stance_controller_2"].reliability == ReliabilityPolicy.RELIABLE
        assert ctrl.get_parameter(override).value == "best_effort"
        name = "stance_controller_2/incompatible_qos"
        assert spin_until(ex, lambda: any(r.name == name for r in reports), 60), \
            [r.name for r in reports]
        r = next(r for r in reports if r.name == name)
        values = {v.key: v.value for v in r.values}
        assert values["policy"] == "RELIABILITY" and values["topic"] == topics.LEG_STATE
        assert not any(r.name == "stance_controller/incompatible_qos" for r in reports)
        assert pub.get_subscription_count() == 1  # the best-effort one matched
    finally:
        ex.shutdown()
        for n in (ctrl, ctrl2, probe):
            n.destroy_node()


# -- ros2_control streams ----------------------------------------------------------------------
def test_hip_mode_position_is_refused_for_models_with_hip_torque(ctx):
    with pytest.raises(ValueError, match="hip_mode 'position'"):
        StanceController(context=ctx, parameter_overrides=[Parameter("hip_mode",
                                                                     value="position")])


def test_real_time_simulator_hops_on_the_ros2_control_streams(ctx):
    """The simulator as a ros2_control driver: it consumes only the forward command
    streams (effort in stance, position in flight) and hops at the target."""
    from mdslip_core.analysis.deadbeat import tracking_errors

    from .test_ros_nodes import SMALL, TARGET
    params = stack_params(SMALL, 500.0, 3, real_time_factor=2.0, command_source="ros2_control",
                          terrain_timeout=120.0)
    st = Stack(params, robot=robot(SMALL), context=ctx)
    try:
        apexes = st.run(timeout=600.0)
        sim = st.simulator
        assert sim.done and sim.falls == 0, dict(sim.diag.counts)
        assert "command_timeout" not in sim.diag.counts
        assert set(sim.streams) == set(topics.CONTROLLER_COMMANDS)
    finally:
        st.close()
    assert tracking_errors(apexes[1:], TARGET)["P_a"] < 5.0


# -- description files -------------------------------------------------------------------------
def test_urdf_and_controllers_match_the_command_streams():
    import yaml
    robot_xml = ET.parse(REPO / "urdf" / "hopper.urdf").getroot()
    joints = {j.get("name"): j for j in robot_xml.findall("joint")}
    assert {"leg", "hip", "leg_actuator"} <= set(joints)
    assert joints["hip"].get("type") == "revolute"
    assert joints["hip"].find("axis").get("xyz").split() == ["0", "-1", "0"]  # theta>0 = -y
    assert joints["leg"].get("type") == joints["leg_actuator"].get("type") == "prismatic"
    (rc,) = robot_xml.findall("ros2_control")
    cmd_ifaces = {(j.get("name"), c.get("name")) for j in rc.findall("joint")
                  for c in j.findall("command_interface")}
    state_ifaces = {(j.get("name"), c.get("name")) for j in rc.findall("joint")
                    for c in j.findall("state_interface")}
    cfg = yaml.safe_load((REPO / "config" / "controllers.yaml").read_text())
    assert all(k.startswith("/**/") for k in cfg), list(cfg)  # any namespace
    cfg = {k.removeprefix("/**/"): v for k, v in cfg.items()}
    manager = cfg["controller_manager"]["ros__parameters"]
    claimed = set()
    for stream in topics.CONTROLLER_COMMANDS:
        name = stream.split("/")[0]
        assert manager[name]["type"] == "forward_command_controller/ForwardCommandController"
        p = cfg[name]["ros__parameters"]
        (joint,) = p["joints"]
        claimed.add((joint, p["interface_name"]))
    assert claimed == cmd_ifaces == {("leg_actuator", "position"), ("hip", "position"),
                                     ("hip", "effort")}
    jsb = cfg["joint_state_broadcaster"]["ros__parameters"]
    assert {(j, i) for j in jsb["joints"] for i in jsb["interfaces"]} <= state_ifaces
    assert set(jsb["joints"]) == set(topics.STATE_JOINTS)
    assert manager["update_rate"] == 1000
