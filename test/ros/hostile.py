"""A harness that feeds hostile messages (:mod:`.hostile_messages`) to real, active nodes
through their subscriptions and checks the issue-12 property.

Property, per message: the node's callback does not raise (the executor would kill the
node), every message the oracle calls bad gets a diagnostic (``bad_input`` and the like
on /diagnostics) and, if it is answered, a safe answer (no torque), and every message any
node publishes holds finite numbers only.

:class:`Capture` records every publication (``Publisher.publish`` and the nodes' raw
publish) while installed; :class:`Harness` calls a node's real subscription callback for a
topic (``node.subscriptions``) directly, so the same code serves the hypothesis tests
(``test_node_fuzz.py``) and the benchmark (``benchmarks/fuzz_nodes.py``).
"""
from __future__ import annotations

import array
import collections
import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from unittest import mock

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import strategies as st
from rclpy.publisher import Publisher
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from mdslip_ros import topics
from mdslip_ros.managed import ManagedNode

from .hostile_messages import (
    joint_state_bad,
    joint_states,
    leg_length_bad,
    multi_array_bad,
    multi_arrays,
    odom_bad,
    odometries,
    path_bad,
    paths,
    raw_bad,
    raw_joint_states,
)


# -- capture and finiteness --------------------------------------------------------------------
class Undecodable(bytes):
    """Published bytes that are no message of the publisher's type."""


def non_finite(msg, path: str = "") -> list[str]:
    """Paths of the float fields of ``msg`` (recursively) that are not finite (and of
    :class:`Undecodable` bytes)."""
    if isinstance(msg, Undecodable):
        return [f"{path}<undecodable bytes>"]
    if isinstance(msg, float):
        return [] if math.isfinite(msg) else [path]
    if isinstance(msg, (list, tuple, array.array, np.ndarray)):
        return [p for i, v in enumerate(msg) for p in non_finite(v, f"{path}[{i}]")]
    if hasattr(msg, "get_fields_and_field_types"):
        return [p for f in msg.get_fields_and_field_types()
                for p in non_finite(getattr(msg, f), f"{path}.{f}")]
    return []


@dataclass
class Output:
    topic: str
    msg: object


@dataclass
class Capture:
    """Every message published while :meth:`installed` (raw bytes deserialized)."""

    outputs: list = field(default_factory=list)

    def record(self, pub, msg):
        if isinstance(msg, (bytes, bytearray, memoryview)):
            try:
                msg = deserialize_message(bytes(msg), pub.msg_type)
            except Exception:  # noqa: BLE001 - e.g. hostile bytes a test peer published
                msg = Undecodable(msg)
        self.outputs.append(Output(pub.topic_name, msg))

    @contextlib.contextmanager
    def installed(self):
        """Patch ``Publisher.publish`` and ``ManagedNode.raw_publish`` (nodes created inside
        the block publish raw through the capture too)."""
        publish, raw_publish = Publisher.publish, ManagedNode.raw_publish
        capture = self

        def recording_publish(pub, msg):
            capture.record(pub, msg)
            return publish(pub, msg)

        def recording_raw(pub):
            send = raw_publish(pub)

            def publish_raw(data):
                capture.record(pub, data)
                return send(data)
            return publish_raw
        with mock.patch.object(Publisher, "publish", recording_publish), \
                mock.patch.object(ManagedNode, "raw_publish", staticmethod(recording_raw)):
            yield self


# -- the harness -------------------------------------------------------------------------------
@dataclass
class Result:
    """What one message caused: the answers on the node's answer topics, the diagnostic
    statuses (heartbeats excluded), the non-finite fields of every output, and whether the
    rejection was counted but throttled (a repeated ``bad_input`` within one period: it is
    reported with the next report or heartbeat, see mdslip_ros.diagnostics)."""

    answers: list
    diagnostics: list
    non_finite: list
    throttled: bool = False


def suppressed(node) -> int:
    """Rejections ``node`` counted but has not reported yet (throttled)."""
    diag = getattr(node, "diag", None)
    return sum(diag.suppressed.values()) if diag is not None else 0


@dataclass
class Stats:
    """Counts of a fuzz campaign per ``<node>:<topic>``: messages, bad ones (oracle),
    answered ones, bad ones answered safely, ones with a diagnostic, node deaths, ones with
    a non-finite output, and the violations (key, problem, message)."""

    messages: collections.Counter = field(default_factory=collections.Counter)
    bad: collections.Counter = field(default_factory=collections.Counter)
    answers: collections.Counter = field(default_factory=collections.Counter)
    safe_answers: collections.Counter = field(default_factory=collections.Counter)
    diagnostics: collections.Counter = field(default_factory=collections.Counter)
    deaths: collections.Counter = field(default_factory=collections.Counter)
    non_finite: collections.Counter = field(default_factory=collections.Counter)
    violations: list = field(default_factory=list)


class Harness:
    """Calls the real subscription callbacks of active nodes and checks each result."""

    def __init__(self, capture: Capture, stats: Stats | None = None, strict: bool = True):
        self.capture = capture
        self.stats = stats or Stats()
        self.strict = strict  # raise AssertionError on a violation (else only count it)

    def _violation(self, key: str, problem: str, msg):
        self.stats.violations.append((key, problem, msg))
        if self.strict:
            raise AssertionError(f"{key}: {problem} for {msg!r}")

    def callback(self, node, topic: str):
        """The callback of ``node``'s subscription on ``topic`` (relative name)."""
        name = node.resolve_topic_name(topic)
        subs = [s for s in node.subscriptions if s.topic_name == name]
        assert len({s.callback for s in subs}) == 1, f"{name}: several callbacks"
        return subs[0].callback  # e-stop: a latched and a volatile subscription, one callback

    def send(self, node, topic: str, msg, answer_topics=(), bad: bool = False,
             after=None) -> Result:
        """Deliver ``msg`` to ``node``'s ``topic`` callback (then ``after(node)``); count and
        return the result.  An exception escaping either is a node death."""
        key = f"{node.get_name()}:{topic}"
        st_ = self.stats
        st_.messages[key] += 1
        st_.bad[key] += bad
        start, held = len(self.capture.outputs), suppressed(node)
        try:
            self.callback(node, topic)(msg)
            if after is not None:
                after(node)
        except Exception as e:  # noqa: BLE001 - any exception kills the node in the executor
            st_.deaths[key] += 1
            self._violation(key, f"callback raised {type(e).__name__}: {e}", msg)
        new = self.capture.outputs[start:]
        answers = [o.msg for o in new if o.topic in
                   {node.resolve_topic_name(t) for t in answer_topics}]
        diags = [s for o in new if isinstance(o.msg, DiagnosticArray) for s in o.msg.status
                 if not s.name.endswith(": status")]
        bad_fields = [f"{o.topic}{p}" for o in new for p in non_finite(o.msg)]
        st_.answers[key] += bool(answers)
        st_.diagnostics[key] += bool(diags)
        st_.non_finite[key] += bool(bad_fields)
        return Result(answers, diags, bad_fields, suppressed(node) > held)

    def check(self, node, target: Target, msg) -> Result:
        """:meth:`send`, then the property: finite outputs; a bad message gets a diagnostic
        and, if answered, a safe answer (``target.safe(node, answers)``)."""
        bad = target.bad(node, msg)
        res = self.send(node, target.topic, msg, target.answers, bad, target.after)
        problems = list(res.non_finite and [f"non-finite outputs {res.non_finite}"])
        if bad and not (res.diagnostics or res.throttled):
            problems.append("bad message without a diagnostic (or a throttled count)")
        if bad and res.answers and target.safe:
            if target.safe(node, res.answers):
                self.stats.safe_answers[f"{node.get_name()}:{target.topic}"] += 1
            else:
                problems.append(f"bad message answered unsafely: {res.answers}")
        if problems:
            self._violation(f"{node.get_name()}:{target.topic}", "; ".join(problems), msg)
        return res


def commands_safe(node, answers) -> bool:
    """Controller: every leg command it answered with has zero hip torque."""
    return all(list(a.effort)[list(a.name).index(topics.HIP_JOINT)] == 0.0 for a in answers)


def plant_safe(node, answers) -> bool:
    """Simulator: the command the plant advanced with has zero hip torque."""
    return node.plant.cmd.tau == 0.0


# -- the targets: one per subscription of the nodes --------------------------------------------
@dataclass(frozen=True)
class Target:
    """A subscription under fuzz: ``messages(node)`` is the strategy, ``bad(node, msg)`` the
    oracle, ``answers`` the topics that answer it, ``safe`` the check of a bad answer."""

    node: str
    topic: str
    messages: Callable
    bad: Callable
    answers: tuple = ()
    safe: Callable | None = None
    after: Callable | None = None  #: run on the node after each message (e.g. a plant step)

    @property
    def id(self) -> str:
        return f"{self.node}:{self.topic}"


def _newer(node):
    """A stamp just after the newest one the node answered (so it is answered)."""
    return lambda: max(node.last_ns, 0) + 1_000_000


def _awaited(sim):
    return lambda: sim.awaiting[0] if sim.awaiting else None


STATE_NEEDS = {f: topics.STATE_JOINTS for f in ("position", "velocity")}
#: a command's effort is read for the hip only (the leg actuator's is unused)
COMMAND_NEEDS = {"position": topics.COMMAND_JOINTS, "effort": (topics.HIP_JOINT,)}
SIM_SAMPLES = (topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF, topics.APEX)
_plan_fields = topics.PLAN_FIELDS["MDSLIP"]


def _leg_states(node):
    return raw_joint_states(topics.STATE_JOINTS, (-3.0, 3.0), _newer(node))


def _leg_bad(node, data):
    return raw_bad(data, STATE_NEEDS, leg_length_bad)


def _plan_bad(node, msg):
    return joint_state_bad(msg, {"position": _plan_fields}) or not (
        -math.pi / 2 < msg.position[list(msg.name).index("theta_td")] < math.pi / 2)


def _apex_bad(node, msg):
    ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return odom_bad(msg) or ns <= node.last_ns


def _command_bad(node, data):
    return raw_bad(data, COMMAND_NEEDS, command_absurd)


def command_absurd(msg: JointState) -> bool:
    """dr_act beyond one rest length or theta beyond pi (SI command, default robot)."""
    names = list(msg.name)
    dr, th = (msg.position[names.index(j)] for j in topics.COMMAND_JOINTS)
    return not (abs(dr) < 1.0 and abs(th) <= math.pi)


def _never(node, msg):
    return False


TARGETS = (
    *(Target("controller", t, _leg_states, _leg_bad, (topics.LEG_COMMAND,), commands_safe)
      for t in (topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF)),
    Target("controller", topics.PLAN, lambda n: joint_states(
        _plan_fields, (-1.0, 1.0), _newer(n)), _plan_bad, (topics.LEG_COMMAND,),
        commands_safe),
    Target("controller", topics.ESTOP, lambda n: st.builds(Bool, data=st.booleans()), _never,
           (topics.LEG_COMMAND,)),
    Target("planner", topics.APEX, lambda n: odometries(_newer(n)), _apex_bad,
           (topics.PLAN,)),
    Target("planner", topics.TARGET_APEX, lambda n: odometries(), lambda n, m: odom_bad(m)),
    Target("planner", topics.TERRAIN_PROFILE, lambda n: paths(), lambda n, m: path_bad(m)),
    # terrain mode: apexes planned on the latest accepted profile
    Target("terrain_planner", topics.APEX, lambda n: odometries(_newer(n)), _apex_bad,
           (topics.PLAN,)),
    Target("terrain_planner", topics.TERRAIN_PROFILE, lambda n: paths(),
           lambda n, m: path_bad(m)),
    Target("simulator", topics.LEG_COMMAND, lambda n: raw_joint_states(
        topics.COMMAND_JOINTS, (-0.1, 0.1), _awaited(n)), _command_bad, SIM_SAMPLES,
        plant_safe),
    Target("simulator", topics.PLAN, lambda n: joint_states(
        _plan_fields, (-1.0, 1.0), _awaited(n)), _never, SIM_SAMPLES),
    Target("simulator", topics.TERRAIN_PROFILE, lambda n: paths(), lambda n, m: path_bad(m)),
    Target("simulator", topics.ESTOP, lambda n: st.builds(Bool, data=st.booleans()), _never),
    # real time: the timer steps the plant; here one step after each message
    *(Target("streams", t, lambda n: multi_arrays(), lambda n, m: multi_array_bad(m),
             SIM_SAMPLES, plant_safe, after=lambda n: n.step())
      for t in topics.CONTROLLER_COMMANDS),
    # the stack's plot listener: bad messages are logged and left out of the plots
    Target("trail", topics.ODOM, lambda n: odometries(), _never),
    Target("trail", topics.TOUCHDOWN, lambda n: raw_joint_states(topics.STATE_JOINTS), _never),
    Target("trail", topics.TERRAIN_PROFILE, lambda n: paths(), _never),
)


def _node_factories(context) -> dict:
    from rclpy.parameter import Parameter

    from mdslip_ros.apex_planner_node import ApexPlanner
    from mdslip_ros.simulator_node import Simulator
    from mdslip_ros.stack import Trail
    from mdslip_ros.stance_controller_node import StanceController
    quick = Parameter("terrain_timeout", value=0.0)
    return {
        "controller": lambda: StanceController(context=context),
        "planner": lambda: ApexPlanner(context=context),
        "terrain_planner": lambda: ApexPlanner("terrain_planner", context=context,
                                               parameter_overrides=[
                                                   Parameter("planner_mode", value="terrain")]),
        "simulator": lambda: Simulator(context=context, parameter_overrides=[quick]),
        "streams": lambda: Simulator("streams_simulator", context=context, parameter_overrides=[
            quick, Parameter("real_time_factor", value=1.0),
            Parameter("command_source", value="ros2_control")]),
        "trail": lambda: Trail(context=context),
    }


NODES = ("controller", "planner", "terrain_planner", "simulator", "streams", "trail")


@contextlib.contextmanager
def fleet(context, names=NODES):
    """The nodes ``names`` (of :data:`NODES`), configured and active, in ``context``: the
    controller, the planner (blind, and in terrain mode), a lockstep simulator (started), a
    real-time simulator on the ros2_control streams (``streams``) and the stack's plot
    listener (``trail``)."""
    factories, nodes = _node_factories(context), {}
    try:
        for name in names:
            nodes[name] = factories[name]()
            if hasattr(nodes[name], "_start"):
                nodes[name]._start()
        yield nodes
    finally:
        for node in nodes.values():
            node.destroy_node()
