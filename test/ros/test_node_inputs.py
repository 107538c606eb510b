"""Single nodes driven directly (a probe node, or the simulator's callbacks called with
the core law standing in for the controller): bad input never kills a node (it is
rejected, reported throttled, and a safe output held), samples are answered by their
stamps, the control delay acts."""
import math

import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.serialization import serialize_message as raw  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from mdslip_core import MDSLIP, Apex  # noqa: E402
from mdslip_core.plant import Phase  # noqa: E402
from mdslip_core.state import Command, PolarState  # noqa: E402
from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros import topics  # noqa: E402
from mdslip_ros.apex_planner_node import ApexPlanner  # noqa: E402
from mdslip_ros.simulator_node import Simulator  # noqa: E402
from mdslip_ros.stance_controller_node import StanceController  # noqa: E402

from .ros_procs import spin_until  # noqa: E402
from .test_ros_nodes import P  # noqa: E402


# -- bad input: the stance controller ------------------------------------------------------------
class Probe(Node):
    """Publishes leg states / events / plans and records the controller's answers."""

    def __init__(self, context):
        super().__init__("probe", context=context)
        self.got = []
        self.pubs = {t: self.create_publisher(topics.TYPES[t], t, topics.QOS[t])
                     for t in (topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF, topics.PLAN)}
        self.create_subscription(JointState, topics.LEG_COMMAND,
                                 lambda m: self.got.append(m), topics.COMMAND_QOS)


@pytest.fixture
def controller(ctx, request):
    # watchdog 0.5 s: long enough that a loaded machine's pause between two sends of a
    # test does not trip it (a tripped watchdog's safe command would be taken for the answer);
    # indirect parametrisation adds parameters: {"name": value}
    extra = [Parameter(k, value=v) for k, v in getattr(request, "param", {}).items()]
    ctrl = StanceController(context=ctx, parameter_overrides=[
        Parameter("watchdog_timeout", value=0.5), *extra])
    probe = Probe(ctx)
    ex = EventsExecutor(context=ctx)
    ex.add_node(ctrl)
    ex.add_node(probe)
    links = [*probe.pubs.values(), ctrl.pub]
    assert spin_until(ex, lambda: all(p.get_subscription_count() > 0 for p in links), 60), \
        "probe and controller never matched"

    def send(topic, msg, answers=1):
        """Publish ``msg``; the ``answers`` leg commands it gets (waited for, 60 s limit)."""
        n = len(probe.got)
        probe.pubs[topic].publish(msg)
        assert spin_until(ex, lambda: len(probe.got) >= n + answers, 60), \
            f"no answer on {topics.LEG_COMMAND} to {topic} ({len(probe.got) - n}/{answers})"
        return probe.got[n:]

    yield ctrl, send, ex
    ex.shutdown()
    ctrl.destroy_node()
    probe.destroy_node()


TD = PolarState(1.0, 0.25, -0.6, -1.1)


def leg(x, t_ns, force=0.0):
    return cv.leg_state_msg(x, force, 0.0, t_ns, P)


def command(msg):
    return cv.command_from_msg(msg, P)


def in_stance(send):
    """Touchdown then one good stance sample; returns dr_act of that sample's answer (the
    value the safe command holds: where the actuator is, not its touchdown value)."""
    law = MDSLIP(P.k, P.c).stance_law(TD)
    (ans,) = send(topics.TOUCHDOWN, leg(TD, 1_000_000))
    assert cv.from_stamp(ans.header.stamp) == 1_000_000
    dr_td = command(ans).dr_act
    assert dr_td == pytest.approx(float(law(0.0, TD.as_array())[0]), abs=1e-12)
    x = PolarState(0.99, 0.2, -0.5, -1.1)
    (ans,) = send(topics.LEG_STATE, leg(x, 2_000_000))
    t = cv.core(1e-3, "time", P)
    dr, tau = law(t, x.as_array())
    assert (command(ans).dr_act, command(ans).tau) == pytest.approx((dr, tau), abs=1e-9)
    assert command(ans).tau != 0.0
    return command(ans).dr_act


def _bad_leg_messages():
    good = leg(PolarState(0.98, 0.1, -0.3, -1.1), 3_000_000)
    nan = leg(PolarState(0.98, 0.1, -0.3, -1.1), 3_000_000)
    nan.velocity = [math.nan, 1.0]
    inf = leg(PolarState(0.98, 0.1, -0.3, -1.1), 3_000_000)
    inf.position = [math.inf, 0.1]
    short = leg(PolarState(0.98, 0.1, -0.3, -1.1), 3_000_000)
    short.effort, short.velocity = [1.0, 2.0], [1.0]
    names = leg(PolarState(0.98, 0.1, -0.3, -1.1), 3_000_000)
    names.name = ["knee", "hip"]
    return {"nan": nan, "inf": inf, "wrong_length": short, "unknown_joint": names}, good


@pytest.mark.parametrize("case", ["nan", "inf", "wrong_length", "unknown_joint"])
def test_controller_bad_leg_state_gives_safe_command(controller, case):
    """Rejected leg state in stance: tau = 0, dr_act held where it is (the last command)."""
    ctrl, send, _ = controller
    dr_now = in_stance(send)
    bad, good = _bad_leg_messages()
    (ans,) = send(topics.LEG_STATE, bad[case])
    cmd = command(ans)
    assert (cmd.tau, cmd.dr_act) == (0.0, pytest.approx(dr_now, abs=1e-12))
    assert ctrl.diag.counts["bad_input"] == 1
    (ans,) = send(topics.LEG_STATE, good)  # still alive and back to the law
    assert command(ans).tau != 0.0


def test_controller_answers_reordered_samples_by_their_stamps(controller):
    """A leg state stamped before the newest one is answered as what its stamp makes it:
    in the stance (after the touchdown) by the law at its own stance time, before the
    touchdown as flight.  Only an event of an earlier stance is dropped."""
    ctrl, send, ex = controller
    in_stance(send)
    law = MDSLIP(P.k, P.c).stance_law(TD)
    x = PolarState(0.99, 0.2, -0.5, -1.1)
    (ans,) = send(topics.LEG_STATE, leg(x, 1_500_000))  # older than the 2 ms sample
    assert cv.from_stamp(ans.header.stamp) == 1_500_000
    dr, tau = law(cv.core(0.5e-3, "time", P), x.as_array())
    assert (command(ans).dr_act, command(ans).tau) == pytest.approx((dr, tau), abs=1e-9)
    (ans,) = send(topics.LEG_STATE, leg(x, 500_000))  # before the touchdown: flight
    assert (command(ans).tau, command(ans).dr_act) == (0.0, 0.0)
    assert command(ans).theta == pytest.approx(ctrl.theta_td)
    send(topics.TOUCHDOWN, leg(TD, 900_000), answers=0)  # an older touchdown: dropped
    assert spin_until(ex, lambda: ctrl.diag.counts["bad_input"] == 1, 60)
    assert ctrl.t0_ns == 1_000_000


def test_late_touchdown_still_starts_its_stance(controller):
    """The test's own driver publishes a touchdown stamped with the true instant t0 but
    only after the stance samples t0 + 1..4 ms (a debounced contact estimator).  Those were
    answered as flight (what they were when they came); the touchdown starts the law from
    its own state at t0, and every later sample is answered by that law at stamp - t0 (a
    non-passive dr_act and tau, equal to the core law's)."""
    ctrl, send, _ = controller
    law = MDSLIP(P.k, P.c).stance_law(TD)
    t0 = 10_000_000
    xs = [PolarState(1.0 - 0.002 * i, 0.25 - 0.001 * i, -0.6, -1.1) for i in range(8)]
    for i in range(1, 5):
        (ans,) = send(topics.LEG_STATE, leg(xs[i], t0 + i * 1_000_000, force=50.0))
        assert command(ans).tau == 0.0  # flight answer: no touchdown yet
    (ans,) = send(topics.TOUCHDOWN, leg(TD, t0))  # 4 ms late in stamps
    assert cv.from_stamp(ans.header.stamp) == t0
    assert command(ans).dr_act == pytest.approx(float(law(0.0, TD.as_array())[0]), abs=1e-12)
    for i in range(5, 8):
        (ans,) = send(topics.LEG_STATE, leg(xs[i], t0 + i * 1_000_000, force=50.0))
        dr, tau = law(cv.core(i * 1e-3, "time", P), xs[i].as_array())
        assert (command(ans).dr_act, command(ans).tau) == pytest.approx((dr, tau), abs=1e-9)
        assert command(ans).tau != 0.0 and command(ans).dr_act != 0.0
    # a liftoff 3 ms late: the stance ends at its stamp; later samples are flight
    t_lo = t0 + 6_000_000
    send(topics.LIFTOFF, leg(xs[6], t_lo))
    (ans,) = send(topics.LEG_STATE, leg(xs[7], t0 + 9_000_000))
    assert (command(ans).tau, command(ans).dr_act) == (0.0, 0.0)
    (ans,) = send(topics.LEG_STATE, leg(xs[5], t0 + 5_500_000))  # reordered: in the stance
    assert command(ans).tau == pytest.approx(
        law(cv.core(5.5e-3, "time", P), xs[5].as_array())[1], abs=1e-9)
    assert "bad_input" not in ctrl.diag.counts


@pytest.mark.parametrize("controller", [{"flight_retract": 0.1}], indirect=True)
def test_flight_retract_shortens_the_leg_from_liftoff_to_the_plan(controller):
    """flight_retract 0.1 m (r0 = 1 m): the liftoff and every flight sample before the next
    plan (the apex) are answered with dr_act = -0.1, no torque and the hip at theta_td; the
    plan and the samples after it with dr_act = 0, the rest length the touchdown assumes."""
    ctrl, send, _ = controller
    in_stance(send)
    x = PolarState(1.0, -0.2, 0.5, -1.1)
    for topic, ns in ((topics.LIFTOFF, 3_000_000), (topics.LEG_STATE, 4_000_000)):
        (ans,) = send(topic, leg(x, ns))
        assert (command(ans).dr_act, command(ans).tau) == (pytest.approx(-0.1), 0.0)
        assert command(ans).theta == pytest.approx(ctrl.theta_td)
    (ans,) = send(topics.PLAN, cv.plan_msg("MDSLIP", 0.3, {"C0": 0.0, "C1": 0.0}, 5_000_000, P))
    assert (command(ans).dr_act, command(ans).theta) == (0.0, pytest.approx(0.3))
    (ans,) = send(topics.LEG_STATE, leg(x, 6_000_000))
    assert (command(ans).dr_act, command(ans).tau) == (0.0, 0.0)


def test_controller_bad_plan_keeps_previous(controller):
    ctrl, send, _ = controller
    (ans,) = send(topics.PLAN, cv.plan_msg("MDSLIP", 0.3, {"C0": 0.1, "C1": 0.0}, 10, P))
    assert command(ans).theta == pytest.approx(0.3)
    bad = cv.plan_msg("MDSLIP", 0.3, {"C0": 0.1, "C1": 0.0}, 20, P)
    bad.position = [math.nan, 0.0, 0.0]
    (ans,) = send(topics.PLAN, bad)
    assert command(ans).theta == pytest.approx(0.3) and command(ans).tau == 0.0
    assert ctrl.controls == {"C0": pytest.approx(0.1), "C1": 0.0}
    assert ctrl.diag.counts["bad_input"] == 1


def test_controller_watchdog(controller):
    """No leg state for longer than watchdog_timeout in stance: one safe command."""
    ctrl, send, ex = controller
    dr_now = in_stance(send)
    n = len(ctrl.sent)
    assert spin_until(ex, lambda: ctrl.diag.counts["watchdog"] >= 1, 60), "watchdog never tripped"
    assert ctrl.diag.counts["watchdog"] == 1 and len(ctrl.sent) == n + 1
    cmd = ctrl.sent[-1]
    assert (cmd.tau, cmd.dr_act) == (0.0, pytest.approx(dr_now, abs=1e-12))


# -- bad input: the simulator -----------------------------------------------------------------
def drive_to_stance(sim, ticks=5):
    """Answer the simulator's samples by direct callback calls (the core law standing in
    for the controller) until ``ticks`` stance samples have been answered."""
    m = MDSLIP(sim.p.k, sim.p.c)
    theta = m.symmetric_theta_td(sim.initial_apex())
    sim._start()
    sim._on_plan(cv.plan_msg("MDSLIP", theta, {"C0": 0.0, "C1": 0.0}, sim.awaiting[0], sim.p))
    law, n = None, 0
    while law is None or n < ticks:
        cmd = Command(0.0, 0.0, theta)
        if sim.plant.phase == Phase.STANCE:
            if law is None:
                law, t0 = m.stance_law(sim.plant.event_state), sim.plant.t
            dr, tau = law(sim.plant.t - t0, sim.plant.x)
            cmd, n = Command(float(dr), float(tau), theta), n + 1
        sim._on_command(raw(cv.command_msg(cmd, sim.awaiting[0], sim.p)))


@pytest.mark.parametrize("case", ["nan", "wrong_length", "unknown_joint"])
def test_simulator_bad_command_holds_actuators_safe(ctx, case):
    sim = Simulator(context=ctx, parameter_overrides=[Parameter("terrain_timeout", value=0.0)])
    try:
        drive_to_stance(sim)
        dr_now = sim.plant.cmd.dr_act  # the actuator is here: the safe command holds it
        assert sim.plant.cmd.tau != 0.0
        bad = cv.command_msg(Command(0.01, 0.2, 0.25), sim.awaiting[0], sim.p)
        if case == "nan":
            bad.effort = [0.0, math.nan]
        elif case == "wrong_length":
            bad.position = [0.01]
        else:
            bad.name = ["leg_actuator", "elbow"]
        tick = sim.tick
        sim._on_command(raw(bad))
        assert sim.tick == tick + 1  # the sample was answered (safely) and the plant advanced
        assert sim.plant.cmd.tau == 0.0 and sim.plant.cmd.dr_act == dr_now
        assert sim.diag.counts["bad_input"] == 1
    finally:
        sim.destroy_node()


def test_simulator_ignores_commands_for_other_samples(ctx):
    sim = Simulator(context=ctx, parameter_overrides=[Parameter("terrain_timeout", value=0.0)])
    try:
        drive_to_stance(sim)
        tick = sim.tick
        sim._on_command(raw(cv.command_msg(Command(0.0, 0.3, 0.2), sim.awaiting[0] - 1,
                                             sim.p)))
        assert sim.tick == tick and sim.diag.counts["stale_command"] == 1
    finally:
        sim.destroy_node()


def test_simulator_lockstep_timeout_holds_and_advances(ctx):
    sim = Simulator(context=ctx, parameter_overrides=[
        Parameter("terrain_timeout", value=0.0), Parameter("lockstep_timeout", value=0.02)])
    ex = EventsExecutor(context=ctx)
    ex.add_node(sim)
    try:  # nobody answers: the simulator must keep going on its own
        assert spin_until(ex, lambda: sim.tick >= 3, 60), f"stuck at tick {sim.tick}"
        assert sim.diag.counts["lockstep_timeout"] >= 3
    finally:
        ex.shutdown()
        sim.destroy_node()


# -- bad input: the planner, and parameter ranges ------------------------------------------------
def test_planner_rejects_unreachable_target(ctx):
    planner = ApexPlanner(context=ctx)
    try:
        old = planner.target
        far = cv.apex_msg(Apex(0.3, 1.0), 0, P)  # apex below the leg length: no gait
        planner._on_target(far)
        assert planner.target == old and planner.diag.counts["bad_input"] == 1
        res = planner.set_parameters([Parameter("target_z", value=0.3)])[0]
        assert not res.successful and "no periodic gait" in res.reason
        assert planner.target == old
        ok = planner.set_parameters([Parameter("target_z", value=1.25)])[0]
        assert ok.successful and planner.target.z == pytest.approx(1.25)
    finally:
        planner.destroy_node()


def test_planner_rejects_bad_and_old_apexes(ctx):
    planner = ApexPlanner(context=ctx)
    try:
        planner._on_apex(cv.apex_msg(Apex(1.2, 1.0), 5_000, P))
        assert len(planner.plans) == 1
        nan = cv.apex_msg(Apex(1.2, 1.0), 6_000, P)
        nan.twist.twist.linear.x = math.nan
        planner._on_apex(nan)
        planner._on_apex(cv.apex_msg(Apex(1.2, 1.0), 4_000, P))  # out of order
        assert len(planner.plans) == 1 and planner.diag.counts["bad_input"] == 2
    finally:
        planner.destroy_node()


def test_parameter_ranges_refused_at_startup_and_on_set(ctx):
    with pytest.raises(InvalidParameterValueException, match="Min: 1.0"):
        Simulator(context=ctx, parameter_overrides=[Parameter("control_rate", value=-5.0)])
    with pytest.raises(ValueError, match="one of"):
        StanceController(context=ctx, parameter_overrides=[Parameter("model", value="FOO")])
    sim = Simulator("sim2", context=ctx)
    try:
        res = sim.set_parameters([Parameter("lockstep_timeout", value=1e4)])[0]
        assert not res.successful and "Max: 600.0" in res.reason
        assert not sim.set_parameters([Parameter("mass", value=3.0)])[0].successful  # read-only
    finally:
        sim.destroy_node()


def test_a_bad_input_flood_is_throttled_and_every_sample_answered(ctx, capfd):
    """Every other leg state of a 400-sample burst is bad (NaN): each of the 400 gets its
    answer (the bad ones the safe command), every rejection is counted, but within one
    diagnostic period only the first is logged and published; the heartbeat then reports
    the rest in one summary (counts, not one line per message)."""
    from diagnostic_msgs.msg import DiagnosticArray
    ctrl = StanceController(context=ctx, parameter_overrides=[
        Parameter("diagnostic_period", value=60.0), Parameter("watchdog_timeout", value=60.0)])
    probe = Probe(ctx)
    reports = []
    probe.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, lambda m: reports.extend(
        s for s in m.status if s.name == "stance_controller/bad_input"),
        topics.qos(topics.DIAGNOSTICS))
    ex = EventsExecutor(context=ctx)
    ex.add_node(ctrl)
    ex.add_node(probe)
    n = 400
    try:
        assert spin_until(ex, lambda: probe.pubs[topics.LEG_STATE].get_subscription_count()
                          and ctrl.pub.get_subscription_count()
                          and ctrl.diag.pub.get_subscription_count(), 60)
        for i in range(n):
            msg = leg(PolarState(1.0, 0.2, -0.5, -1.1), (i + 1) * 1_000_000)
            if i % 2:
                msg.velocity = [math.nan, 1.0]
            probe.pubs[topics.LEG_STATE].publish(msg)
            if i % 20 == 19:  # bursts within the topics' history depth (50)
                assert spin_until(ex, lambda i=i: len(probe.got) > i, 60), len(probe.got)
        assert spin_until(ex, lambda: len(probe.got) >= n and reports, 120), len(probe.got)
        assert len(probe.got) == n  # every sample answered
        assert ctrl.diag.counts["bad_input"] == n // 2
        assert len(reports) == 1 and sum(ctrl.diag.suppressed.values()) == n // 2 - 1
        ctrl.diag.heartbeat()  # the period's end: one summary with the count
        assert spin_until(ex, lambda: len(reports) == 2, 60)
    finally:
        ex.shutdown()
        ctrl.destroy_node()
        probe.destroy_node()
    values = {v.key: v.value for v in reports[1].values}
    assert values["suppressed"] == str(n // 2 - 1)
    bad = [command(m) for m in probe.got[1::2]]
    assert all(c.tau == 0.0 for c in bad)
    assert capfd.readouterr().err.count("bad_input: rejected message") == 1


def test_simulator_control_delay_applies_old_commands(ctx):
    """control_delay = 2: the command answering sample k acts from sample k + 2."""
    sim = Simulator(context=ctx, parameter_overrides=[
        Parameter("terrain_timeout", value=0.0), Parameter("control_delay", value=2)])
    try:
        drive_to_stance(sim)
        sent = [Command(0.001 * i, 0.01 * i, 0.25) for i in range(1, 5)]
        applied = []
        for cmd in sent:
            sim._on_command(raw(cv.command_msg(cmd, sim.awaiting[0], sim.p)))
            applied.append(sim.plant.cmd)
        assert applied[2].tau == pytest.approx(sent[0].tau, abs=1e-12)
        assert applied[3].dr_act == pytest.approx(sent[1].dr_act, abs=1e-12)
    finally:
        sim.destroy_node()
