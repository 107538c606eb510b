"""Managed nodes: configure builds the model and the law, activate starts answering,
deactivate sends the safe command; ``autostart`` (default true) keeps ``ros2 run`` one
command.  Transitions go through the standard lifecycle services, as launch_ros and
``ros2 lifecycle`` drive them."""
import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from mdslip_core.state import PolarState  # noqa: E402
from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros import topics  # noqa: E402
from mdslip_ros.apex_planner_node import ApexPlanner  # noqa: E402
from mdslip_ros.simulator_node import Simulator  # noqa: E402
from mdslip_ros.stance_controller_node import StanceController  # noqa: E402

from .ros_procs import Proc, executable, ros_context, spin_until  # noqa: E402
from .test_node_inputs import leg  # noqa: E402
from .test_ros_nodes import P  # noqa: E402

NO_AUTOSTART = [Parameter("autostart", value=False)]


@pytest.fixture
def graph():
    with ros_context() as (ctx, executor):
        probe = Node("lifecycle_probe", context=ctx)
        executor.add_node(probe)
        nodes = []

        def add(node):
            nodes.append(node)
            executor.add_node(node)
            return node
        yield ctx, executor, probe, add
        for n in nodes:
            n.destroy_node()
        probe.destroy_node()


def call(executor, probe, service, srv_type, request):
    cli = probe.create_client(srv_type, service)
    assert spin_until(executor, cli.service_is_ready, 60), f"{service} never appeared"
    futures = []  # a request sent just after discovery can be lost: resend, take the first
    for _ in range(6):  # answer (a repeated transition is refused and changes nothing)
        futures.append(cli.call_async(request))
        if spin_until(executor, lambda: any(f.done() for f in futures), 10):
            break
    done = [f for f in futures if f.done()]
    assert done, f"{service} never answered"
    probe.destroy_client(cli)
    return done[0].result()


def transition(executor, probe, node_name, transition_id) -> bool:
    req = ChangeState.Request()
    req.transition.id = transition_id
    return call(executor, probe, f"/{node_name}/change_state", ChangeState, req).success


def state(executor, probe, node_name) -> str:
    return call(executor, probe, f"/{node_name}/get_state", GetState,
                GetState.Request()).current_state.label


def test_managed_controller(graph):
    ctx, ex, probe, add = graph
    ctrl = add(StanceController(context=ctx, parameter_overrides=NO_AUTOSTART))
    got = []
    probe.create_subscription(JointState, topics.LEG_COMMAND, got.append,
                              topics.qos(topics.LEG_COMMAND))
    pub = probe.create_publisher(JointState, topics.LEG_STATE, topics.qos(topics.LEG_STATE))
    td = probe.create_publisher(JointState, topics.TOUCHDOWN, topics.qos(topics.TOUCHDOWN))
    assert state(ex, probe, "stance_controller") == "unconfigured"
    assert not hasattr(ctrl, "model")  # nothing built before configure
    assert pub.get_subscription_count() == 0

    assert transition(ex, probe, "stance_controller", Transition.TRANSITION_CONFIGURE)
    assert state(ex, probe, "stance_controller") == "inactive"
    assert ctrl.model is not None and ctrl.model_name == "MDSLIP"
    assert spin_until(ex, lambda: pub.get_subscription_count() and td.get_subscription_count()
                      and ctrl.pub.get_subscription_count(), 60)
    pub.publish(leg(PolarState(1.0, 0.2, 0.0, 0.0), 1_000))  # inactive: no answer
    ex.spin_once(timeout_sec=0.2)
    assert ctrl.samples == 0

    assert transition(ex, probe, "stance_controller", Transition.TRANSITION_ACTIVATE)
    td.publish(leg(PolarState(1.0, 0.25, -0.6, -1.1), 2_000))
    assert spin_until(ex, lambda: len(got) >= 1, 60), "active controller never answered"
    assert ctrl.in_stance and cv.command_from_msg(got[-1], P).dr_act == ctrl.last_dr
    pub.publish(leg(PolarState(0.99, 0.2, -0.5, -1.1), 3_000))
    assert spin_until(ex, lambda: len(got) >= 2, 60)
    assert cv.command_from_msg(got[-1], P).tau != 0.0
    dr_now = cv.command_from_msg(got[-1], P).dr_act

    assert transition(ex, probe, "stance_controller", Transition.TRANSITION_DEACTIVATE)
    assert spin_until(ex, lambda: len(got) >= 3, 60), "no safe command on deactivate"
    safe = cv.command_from_msg(got[-1], P)
    assert cv.from_stamp(got[-1].header.stamp) == 3_000
    assert (safe.tau, safe.dr_act) == (0.0, pytest.approx(dr_now, abs=1e-12))  # held
    assert safe.theta == pytest.approx(0.2)  # the measured angle, not the touchdown 0.25
    pub.publish(leg(PolarState(0.98, 0.15, -0.4, -1.1), 4_000))
    ex.spin_once(timeout_sec=0.2)
    assert len(got) == 3  # inactive again: no answers

    assert transition(ex, probe, "stance_controller", Transition.TRANSITION_CLEANUP)
    assert state(ex, probe, "stance_controller") == "unconfigured"
    assert pub.get_subscription_count() == 0 or spin_until(
        ex, lambda: pub.get_subscription_count() == 0, 60)


def test_managed_planner_refuses_a_bad_configuration(graph):
    ctx, ex, probe, add = graph
    planner = add(ApexPlanner(context=ctx, parameter_overrides=[
        *NO_AUTOSTART, Parameter("target_z", value=0.3)]))  # no gait below the leg length
    assert not transition(ex, probe, "apex_planner", Transition.TRANSITION_CONFIGURE)
    assert state(ex, probe, "apex_planner") == "unconfigured"
    assert "no periodic gait" in planner.config_error
    assert planner.diag.counts["lifecycle"] == 1
    # with autostart the same refusal is an exception (exit status 1 from the executable)
    with pytest.raises(ValueError, match="no periodic gait"):
        ApexPlanner("apex_planner_2", context=ctx, parameter_overrides=[
            Parameter("target_z", value=0.3)])


def test_managed_simulator_waits_until_active(graph):
    ctx, ex, probe, add = graph
    sim = add(Simulator(context=ctx, parameter_overrides=[
        *NO_AUTOSTART, Parameter("terrain_timeout", value=0.0),
        Parameter("lockstep_timeout", value=0.01)]))
    assert transition(ex, probe, "simulator", Transition.TRANSITION_CONFIGURE)
    ex.spin_once(timeout_sec=0.2)
    assert not sim.started and sim.tick == 0  # inactive: the plant stands still
    assert transition(ex, probe, "simulator", Transition.TRANSITION_ACTIVATE)
    assert spin_until(ex, lambda: sim.tick >= 3, 60), "active simulator never stepped"
    assert transition(ex, probe, "simulator", Transition.TRANSITION_DEACTIVATE)
    tick = sim.tick
    for _ in range(10):
        ex.spin_once(timeout_sec=0.02)
    assert sim.tick == tick  # deactivated: no steps, the safe command held
    assert sim.cmd.tau == 0.0 and sim.diag.counts["safe_command"] == 1


def test_autostart_false_executable_waits_unconfigured(tmp_path):
    """``stance_controller --ros-args -p autostart:=false`` starts, stays unconfigured and
    can be configured from outside (as launch_ros does)."""
    with ros_context() as (ctx, executor):
        probe = Node("autostart_probe", context=ctx)
        executor.add_node(probe)
        proc = Proc([executable("stance_controller"), "--ros-args", "-p", "autostart:=false"],
                    tmp_path / "log")
        try:
            assert state(executor, probe, "stance_controller") == "unconfigured", proc.output()
            assert transition(executor, probe, "stance_controller",
                              Transition.TRANSITION_CONFIGURE)
            assert transition(executor, probe, "stance_controller",
                              Transition.TRANSITION_ACTIVATE)
            assert state(executor, probe, "stance_controller") == "active"
            assert proc.alive()
        finally:
            assert proc.stop() == 0, proc.output()
            probe.destroy_node()


@pytest.mark.parametrize("label, transition_id", [
    ("configure", Transition.TRANSITION_CONFIGURE),
    ("activate", Transition.TRANSITION_ACTIVATE),
    ("cleanup", Transition.TRANSITION_CLEANUP)])
def test_invalid_transition_answers_false_and_the_node_lives_on(tmp_path, label,
                                                                transition_id):
    """As rclcpp: a transition the current state does not offer (here sent, as a lifecycle
    manager would, to an autostarted controller in another process) answers
    ``success=false``; the node stays active, keeps its services and exits cleanly later."""
    with ros_context() as (ctx, executor):
        probe = Node("invalid_transition_probe", context=ctx)
        executor.add_node(probe)
        proc = Proc([executable("stance_controller")], tmp_path / "log")
        try:
            assert state(executor, probe, "stance_controller") == "active", proc.output()
            assert transition(executor, probe, "stance_controller", transition_id) is False
            assert proc.alive(), proc.output()
            assert state(executor, probe, "stance_controller") == "active"
            # a valid transition still works afterwards
            assert transition(executor, probe, "stance_controller",
                              Transition.TRANSITION_DEACTIVATE)
            assert state(executor, probe, "stance_controller") == "inactive"
        finally:
            assert proc.stop() == 0, proc.output()
            probe.destroy_node()
    assert "not available in state 'active'" in proc.output()


@pytest.mark.parametrize("exe", ["stance_controller", "command_guard", "simulator"])
def test_sigint_shuts_down_cleanly(tmp_path, exe):
    """Ctrl-C on a running node executable: exit status 0, no FATAL line, no "context is
    invalid" (rclpy's handler used to raise KeyboardInterrupt inside a timer callback)."""
    with ros_context() as (ctx, executor):
        probe = Node("sigint_probe", context=ctx)
        executor.add_node(probe)
        proc = Proc([executable(exe)], tmp_path / "log")
        try:
            assert state(executor, probe, exe) == "active", proc.output()
            # a few heartbeat-free spins: timers (watchdog, guard check, lockstep) are running
            spin_until(executor, lambda: False, 0.5)
        finally:
            code = proc.stop()
            probe.destroy_node()
    out = proc.output()
    assert code == 0, out
    assert "FATAL" not in out and "context is invalid" not in out, out
