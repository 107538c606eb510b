"""Safety: command_timeout (lockstep and real time), the e-stop, the per-node heartbeat.

A controller that stops answering in the middle of a stance must be replaced by the safe
command (tau = 0, dr_act held where it is) within one ``command_timeout`` of
sim time after the last command; the e-stop puts the controller and the simulator in
that safe state until it is released; every node's heartbeat goes out on a steady period,
so a silent node shows as stale.  Checks are on stamps (sim time) and counts, never on
wall-clock durations.
"""
import math

import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Bool  # noqa: E402

from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros import topics  # noqa: E402
from mdslip_ros.diagnostics import stale  # noqa: E402
from mdslip_ros.stack import Stack  # noqa: E402

from .test_ros_nodes import P, robot, stack_params  # noqa: E402


class Watch(Node):
    """Records every leg state (stamp, names, position, velocity, effort), every leg command,
    and /diagnostics; ``on_state(watch, sample)`` is called for each leg state."""

    def __init__(self, context, on_state=None):
        super().__init__("watch", context=context)
        self.states, self.commands, self.diag, self.on_state = [], [], [], on_state
        self.seen = {}  # heartbeat name -> number received
        self.order = []  # heartbeat names in arrival order
        for topic in (topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF):
            self.create_subscription(topics.TYPES[topic], topic, self._state,
                                     topics.qos(topic), raw=True)
        self.create_subscription(topics.TYPES[topics.LEG_COMMAND], topics.LEG_COMMAND,
                                 lambda raw: self.commands.append(cv.decode_joint_state(raw)),
                                 topics.qos(topics.LEG_COMMAND), raw=True)
        self.create_subscription(topics.TYPES[topics.DIAGNOSTICS], topics.DIAGNOSTICS,
                                 self._diag, topics.qos(topics.DIAGNOSTICS))
        self.estop = self.create_publisher(Bool, topics.ESTOP, topics.qos(topics.ESTOP))

    def _state(self, raw):
        sample = cv.decode_joint_state(raw)
        self.states.append(sample)
        if self.on_state:
            self.on_state(self, sample)

    def _diag(self, m):
        for s in m.status:
            level = s.level[0] if isinstance(s.level, bytes) else int(s.level)
            self.diag.append((s.name, level, s.message, {v.key: v.value for v in s.values}))
            if s.name.endswith(": status"):
                self.seen[s.name] = self.seen.get(s.name, 0) + 1
                self.order.append(s.name)

    def reports(self, name, level=None):
        return [d for d in self.diag if d[0] == name and (level is None or d[1] == level)]


def dr_act_si(sample, p):
    """dr_act [m] the plant applied, from a leg state: F = k (r0 + dr - r) - c rdot."""
    _, _, (r, _), (rd, _), (force, _) = sample
    return (force + p.damping * rd) / p.stiffness + r - p.rest_length


def in_stance(sample) -> bool:
    return sample[4][0] > 0.0  # leg force: zero in flight


def stack_with_watch(ctx, on_state, **sim):
    params = stack_params(P, 1000.0, 40, **sim)
    st = Stack(params, robot=robot(P), context=ctx)
    watch = Watch(ctx, on_state)
    st.executor.add_node(watch)
    return st, watch


class StopAnswering:
    """Makes the controller go silent after ``n`` stance samples of the second stance
    (a hung or killed controller, in process)."""

    def __init__(self, ctrl, n=20):
        self.ctrl, self.n, self.count, self.stances, self.done = ctrl, n, 0, 0, False
        self.was_in = False

    def __call__(self, watch, sample):
        now = in_stance(sample)
        if now and not self.was_in:
            self.stances += 1
        self.was_in = now
        if self.stances >= 2 and now and not self.done:
            self.count += 1
            if self.count >= self.n:
                self.done = True
                self.ctrl.send = lambda *a, **k: None  # silent from now on


@pytest.mark.parametrize("mode", ["lockstep", "real_time"])
def test_dead_controller_mid_stance_gives_the_safe_command_within_one_timeout(ctx, mode):
    timeout = 0.02  # s of sim time (20 ticks at 1 kHz)
    sim_params = {"command_timeout": timeout, "lockstep_timeout": 0.01}
    if mode == "real_time":
        sim_params["real_time_factor"] = 1.0
    holder = {}
    st, watch = stack_with_watch(ctx, lambda w, s: holder["stop"](w, s), **sim_params)
    holder["stop"] = StopAnswering(st.nodes["stance_controller"])
    try:
        sim = st.simulator
        assert st.spin_until(lambda: watch.reports("simulator/command_timeout", 2), 300), \
            f"no command_timeout report; {dict(sim.diag.counts)}"
        first = watch.reports("simulator/command_timeout", 2)[0][3]
        safe_from, last_cmd = int(first["stamp_ns"]), int(first["last_command_ns"])
        n = len(watch.states)
        assert st.spin_until(lambda: len(watch.states) >= n + 10, 300), "simulator stopped"
    finally:
        st.close()
    dt_ns = 1_000_000
    # within one timeout: the first sample older than command_timeout acts safely
    assert timeout * 1e9 < safe_from - last_cmd <= timeout * 1e9 + dt_ns
    after = [s for s in watch.states if s[0] > safe_from]
    before = [s for s in watch.states if last_cmd - 5 * dt_ns <= s[0] <= last_cmd]
    assert after and all(s[4][1] == 0.0 for s in after)  # hip torque applied: zero
    assert any(s[4][1] != 0.0 for s in before) and in_stance(before[-1])  # it was mid-stance
    stance = [s for s in after[:5] if in_stance(s)]
    assert stance, "the safe command did not start in stance"
    held = [dr_act_si(s, P) for s in stance]
    assert max(held) - min(held) < 1e-9  # dr_act held where it was


def test_estop_mid_stance_holds_the_safe_state_until_released(ctx):
    class Press:
        def __init__(self):
            self.count, self.stances, self.was_in, self.state = 0, 0, False, "wait"

        def __call__(self, watch, sample):
            now = in_stance(sample)
            self.stances += now and not self.was_in
            self.was_in = now
            if self.stances >= 2 and self.state == "wait" and now:
                self.count += 1
                if self.count == 15:
                    self.state = "pressed"
                    watch.estop.publish(Bool(data=True))
            elif self.state == "pressed":
                self.count += 1
                if self.count == 15 + 400:  # through the rest of the stance and the flight
                    self.state = "released"
                    watch.estop.publish(Bool(data=False))

    press = Press()
    st, watch = stack_with_watch(ctx, press)
    try:
        sim = st.simulator
        assert st.spin_until(lambda: len(watch.reports("simulator/estop")) >= 2, 300), \
            f"e-stop never pressed and released ({press.state})"
        apexes = len(sim.apexes)
        assert st.spin_until(lambda: len(sim.apexes) >= apexes + 3, 300), "no hopping after"
    finally:
        st.close()
    pressed, released = watch.reports("simulator/estop")[:2]
    t1, t2 = int(pressed[3]["stamp_ns"]), int(released[3]["stamp_ns"])
    assert pressed[1] == 2 and released[1] == 0 and t2 > t1
    window = [s for s in watch.states if t1 < s[0] <= t2]
    assert len(window) > 100 and all(s[4][1] == 0.0 for s in window)  # simulator: safe
    first_stance = []
    for s in window:
        if not in_stance(s):
            break
        first_stance.append(dr_act_si(s, P))
    assert first_stance and max(first_stance) - min(first_stance) < 1e-9  # dr_act held
    # the controller answered with the safe command too (both see the latched e-stop at
    # once; a sample already queued may still get the law's answer)
    answers = [c for c in watch.commands if t1 < c[0] <= t2]
    assert len([c for c in answers if c[4][1] != 0.0]) <= 2
    assert [d[1] for d in watch.reports("stance_controller/estop")][:2] == [2, 0]
    # released: the law is back (hip torque again in a later stance), no fall on the way
    later = [s for s in watch.states if s[0] > t2 and in_stance(s)]
    assert any(s[4][1] != 0.0 for s in later)


def test_every_node_heartbeats_and_a_silent_node_goes_stale(ctx):
    period = 0.05
    params = stack_params(P, 1000.0, 0)
    for name in ("terrain", "apex_planner", "stance_controller", "simulator"):
        params.setdefault(name, {})["diagnostic_period"] = period
    st = Stack(params, robot=robot(P), context=ctx)
    watch = Watch(ctx)
    st.executor.add_node(watch)
    names = {f"{n}: status" for n in ("terrain", "apex_planner", "stance_controller",
                                      "simulator")}
    try:
        assert st.spin_until(lambda: all(watch.seen.get(n, 0) >= 3 for n in names), 120), \
            watch.seen
        beats = {d[0]: d for d in watch.diag if d[0] in names}
        assert all(d[3]["lifecycle_state"] == "active" for d in beats.values())
        assert beats["simulator: status"][3]["mode"] == "lockstep"
        assert float(beats["simulator: status"][3]["sim_time_s"]) >= 0.0
        # the controller goes silent (as if it hung): its heartbeat stops, the others go on
        ctrl = st.nodes.pop("stance_controller")
        st.executor.remove_node(ctrl)
        ctrl.destroy_node()
        heard = len(watch.order)
        assert st.spin_until(lambda: watch.order[heard:].count("simulator: status") >= 6, 120)
    finally:
        st.close()
    tail = watch.order[heard:]
    assert tail.count("stance_controller: status") <= 1  # at most one already on its way
    # a monitor keyed on receive order: 3 simulator periods without a controller beat
    last = {n: max(i for i, m in enumerate(watch.order) if m == n) for n in names}
    assert stale(last, len(watch.order), 3 * len(names)) == ["stance_controller: status"]


def test_bad_estop_and_stream_messages_never_crash(ctx):
    """Malformed ros2_control stream commands in real-time mode: the safe command acts."""
    from std_msgs.msg import Float64MultiArray

    from mdslip_ros.simulator_node import Simulator
    sim = Simulator(context=ctx, parameter_overrides=[
        Parameter("real_time_factor", value=1.0),
        Parameter("command_source", value="ros2_control"),
        Parameter("terrain_timeout", value=0.0)])
    try:
        sim._start()
        sim._on_stream(topics.HIP_EFFORT_COMMANDS, Float64MultiArray(data=[1.0, 2.0]))
        sim._on_stream(topics.HIP_EFFORT_COMMANDS, Float64MultiArray(data=[math.nan]))
        assert sim.diag.counts["bad_input"] == 2 and sim.cmd.tau == 0.0
        sim._on_estop(Bool(data=True))
        assert sim._applied().tau == 0.0 and sim.diag.counts["estop"] == 1
    finally:
        sim.destroy_node()
