"""Issue 12, the ROS part: the nodes' subscription callbacks under hostile messages
(hypothesis; the long campaign is ``benchmarks/fuzz_nodes.py``).

Property (test/ros/hostile.py): no callback raises (the executor would kill the node),
every bad message gets a diagnostic on /diagnostics (and a log line) and, if answered, a
safe answer, and every published message holds finite numbers only."""
import math
import struct

import pytest

rclpy = pytest.importorskip("rclpy")
hypothesis = pytest.importorskip("hypothesis")
pytestmark = pytest.mark.ros

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout  # noqa: E402

from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros import topics  # noqa: E402

from . import hostile, hostile_messages  # noqa: E402
from .ros_procs import spin_until  # noqa: E402

FUZZ = settings(max_examples=300, deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck))


@pytest.fixture
def fuzzed(ctx, request):
    """(harness, node, its targets) for the node named by the test's parameter."""
    name = request.param
    capture = hostile.Capture()
    with capture.installed(), hostile.fleet(ctx, (name,)) as nodes:
        yield (hostile.Harness(capture), nodes[name],
               [t for t in hostile.TARGETS if t.node == name])


@pytest.mark.parametrize("fuzzed", hostile.NODES, indirect=True)
def test_node_callbacks_survive_hostile_messages(fuzzed):
    """Each example: one hostile message on one of the node's subscriptions, delivered to
    the node's real callback (the node keeps its state from example to example)."""
    harness, node, targets = fuzzed

    @FUZZ
    @given(st.data())
    def one_message(data):
        target = data.draw(st.sampled_from(targets))
        harness.check(node, target, data.draw(target.messages(node)))
    one_message()
    assert sum(harness.stats.messages.values()) >= FUZZ.max_examples


# -- the raw decoder -------------------------------------------------------------------------
@settings(FUZZ, max_examples=400)
@given(hostile_messages.raw_joint_states(topics.STATE_JOINTS))
def test_decode_joint_state_rejects_what_it_cannot_read(data):
    """Truncated, garbage, huge-count bytes: decode_joint_state raises ValueError or returns
    what rclpy reads from the same bytes (a message with a valid stamp)."""
    try:
        ns, names, position, velocity, effort = cv.decode_joint_state(data)
    except ValueError:
        return
    msg = deserialize_message(data, JointState)
    assert ns == cv.from_stamp(msg.header.stamp)
    assert list(names) == list(msg.name)
    for got, want in ((position, msg.position), (velocity, msg.velocity),
                      (effort, msg.effort)):
        assert [struct.pack("<d", v) for v in got] == [struct.pack("<d", v) for v in want]


# -- what the fuzz found (each case failed before its fix) ---------------------------------
def _joint_state(names, values, sec=1, nanosec=0) -> JointState:
    msg = JointState(name=list(names), position=list(values), velocity=[0.0] * len(values),
                     effort=[0.0] * len(values))
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return msg


def _path(xs) -> Path:
    msg = Path()
    for x in xs:
        pose = PoseStamped()
        pose.pose.position.x = x
        msg.poses.append(pose)
    return msg


def _apex(z, xdot, sec=1) -> Odometry:
    msg = Odometry()
    msg.pose.pose.position.z, msg.twist.twist.linear.x = z, xdot
    msg.header.stamp.sec = sec
    return msg


_MAX_STAMP = dict(sec=2**31 - 1, nanosec=2**32 - 1)
REGRESSIONS = {
    # stamp nanosec >= 1e9: the answer's stamp overflowed int32 (struct.error)
    "leg_state_unnormalised_stamp": ("controller", topics.LEG_STATE, bytes(serialize_message(
        _joint_state(topics.STATE_JOINTS, (1.0, 0.1), **_MAX_STAMP)))),
    "touchdown_unnormalised_stamp": ("controller", topics.TOUCHDOWN, bytes(serialize_message(
        _joint_state(topics.STATE_JOINTS, (1.0, 0.1), **_MAX_STAMP)))),
    "plan_unnormalised_stamp": ("controller", topics.PLAN, _joint_state(
        topics.PLAN_FIELDS["MDSLIP"], (0.2, 0.0, 0.0), **_MAX_STAMP)),
    # encapsulation byte 0x11: KeyError in the decoder
    "leg_state_unknown_encapsulation": ("controller", topics.LIFTOFF, b"\x00\x11" + bytes(
        serialize_message(_joint_state(topics.STATE_JOINTS, (1.0, 0.1))))[2:]),
    # apex / target beyond the core's range: the core's ValueError escaped the callback
    "apex_beyond_the_core_range": ("planner", topics.APEX, _apex(1e5, 1e5)),
    "target_beyond_the_core_range": ("planner", topics.TARGET_APEX, _apex(1e300, 1.0)),
    # a profile with subnormal spacing: the plant's touchdown search wanted 23 GiB
    "profile_subnormal_spacing": ("simulator", topics.TERRAIN_PROFILE, _path((0.0, 5e-324))),
    # a stream whose layout describes 3 entries: was applied as one
    "stream_wrong_layout": ("streams", topics.HIP_EFFORT_COMMANDS, Float64MultiArray(
        data=[1.0], layout=MultiArrayLayout(dim=[MultiArrayDimension(size=3, stride=3)]))),
    # absurd finite commands (then one overflow of the ideal plant: NaN on every output)
    "stream_absurd_leg_actuator": ("streams", topics.LEG_ACTUATOR_COMMANDS, Float64MultiArray(
        data=[1.5416972152688544e138])),
    "stream_absurd_hip_position": ("streams", topics.HIP_POSITION_COMMANDS, Float64MultiArray(
        data=[-4.971062654943727e16])),
    "command_absurd_dr_act": ("simulator", topics.LEG_COMMAND, bytes(serialize_message(
        _joint_state(topics.COMMAND_JOINTS, (2.0, 0.1), sec=0)))),  # the awaited sample
    # garbage on the stack's plot listener: ValueError escaped (the stack died)
    "trail_garbage_touchdown": ("trail", topics.TOUCHDOWN, b"\x00\x01\x00\x00garbage"),
}


@pytest.mark.parametrize("case", sorted(REGRESSIONS))
def test_fuzz_finds_are_handled(ctx, case):
    name, topic, msg = REGRESSIONS[case]
    (target,) = [t for t in hostile.TARGETS if (t.node, t.topic) == (name, topic)]
    capture = hostile.Capture()
    with capture.installed(), hostile.fleet(ctx, (name,)) as nodes:
        res = hostile.Harness(capture).check(nodes[name], target, msg)
    if name != "trail":
        assert res.diagnostics  # the first rejection on a topic is reported at once
        assert all(s.name.endswith("/bad_input") for s in res.diagnostics), res.diagnostics


# -- through real DDS topics -----------------------------------------------------------------
class Peer(rclpy.node.Node):
    """Publishes raw bytes on the controller's leg-state topic and counts what comes back."""

    def __init__(self, context):
        super().__init__("fuzz_peer", context=context)
        self.pub = self.create_publisher(JointState, topics.LEG_STATE, topics.qos(topics.LEG_STATE))
        self.commands, self.reports = [], []
        self.create_subscription(JointState, topics.LEG_COMMAND, self.commands.append,
                                 topics.qos(topics.LEG_COMMAND))
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._diag,
                                 topics.qos(topics.DIAGNOSTICS))

    def _diag(self, msg):
        self.reports.extend(s for s in msg.status if s.name == "stance_controller/bad_input")


def test_hostile_leg_states_through_dds_get_an_answer_or_a_diagnostic(ctx, capfd):
    """Hostile bytes published on hopper/joint_states reach the controller through DDS: each
    gets a finite leg command or a bad_input diagnostic on /diagnostics (and a log line),
    and the peer receives exactly what the controller published for it."""
    from mdslip_ros.stance_controller_node import StanceController
    capture = hostile.Capture()
    with capture.installed():
        ctrl, peer = StanceController(context=ctx), Peer(ctx)
    ex = EventsExecutor(context=ctx)
    ex.add_node(ctrl)
    ex.add_node(peer)

    def published():  # (leg commands, bad_input reports) the controller published so far
        out = capture.outputs
        return (sum(o.topic == "/" + topics.LEG_COMMAND for o in out),
                sum(s.name == "stance_controller/bad_input" for o in out
                    if isinstance(o.msg, DiagnosticArray) for s in o.msg.status))

    def taken():  # every message the controller took: published something or counted
        return published(), ctrl.samples, hostile.suppressed(ctrl)
    try:
        assert spin_until(ex, lambda: peer.pub.get_subscription_count() > 0
                          and ctrl.pub.get_subscription_count() > 0, 60), "never matched"

        @settings(FUZZ, max_examples=30)
        @given(hostile_messages.raw_joint_states(topics.STATE_JOINTS, current=hostile._newer(ctrl)))
        def one_message(data):
            before, held = published(), taken()
            with capture.installed():
                peer.pub.publish(data)
                assert spin_until(ex, lambda: taken() != held and published() == (
                    len(peer.commands), len(peer.reports)), 30), \
                    f"published {published()}, received {len(peer.commands)}, " \
                    f"{len(peer.reports)} for {data!r}"
            commands, reports = (a - b for a, b in zip(published(), before, strict=True))
            throttled = hostile.suppressed(ctrl) > held[2]
            assert reports or throttled or not hostile._leg_bad(ctrl, data), \
                f"no diagnostic for {data!r}"
            assert not any(hostile.non_finite(c) for c in peer.commands)
            if reports and commands:  # a rejected sample answered: the safe command
                assert hostile.commands_safe(ctrl, peer.commands[-commands:])
        one_message()
    finally:
        ex.shutdown()
        ctrl.destroy_node()
        peer.destroy_node()
    assert peer.reports, "no hostile message was reported: the fuzz did not reach the node"
    assert "bad_input: rejected message on hopper/joint_states" in capfd.readouterr().err


def test_undeserializable_bytes_on_a_message_subscription_leave_the_node_running(ctx):
    """Bytes rclpy cannot turn into an Odometry, published on hopper/apex (a message, not a
    raw, subscription of the planner): the EventsExecutor drops them before any node code
    runs, and the next good apex still gets its plan."""
    from mdslip_ros.apex_planner_node import ApexPlanner
    planner = ApexPlanner(context=ctx)
    peer = rclpy.create_node("apex_peer", context=ctx)
    pub = peer.create_publisher(Odometry, topics.APEX, topics.qos(topics.APEX))
    plans = []
    peer.create_subscription(JointState, topics.PLAN, plans.append, topics.qos(topics.PLAN))
    ex = EventsExecutor(context=ctx)
    ex.add_node(planner)
    ex.add_node(peer)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0
                          and planner.pub.get_subscription_count() > 0, 60), "never matched"
        for garbage in (b"", b"\x00\x01\x00\x00garbage", b"\x00\x01\x00\x00" + b"\xff" * 400):
            pub.publish(garbage)
        good = cv.apex_msg(planner.target, 1_000_000, planner.p)
        pub.publish(good)
        assert spin_until(ex, lambda: plans, 60), f"no plan: {dict(planner.diag.counts)}"
        assert cv.from_stamp(plans[0].header.stamp) == 1_000_000 and len(plans) == 1
    finally:
        ex.shutdown()
        planner.destroy_node()
        peer.destroy_node()


def test_terrain_node_refuses_a_profile_too_long_for_its_spacing(ctx):
    """profile_length 1e6 m at 1e-4 m spacing (each within its range): 10^10 samples, an
    80 GB allocation in configure before; now refused with the reason."""
    from rclpy.parameter import Parameter

    from mdslip_ros.terrain_node import TerrainNode
    with pytest.raises(ValueError, match="at most 1000000"):
        TerrainNode(context=ctx, parameter_overrides=[
            Parameter("terrain_number", value=3), Parameter("profile_length", value=1e6),
            Parameter("profile_spacing", value=1e-4)])


def test_a_plant_overflow_is_a_fall_and_never_reaches_the_outputs(ctx):
    """An overflow of the ideal plant (found with stream commands the checks now refuse:
    theta -5e16 rad held, then dr_act 1.5e138 m) made every later sample, odometry and
    marker NaN.  Whatever drives the plant's state non-finite is now a fall (reported,
    reset) and nothing non-finite is published."""
    capture = hostile.Capture()
    with capture.installed(), hostile.fleet(ctx, ("streams",)) as nodes:
        sim = nodes["streams"]
        advance = sim.plant.advance

        def overflowing(t_end, cmd):  # the plant's state overflows on this step
            event = advance(t_end, cmd)
            sim.plant.body = (math.nan,) * 4
            return event
        sim.plant.advance = overflowing
        sim.step()
        sim.plant.advance = advance
        for _ in range(20):
            sim.step()
        bad = [f"{o.topic}{p}" for o in capture.outputs for p in hostile.non_finite(o.msg)]
        assert not bad, bad[:5]
        assert sim.diag.counts["fall"] == 1 and sim._plant_finite()
