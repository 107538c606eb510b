"""command_guard with stock ForwardCommandController semantics (the last value is held
forever), tested with a driver of the test's own: a small rclpy node that holds the last
value of each forward command stream, publishes its own spring-leg state and events, and
never times anything out.  The controller and the guard run as separate processes; the
controller is SIGKILLed mid-stance and the driver's held values must become the safe
command (tau = 0, dr_act and hip angle held where they were).  Waits are on conditions.
"""
import math
import signal

import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.clock import Clock, ClockType  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Bool, Float64MultiArray  # noqa: E402

from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros import topics  # noqa: E402
from mdslip_ros.command_guard_node import CommandGuard  # noqa: E402
from mdslip_ros.diagnostics import ERROR, OK  # noqa: E402
from mdslip_ros.stance_controller_node import StanceController  # noqa: E402

from .ros_procs import Proc, executable, processes, ros_context, spin_until  # noqa: E402

WAIT = 120.0  # generous: a condition deadline, never a measured duration
STREAMS = (topics.LEG_ACTUATOR_COMMANDS, topics.HIP_POSITION_COMMANDS,
           topics.HIP_EFFORT_COMMANDS)


def leg_state(ns, theta, r=0.95, rdot=-1.0, thetadot=-2.0) -> JointState:
    """The driver's leg state (SI) stamped ``ns``: a compressing leg sweeping back."""
    msg = JointState(name=list(topics.STATE_JOINTS), position=[r, theta],
                     velocity=[rdot, thetadot], effort=[100.0, 0.0])
    msg.header.stamp = cv.to_stamp(ns)
    return msg


class HoldingDriver(Node):
    """A stock-ros2_control-like driver: ``held[stream]`` is the last value received (held
    forever, no timeout).  ``stance()`` makes it publish a stance: a touchdown, then leg
    states of a compressing leg at ``rate`` Hz (steady timer), stamped on its own clock."""

    def __init__(self, context, rate=200.0):
        super().__init__("holding_driver", context=context)
        self.held = {}
        self.received = {t: 0 for t in STREAMS}
        for t in STREAMS:
            self.create_subscription(Float64MultiArray, t, lambda m, t=t: self._hold(t, m),
                                     topics.qos(t))
        self.pubs = {t: self.create_publisher(JointState, t, topics.qos(t))
                     for t in (topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF)}
        self.estop = self.create_publisher(Bool, topics.ESTOP, topics.volatile(topics.ESTOP))
        self.reports = []  # (status name, level, message) of /diagnostics events
        self.create_subscription(
            DiagnosticArray, topics.DIAGNOSTICS, lambda m: self.reports.extend(
                (st.name, st.level, st.message) for st in m.status),
            topics.qos(topics.DIAGNOSTICS))
        self.ns, self.dt_ns, self.theta = 10**9, int(1e9 / rate), 0.45
        self.in_stance = False
        self.create_timer(1.0 / rate, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _hold(self, topic, msg):
        self.held[topic] = float(msg.data[0])
        self.received[topic] += 1

    def touchdown(self, late_ns=4_000_000):
        """Enter stance now; the touchdown event, stamped with the true instant (the next
        sample's stamp), is published ``late_ns`` (in stamps) after it, as a debounced
        contact estimator would."""
        self.in_stance, self.td = True, (self.ns + self.dt_ns, self.theta)
        self.td_sent, self.late_ns = False, late_ns

    def _tick(self):
        self.ns += self.dt_ns
        if self.in_stance:  # the leg sweeps back slowly
            self.theta -= 0.002
        self.pubs[topics.LEG_STATE].publish(leg_state(self.ns, self.theta))
        if self.in_stance and not self.td_sent and self.ns >= self.td[0] + self.late_ns:
            self.td_sent = True
            self.pubs[topics.TOUCHDOWN].publish(leg_state(self.td[0], self.td[1], r=1.0))


def _spin(ctx, *nodes):
    from rclpy.experimental import EventsExecutor
    ex = EventsExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    return ex


@pytest.mark.slow  # subprocesses
@pytest.mark.parametrize("fault", ["sigkill", "hang"])
def test_guard_takes_over_when_the_controller_is_sigkilled(tmp_path, fault):
    """Controller and guard in their own processes, the test's driver holding the last
    stream values forever: after SIGKILL of the controller mid-stance (or SIGSTOP: a hang),
    the driver holds the safe command (hip effort 0, dr_act and hip position at their last
    values).  A hung controller that comes back (SIGCONT) is forwarded again once its
    answers are fresh (its backlog of stale answers is not)."""
    with processes() as procs, ros_context() as (ctx, _):
        driver = HoldingDriver(ctx)
        ex = _spin(ctx, driver)
        ctrl = Proc([executable("stance_controller"), "--ros-args", "-p", "use_sim_time:=false"],
                    tmp_path / "controller.log")
        # 0.5 s: no spurious take-over when a loaded machine delays the controller (the
        # take-over after the fault is waited for, never timed)
        guard = Proc([executable("command_guard"), "--ros-args", "-p", "command_timeout:=0.5"],
                     tmp_path / "guard.log")
        procs += [ctrl, guard]
        # flight: the guard forwards the controller's flight command (theta_td, no torque)
        assert spin_until(ex, lambda: all(driver.received[t] > 5 for t in STREAMS), WAIT), (
            ctrl.output(), guard.output())
        assert driver.held[topics.HIP_EFFORT_COMMANDS] == 0.0
        assert driver.held[topics.HIP_POSITION_COMMANDS] == pytest.approx(0.25)  # default
        driver.touchdown()  # published 4 ms (in stamps; the next 5 ms sample) late
        # stance: the law (started from the late touchdown) puts torque on the effort stream
        assert spin_until(ex, lambda: driver.held[topics.HIP_EFFORT_COMMANDS] != 0.0, WAIT), (
            ctrl.output(), guard.output())
        n = driver.received[topics.HIP_EFFORT_COMMANDS]
        assert spin_until(ex, lambda: driver.received[topics.HIP_EFFORT_COMMANDS] > n + 10,
                          WAIT)
        if fault == "sigkill":
            ctrl.kill()
        else:
            ctrl.popen.send_signal(signal.SIGSTOP)
        before = dict(driver.held)

        def safe():
            return (driver.held[topics.HIP_EFFORT_COMMANDS] == 0.0
                    and driver.held[topics.LEG_ACTUATOR_COMMANDS] != 0.0)
        assert spin_until(ex, safe, WAIT), (driver.held, guard.output())
        held = dict(driver.held)
        # held where they were: dr_act the last forwarded value (the law's, not 0 and not a
        # touchdown value), the hip at the angle the driver measured at the take-over
        assert held[topics.LEG_ACTUATOR_COMMANDS] == pytest.approx(
            before[topics.LEG_ACTUATOR_COMMANDS], abs=0.02)
        assert abs(held[topics.HIP_POSITION_COMMANDS] - driver.theta) < 0.2
        assert held[topics.HIP_POSITION_COMMANDS] < 0.45  # not the touchdown angle
        assert guard.alive()
        assert spin_until(ex, lambda: any(  # the take-over is reported, as an ERROR
            n == "command_guard/command_timeout" and lvl == ERROR
            for n, lvl, _ in driver.reports), WAIT), driver.reports
        if fault == "hang":
            ctrl.popen.send_signal(signal.SIGCONT)
            assert spin_until(ex, lambda: any(  # forwarding again
                n == "command_guard/command_timeout" and lvl == OK
                for n, lvl, _ in driver.reports), WAIT), driver.reports
            assert spin_until(ex, lambda: driver.held[topics.HIP_EFFORT_COMMANDS] != 0.0,
                              WAIT), driver.held  # the law's torque again (still in stance)
        ex.shutdown()
        driver.destroy_node()


def test_guard_forwards_per_hip_mode_and_holds_on_estop(ctx):
    """In process: the guard forwards each stamped command to the streams of its
    hip_mode (SI values unchanged); a volatile e-stop press gives the safe command."""
    guard = CommandGuard(context=ctx, parameter_overrides=[Parameter("hip_mode",
                                                                     value="position")])
    ctrl = StanceController(context=ctx)
    probe = Node("stream_probe", context=ctx)
    got = {t: [] for t in STREAMS}
    for t in STREAMS:
        probe.create_subscription(Float64MultiArray, t, got[t].append, topics.qos(t))
    wire = []  # the stream bytes as a driver takes them
    probe.create_subscription(Float64MultiArray, topics.LEG_ACTUATOR_COMMANDS, wire.append,
                              topics.qos(topics.LEG_ACTUATOR_COMMANDS), raw=True)
    estop = probe.create_publisher(Bool, topics.ESTOP, topics.volatile(topics.ESTOP))
    ex = _spin(ctx, guard, ctrl, probe)
    try:
        assert spin_until(ex, lambda: guard.streams[topics.LEG_ACTUATOR_COMMANDS]
                          .get_subscription_count() >= 2 and ctrl.pub.get_subscription_count()
                          > 0, WAIT)  # both probe subscriptions matched: the same messages
        from mdslip_core.state import Command
        ctrl.send(Command(0.01, 2.0, 0.3), 7)
        assert spin_until(ex, lambda: got[topics.LEG_ACTUATOR_COMMANDS], WAIT)
        assert spin_until(ex, lambda: got[topics.HIP_POSITION_COMMANDS], WAIT)
        dr = cv.stream_values(Command(0.01, 2.0, 0.3), ctrl.p)[topics.LEG_ACTUATOR_COMMANDS]
        assert got[topics.LEG_ACTUATOR_COMMANDS][0].data[0] == pytest.approx(dr, abs=1e-12)
        assert got[topics.HIP_POSITION_COMMANDS][0].data[0] == pytest.approx(0.3, abs=1e-12)
        assert spin_until(ex, lambda: estop.get_subscription_count() >= 2, WAIT)
        estop.publish(Bool(data=True))  # VOLATILE publisher: reaches guard and controller
        assert spin_until(ex, lambda: guard.estop and ctrl.estop, WAIT)
        assert guard.guarding is not None and guard.held[2] == 0.0
        assert math.isclose(guard.held[0], dr)
        assert "incompatible_qos" not in guard.diag.counts | ctrl.diag.counts
    finally:
        ex.shutdown()
        for n in (guard, ctrl, probe):
            n.destroy_node()
    assert not got[topics.HIP_EFFORT_COMMANDS]  # hip_mode position: no effort stream
    from mdslip_ros.bag import jazzy_typestore  # an independent deserializer of the bytes
    store = jazzy_typestore()
    assert wire and [list(store.deserialize_cdr(b, "std_msgs/msg/Float64MultiArray").data)
                     for b in wire] == [list(m.data) for m in got[topics.LEG_ACTUATOR_COMMANDS]]


def test_effort_only_hip_is_refused_at_configure(ctx):
    with pytest.raises(ValueError, match="hip_mode 'effort' is refused"):
        StanceController(context=ctx, parameter_overrides=[Parameter("hip_mode",
                                                                     value="effort")])


def _guard_and_listener(ctx, **params):
    """A guard with ``params`` and a node subscribed to its streams (someone to guard),
    spinning, once the guard sees the subscriber: (guard, listener, executor)."""
    guard = CommandGuard(context=ctx, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])
    listener = Node("stream_listener", context=ctx)
    for t in STREAMS[:2]:
        listener.create_subscription(Float64MultiArray, t, lambda m: None, topics.qos(t))
    ex = _spin(ctx, guard, listener)
    assert spin_until(ex, lambda: guard.streams[topics.LEG_ACTUATOR_COMMANDS]
                      .get_subscription_count() > 0, WAIT)
    return guard, listener, ex


def test_guard_takes_over_when_commands_lag_the_leg_states(ctx):
    """Lost commands while the driver runs: the leg states' stamps move on past the newest
    command's stamp by more than command_timeout, so the guard takes over although its
    steady-clock timeout has not run out; a command older than that is not forwarded, a
    fresh one resumes.  (Callbacks called directly: no timing involved.)"""
    from rclpy.serialization import serialize_message
    guard, driver, ex = _guard_and_listener(ctx, command_timeout=30.0)
    try:
        def command(ns, dr, theta, tau):
            msg = JointState(name=list(topics.COMMAND_JOINTS), position=[dr, theta],
                             effort=[0.0, tau])
            msg.header.stamp = cv.to_stamp(ns)
            return serialize_message(msg)

        def state(ns, theta):
            return serialize_message(leg_state(ns, theta))
        s = 10**9
        guard._on_command(command(1 * s, -0.02, 0.3, 5.0))
        assert guard.held == (-0.02, 0.3, 5.0) and guard.guarding is None
        guard._on_state(state(2 * s, 0.28))
        guard._check()
        assert guard.guarding is None  # 1 s behind: within command_timeout (30 s)
        guard._on_state(state(32 * s, 0.27))
        guard._check()
        assert guard.guarding is not None and guard.held == (-0.02, 0.27, 0.0)
        guard._on_command(command(1_500_000_000, -0.03, 0.3, 4.0))  # stale: not forwarded
        assert guard.held == (-0.02, 0.27, 0.0)
        guard._on_command(command(32 * s, -0.03, 0.27, 4.0))  # fresh: forwarding again
        assert guard.guarding is None and guard.held == (-0.03, 0.27, 4.0)
        assert guard.diag.counts["command_timeout"] == 2  # the take-over, then OK
    finally:
        ex.shutdown()
        guard.destroy_node()
        driver.destroy_node()


@pytest.mark.parametrize("sim_time", [False, True])
def test_steady_clock_rule_guards_robot_time_only(ctx, sim_time):
    """A command that is old on the steady clock means a dead controller on a robot (take
    over), but not under ``use_sim_time``: a lockstep plant waits for its answers and a
    loaded machine must not read as a fault (only the stamp rule, in sim time, applies).
    The steady age is set, not waited for; callbacks called directly."""
    import time

    from rclpy.serialization import serialize_message
    guard, driver, ex = _guard_and_listener(ctx, command_timeout=0.05, use_sim_time=sim_time)
    try:
        msg = JointState(name=list(topics.COMMAND_JOINTS), position=[-0.02, 0.3],
                         effort=[0.0, 5.0])
        msg.header.stamp = cv.to_stamp(10**9)
        guard._on_command(serialize_message(msg))
        guard._on_state(serialize_message(leg_state(10**9 + 10**6, 0.29)))
        guard.last_rx = time.monotonic() - 10.0  # the controller silent for 10 s of wall time
        guard._check()
        assert (guard.guarding is None) == sim_time
        guard._on_state(serialize_message(leg_state(10**9 + 60 * 10**6, 0.28)))  # 60 ms on
        guard._check()
        assert guard.guarding is not None  # the stamp rule holds in either time base
    finally:
        ex.shutdown()
        guard.destroy_node()
        driver.destroy_node()


def test_answer_to_a_late_event_is_forwarded(ctx):
    """The controller answers a late touchdown (stamped before samples it already answered)
    with the first stance command: the guard forwards it in arrival order (a counting
    lockstep driver waits for it), while a command older than command_timeout is not."""
    from rclpy.serialization import serialize_message
    guard, listener, ex = _guard_and_listener(ctx, command_timeout=0.05)
    try:
        def command(ns, tau):
            msg = JointState(name=list(topics.COMMAND_JOINTS), position=[-0.01, 0.3],
                             effort=[0.0, tau])
            msg.header.stamp = cv.to_stamp(ns)
            return serialize_message(msg)
        ms = 10**6
        guard._on_state(serialize_message(leg_state(1010 * ms, 0.3)))
        guard._on_command(command(1010 * ms, 0.0))   # the last flight answer
        guard._on_command(command(1006 * ms, 7.5))   # the late touchdown's answer
        assert guard.held == (-0.01, 0.3, 7.5) and guard.cmd_ns == 1010 * ms
        guard._on_command(command(900 * ms, 9.0))    # 110 ms behind the leg state: dropped
        assert guard.held == (-0.01, 0.3, 7.5)
    finally:
        ex.shutdown()
        guard.destroy_node()
        listener.destroy_node()


def test_stream_writer_bytes_are_rclpys():
    """The guard's stream bytes equal rclpy's serialization of ``stream_msg(value)``, and an
    independent deserializer (rosbags' typestore) reads the value back."""
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_typestore

    from mdslip_ros.float64_array import StreamWriter
    store = get_typestore(Stores.ROS2_JAZZY)
    writer = StreamWriter()
    for v in (0.0, -0.0, 0.25, -3.75e-5, 1e-310, 150.0, -math.pi, 1.7976931348623157e308):
        raw = writer.encode(v)
        assert raw == bytes(serialize_message(cv.stream_msg(v)))
        msg = store.deserialize_cdr(raw, "std_msgs/msg/Float64MultiArray")
        assert list(msg.data) == [v] and [d.size for d in msg.layout.dim] == [1]
