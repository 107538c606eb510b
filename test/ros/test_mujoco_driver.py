"""mujoco_driver across processes: the project's controller and planner hop a MuJoCo robot
through the stock ros2_control streams, deterministically; bad stream commands are dropped
and reported; the offscreen video (issue 21).  Waits are on conditions, never on time."""
from __future__ import annotations

import math
import os

import pytest

rclpy = pytest.importorskip("rclpy")
os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen, headless (before mujoco is imported)
pytest.importorskip("mujoco")
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from mdslip_ros import topics  # noqa: E402

from .ros_procs import Probe, logs, processes, ros_context, spin_until, start_node  # noqa: E402

TARGET_Z, TARGET_XDOT = 1.3, 4.70   # the goal apex [m, m/s] = (1.3, 1.5) dimensionless
STRIDES = 10
WAIT = 240.0                        # wall-time limit of a wait (a failure if reached)


def transition(executor, node, target: str, transition_id: int):
    """Drive lifecycle node ``target`` through ``transition_id`` (its change_state service)."""
    from lifecycle_msgs.srv import ChangeState
    cli = node.create_client(ChangeState, f"/{target}/change_state")
    assert spin_until(executor, cli.service_is_ready, WAIT)
    req = ChangeState.Request()
    req.transition.id = transition_id
    future = cli.call_async(req)
    assert spin_until(executor, future.done, WAIT) and future.result().success
    node.destroy_client(cli)


def hop(tmp_path, tag: str, extra: dict | None = None, until=None,
        robot: bool = False) -> tuple[list, Probe, dict]:
    """terrain (flat), stance_controller, command_guard (the only publisher of the streams),
    apex_planner and mujoco_driver as five processes (``robot``: four, the guard and the
    driver in one, the ``mujoco_robot`` executable);
    the driver is activated once the probe hears its apexes.  The controller's steady-clock
    watchdog is set beyond any stall of a loaded machine: its safe command would answer a
    lockstep sample that the controller has not (the streams carry no stamp).  ``extra``
    updates the nodes' parameters; ``until(executor, node, probe, nodes)`` replaces the wait
    for the driver's ``finished`` report."""
    from lifecycle_msgs.msg import Transition
    params = {"terrain": {"terrain": "flat"},
              "stance_controller": {"watchdog_timeout": 30.0},
              "command_guard": {},
              "apex_planner": {"target_z": TARGET_Z, "target_xdot": TARGET_XDOT},
              "mujoco_driver": {"initial_apex_z": TARGET_Z, "initial_apex_xdot": TARGET_XDOT,
                                "max_strides": STRIDES + 1, "terrain_timeout": WAIT,
                                "autostart": False, "start_settle": 2.0}}
    for name, values in params.items():  # one time base: the driver's /clock (as launched)
        values.update({"use_sim_time": True, **(extra or {}).get(name, {})})
    with ros_context() as (ctx, executor), processes() as procs:
        node = rclpy.create_node("probe", context=ctx)
        probe = Probe(node)
        executor.add_node(node)
        if robot:
            params["mujoco_robot"] = {**params.pop("command_guard"),
                                      **params.pop("mujoco_driver")}
        nodes = {n: start_node(procs, n, tmp_path / tag, p) for n, p in params.items()}
        if robot:  # one process, one set of -p: the guard waits for its transitions too
            for t in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
                transition(executor, node, "command_guard", t)
        transition(executor, node, "mujoco_driver", Transition.TRANSITION_CONFIGURE)
        def linked():  # every lockstep link of the graph, as the probe sees it
            n = {t: (node.count_publishers("/" + t), node.count_subscribers("/" + t))
                 for t in (topics.APEX, topics.PLAN, topics.LEG_STATE, *topics.CONTROLLER_COMMANDS)}
            need = {topics.APEX: (1, 2), topics.PLAN: (1, 2)}  # (publishers, subscribers)
            return all(got[0] >= need.get(t, (1, 1))[0] and got[1] >= need.get(t, (1, 1))[1]
                       for t, got in n.items())
        assert spin_until(executor, linked, WAIT), logs(nodes)
        transition(executor, node, "mujoco_driver", Transition.TRANSITION_ACTIVATE)
        if until is not None:
            until(executor, node, probe, nodes)
        else:
            done = spin_until(executor, lambda: probe.reports("mujoco_driver/finished"), WAIT)
            assert done, logs(nodes)
        node.destroy_node()
        return list(probe.apexes), probe, nodes


def test_driver_with_the_project_controller_and_planner_hops_bit_identically(tmp_path):
    """Five processes, then the same graph with the guard in the driver's process
    (``mujoco_robot``): the apexes are bit-identical (lockstep: the process layout changes
    no message and no order)."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first, probe, nodes = hop(tmp_path, "a")
    assert len(first) == STRIDES + 1, logs(nodes)          # the initial apex + 10 strides
    assert not probe.reports("mujoco_driver/fall"), logs(nodes)
    assert not probe.reports("mujoco_driver/lockstep_timeout"), logs(nodes)
    xs = [a for a in first[1:]]
    assert all(abs(z / TARGET_Z - 1) < 0.05 for _, z, _ in xs)       # hopping at the height
    assert all(0.7 * TARGET_XDOT < xd < 1.1 * TARGET_XDOT for _, _, xd in xs)  # and forward
    assert [s for s, _, _ in first] == sorted({s for s, _, _ in first})
    second, probe2, nodes2 = hop(tmp_path, "b", robot=True)
    assert not probe2.reports("mujoco_driver/lockstep_timeout"), logs(nodes2)
    assert second == first                                  # bit for bit: stamps, z, xdot


class Controller:
    """The test's own controller: answers every sample of the driver on the three forward
    command streams (and every apex with a plan stamp), sending bad commands when told."""

    def __init__(self, node):
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        self.node, self.F, self.JS = node, Float64MultiArray, JointState
        self.samples, self.dr_seen, self.bad = 0, [], {}
        q = topics.qos
        self.pubs = {t: node.create_publisher(Float64MultiArray, t, q(t))
                     for t in topics.CONTROLLER_COMMANDS}
        self.plan = node.create_publisher(JointState, topics.PLAN, q(topics.PLAN))
        for t in (topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF):
            node.create_subscription(JointState, t, self._sample, q(t))
        from nav_msgs.msg import Odometry
        node.create_subscription(Odometry, topics.APEX, self._apex, q(topics.APEX))

    def _answer(self):
        k = self.samples
        values = {topics.LEG_ACTUATOR_COMMANDS: [0.02], topics.HIP_POSITION_COMMANDS: [0.1],
                  topics.HIP_EFFORT_COMMANDS: [0.0], **self.bad.get(k, {})}
        for t, v in values.items():
            self.pubs[t].publish(self.F(data=v))
        self.samples += 1

    def _sample(self, m):
        by = dict(zip(m.name, m.position, strict=True))
        self.dr_seen.append(by["leg_actuator"])
        self._answer()

    def _apex(self, m):
        self.plan.publish(self.JS(header=m.header, name=["theta_td", "C0", "C1"],
                                  position=[0.1, 0.0, 0.0]))
        self._answer()


def test_bad_stream_commands_are_dropped_held_and_reported(tmp_path):
    """NaN and wrong-length commands are dropped, as a stock ForwardCommandController drops
    them: the last value keeps acting, the driver keeps running, /diagnostics says so."""
    nan = math.nan
    bad = {40: {topics.LEG_ACTUATOR_COMMANDS: [nan]},
           41: {topics.LEG_ACTUATOR_COMMANDS: [0.5, 0.5], topics.HIP_POSITION_COMMANDS: [nan]},
           42: {topics.HIP_EFFORT_COMMANDS: []}}
    with ros_context() as (ctx, executor), processes() as procs:
        node = rclpy.create_node("test_controller", context=ctx)
        probe, ctl = Probe(node), Controller(node)
        ctl.bad = bad
        executor.add_node(node)
        driver = start_node(procs, "mujoco_driver", tmp_path,
                            {"initial_apex_z": 1.5, "terrain_timeout": 0.0, "start_settle": 2.0})
        assert spin_until(executor, lambda: ctl.samples > 120, WAIT), driver.output()[-3000:]
        reports = probe.reports("mujoco_driver/bad_input")
        topics_named = {r[2]["topic"] for r in reports}
        assert topics_named == {topics.LEG_ACTUATOR_COMMANDS, topics.HIP_POSITION_COMMANDS,
                                topics.HIP_EFFORT_COMMANDS}, reports
        assert any("finite" in r[2]["reason"] for r in reports)
        assert any("1 entry" in r[2]["reason"] for r in reports)
        # the held 0.02 m kept acting through the bad commands (servo on it, no jump, no NaN)
        late = ctl.dr_seen[60:]
        assert all(math.isfinite(v) and abs(v - 0.02) < 1e-3 for v in late), late[:5]
        assert not probe.reports("mujoco_driver/lockstep_timeout")
        assert driver.alive()


@pytest.mark.parametrize("suffix", ["mp4", "gif"])
def test_video_has_the_expected_frames_and_size(tmp_path, suffix):
    import imageio.v2 as imageio

    from mdslip_ros.mujoco_model import HopperSpec
    from mdslip_ros.mujoco_plant import MujocoHopper
    from mdslip_ros.mujoco_video import VideoWriter

    hopper = MujocoHopper(HopperSpec(), 1e-3)
    hopper.reset(1.3, 1.0, 0.1)
    path = str(tmp_path / f"run.{suffix}")
    video = VideoWriter(path, fps=25, width=320, height=240)
    video.prepare(hopper)
    ticks = []
    while hopper.t_ns < 300_000_000:
        if hopper.advance() is None:
            ticks.append(hopper.t_ns)
            video.frame(hopper, hopper.t_ns)
    summary = video.close()
    expected, due = 0, 0                     # one frame per 40 ms of sim time, from the first
    for ns in ticks:
        if ns >= due:
            expected, due = expected + 1, ns + 40_000_000
    assert f"{expected} frames 320x240" in summary
    reader = imageio.get_reader(path, format="FFMPEG" if suffix == "mp4" else "GIF")
    frames = [f for f in reader]  # iterated: the ffmpeg reader's len() is inf
    assert len(frames) == expected
    assert all(f.shape[:2] == (240, 320) for f in frames)
    assert len({f.tobytes() for f in frames}) > 1          # the hopper moves in the picture


def test_raw_stream_value_agrees_with_the_message_reader():
    """The driver's CDR reader of a stream message accepts and refuses what
    conversions.stream_value_from_msg does, with the same reason."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from mdslip_ros import conversions as cv
    from mdslip_ros.float64_array import stream_value_from_raw

    def msg(data, dims=(), offset=0, labels=None):
        m = Float64MultiArray(data=list(data))
        m.layout.dim = [MultiArrayDimension(label=(labels or "x" * i), size=s, stride=s)
                        for i, s in enumerate(dims)]
        m.layout.data_offset = offset
        return m
    cases = [msg([0.25]), msg([-3.5], (1,)), msg([1e-300], (1, 1), labels="joints"),
             msg([math.nan]), msg([math.inf], (1,)), msg([]), msg([1.0, 2.0]),
             msg([1.0], (2,)), msg([1.0], (1,), offset=1), msg([7.0], (1,), labels="a" * 13)]
    for m in cases:
        try:
            want = cv.stream_value_from_msg(m, "t")
        except ValueError as e:
            with pytest.raises(ValueError) as got:
                stream_value_from_raw(serialize_message(m), "t")
            assert str(got.value) == str(e)
        else:
            assert stream_value_from_raw(serialize_message(m), "t") == want
    for junk in (b"", b"\x00\x01\x00\x00", b"\x07\x07garbage", serialize_message(msg([1.0]))[:-3]):
        with pytest.raises(ValueError):
            stream_value_from_raw(junk, "t")


def test_sigkilled_controller_leaves_the_mujoco_hip_safe_within_command_timeout(tmp_path):
    """SIGKILL the stance controller while the MuJoCo robot hops: the driver holds the last
    stream values forever (stock ros2_control), so only the command guard can make them
    safe.  In lockstep sim time the driver advances unanswered samples after its
    ``lockstep_timeout``; the guard must take over at the first leg state stamped more than
    ``command_timeout`` (sim time) past the controller's last command, and from then on the
    streams the driver holds carry the safe command: hip torque 0."""
    import re

    from std_msgs.msg import Float64MultiArray
    timeout = 0.05
    seen = {t: [] for t in topics.CONTROLLER_COMMANDS}

    def kill_and_watch(executor, node, probe, nodes):
        for t in seen:  # the driver's view: the same reliable streams, in the same order
            node.create_subscription(Float64MultiArray, t, lambda m, t=t: seen[t].append(
                float(m.data[0])), topics.qos(t))
        assert spin_until(executor, lambda: len(probe.apexes) >= 3, WAIT), logs(nodes)
        nodes["stance_controller"].kill()
        report = "command_guard/command_timeout"
        assert spin_until(executor, lambda: probe.reports(report), WAIT), logs(nodes)
        lag = re.search(r"leg state (\d+\.\d+) s past", probe.reports(report)[0][1])
        assert lag, probe.reports(report)  # by stamps (sim time), not the steady clock
        assert timeout < float(lag.group(1)) <= timeout + 0.0015  # the first state past it
        mark = len(seen[topics.HIP_EFFORT_COMMANDS])
        assert spin_until(executor, lambda: len(seen[topics.HIP_EFFORT_COMMANDS]) > mark + 20,
                          WAIT), logs(nodes)
        assert set(seen[topics.HIP_EFFORT_COMMANDS][mark:]) == {0.0}  # tau 0, held
        assert len(set(seen[topics.LEG_ACTUATOR_COMMANDS][-20:])) == 1  # dr_act held

    (tmp_path / "kill").mkdir()
    hop(tmp_path, "kill", extra={"command_guard": {"command_timeout": timeout},
                                 "mujoco_driver": {"lockstep_timeout": 0.02}},
        until=kill_and_watch)


def test_debounced_contact_stamped_touchdowns_are_answered_and_it_hops(tmp_path):
    """A touchdown and liftoff sensed with a 4 ms debounce and stamped at the contact's true
    instant reach the controller after the ticks they precede: every one is still answered
    (through the guard: no lockstep sample waits out its timeout) and the robot hops."""
    (tmp_path / "late").mkdir()
    apexes, probe, nodes = hop(tmp_path, "late", extra={
        "mujoco_driver": {"debounce": 0.004, "event_stamp": "contact"}})
    assert len(apexes) == STRIDES + 1, logs(nodes)
    assert not probe.reports("mujoco_driver/lockstep_timeout"), logs(nodes)
    assert not probe.reports("mujoco_driver/fall"), logs(nodes)
