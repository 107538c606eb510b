"""The installed executables hop across processes and survive a killed planner or controller.

terrain, simulator, stance_controller and apex_planner run as subprocesses (venv
console scripts) on the private domain from test/ros/conftest.py; a probe node watches the
apex events, plans, /diagnostics and /clock. A node is killed with SIGKILL (a crash) and
started again: the simulator must keep advancing (holding the last command and saying so
on /diagnostics) and the hopper must hop at the target apex again once the node is back.
"""
from __future__ import annotations

import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from .ros_procs import (  # noqa: E402
    Probe,
    logs,
    processes,
    ros_context,
    spin_until,
    start_graph,
    start_node,
)

TARGET_Z, TARGET_XDOT = 1.2, 3.13  # the planner's default target = the initial apex [m, m/s]
TOL = 0.02                         # relative apex tolerance once hopping has resumed
WAIT = 45.0                        # wall-time limit of any one wait (a failure if reached)


def graph_params(timeout: float, every=None, **sim) -> dict:
    """Per-node parameters; ``every`` goes to all four nodes, ``sim`` to the simulator."""
    params = {"terrain": {"terrain": "flat"},
              "simulator": {"lockstep_timeout": timeout, "initial_apex_z": TARGET_Z,
                            "initial_apex_xdot": TARGET_XDOT, **sim},
              "apex_planner": {"target_z": TARGET_Z, "target_xdot": TARGET_XDOT},
              "stance_controller": {}}
    for values in params.values():
        values.update(every or {})
    return params


def on_target(apex) -> bool:
    _, z, xdot = apex
    return abs(z / TARGET_Z - 1) < TOL and abs(xdot / TARGET_XDOT - 1) < TOL


def strides_clean(probe, since: int, n: int = 3) -> bool:
    """The last ``n`` strides after apex index ``since``: every apex planned and on target,
    no fall, and at most ``n`` lockstep timeouts in between (vs. ~600 samples a stride)."""
    first = max(since, len(probe.apexes) - (n + 1))
    recent = probe.apexes[first:]
    if len(recent) < n + 1:
        return False
    lo, hi = recent[0][0], recent[-1][0]
    timeouts = [d for d in probe.reports("simulator/lockstep_timeout")
                if lo <= int(d[2]["stamp_ns"]) <= hi]
    # a fall resets to the initial apex (= the target), so falls are checked explicitly
    fell = any(i >= first for i in probe.falls_at)
    return all(a[0] in probe.plans and on_target(a) for a in recent) and (
        len(timeouts) <= n and not fell)


def held(probe, missing: str) -> list:
    """Stamps [ns] of the samples the simulator advanced without ``missing`` (its report)."""
    return sorted({int(d[2]["stamp_ns"]) for d in probe.reports("simulator/lockstep_timeout")
                   if missing in d[1]})


@pytest.fixture
def hopping(tmp_path):
    """Probe + process list; yields (executor, probe, procs, start(lockstep_timeout), log dir)."""
    def start(timeout, **kw):
        nodes = start_graph(procs, tmp_path, graph_params(timeout, **kw))
        assert spin_until(executor, lambda: len(probe.apexes) >= 4, 2 * WAIT), logs(nodes)
        return nodes

    with ros_context() as (ctx, executor), processes() as procs:
        node = rclpy.create_node("cross_process_probe", context=ctx)
        executor.add_node(node)
        probe = Probe(node)
        yield executor, probe, procs, start, tmp_path
        node.destroy_node()


def test_planner_killed_and_restarted(hopping):
    executor, probe, procs, start, logdir = hopping
    nodes = start(0.1)
    # hopping across processes: every apex answered by a plan with its stamp, on target
    assert spin_until(executor, lambda: strides_clean(probe, 0), WAIT), (probe.apexes, logs(nodes))
    stamps = [a[0] for a in probe.apexes]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    nodes["apex_planner"].kill()
    killed_at = len(probe.apexes)
    assert spin_until(executor, lambda: len(probe.apexes) >= killed_at + 4, WAIT), logs(nodes)
    assert nodes["simulator"].alive() and nodes["stance_controller"].alive()
    # apexes the simulator has already moved past (the newest may still be waiting)
    unplanned = [a[0] for a in probe.apexes[killed_at:-1] if a[0] not in probe.plans]
    assert len(unplanned) >= 2
    assert set(unplanned) <= set(held(probe, "no plan"))  # reported, then advanced

    nodes["apex_planner"] = start_node(procs, "apex_planner", logdir,
                                       graph_params(0.1)["apex_planner"])
    back = len(probe.apexes)
    assert spin_until(executor, lambda: strides_clean(probe, back), WAIT), (
        probe.apexes[back:], logs(nodes))
    assert not probe.reports("simulator/fall")  # holding the plan kept it hopping


def test_controller_killed_and_restarted(hopping):
    executor, probe, procs, start, logdir = hopping
    nodes = start(0.05)
    # its heartbeat has been heard before the kill (under load the first may come late)
    assert spin_until(executor, lambda: any(d[0] == "stance_controller: status"
                                            for d in probe.diagnostics), WAIT), logs(nodes)
    nodes["stance_controller"].kill()
    # the simulator keeps advancing, one held-command sample per timeout, each reported
    assert spin_until(executor, lambda: len(held(probe, "no command")) >= 10, WAIT), logs(nodes)
    tenth = held(probe, "no command")[9]
    assert spin_until(executor, lambda: probe.clock_ns > tenth, WAIT)  # sim time moved on
    assert nodes["simulator"].alive() and nodes["apex_planner"].alive()
    # the dead controller's heartbeat stopped while the simulator's goes on: it is stale
    beats = [d[0] for d in probe.diagnostics if d[0].endswith(": status")]
    last = max(i for i, n in enumerate(beats) if n == "stance_controller: status")
    assert spin_until(executor, lambda: [d[0] for d in probe.diagnostics if d[0].endswith(
        ": status")][last + 1:].count("simulator: status") >= 4, WAIT)
    beats = [d[0] for d in probe.diagnostics if d[0].endswith(": status")]
    assert "stance_controller: status" not in beats[last + 2:]  # one may have been in flight

    nodes["stance_controller"] = start_node(procs, "stance_controller", logdir)
    back = len(probe.apexes)
    assert spin_until(executor, lambda: strides_clean(probe, back), WAIT), (
        probe.apexes[back:], logs(nodes))


def test_graph_with_use_sim_time_on_every_node(hopping):
    """``-p use_sim_time:=true`` on every executable, the simulator (which publishes /clock)
    included, as a launch argument sets it: the graph hops as without it."""
    executor, probe, procs, start, logdir = hopping
    nodes = start(60.0, every={"use_sim_time": "true"})  # no load-made timeouts
    assert spin_until(executor, lambda: strides_clean(probe, 0), WAIT), (probe.apexes, logs(nodes))
    # Sim time never stalls: no sample waits out the lockstep limit, except possibly the
    # very first apex (stamp 0).  That one is a start-up discovery race of every
    # cross-process graph, sim time or not: the simulator's start gate counts matched
    # subscribers, and the probe's apex subscription can match before the planner's.
    late = {int(d[2]["stamp_ns"]) for d in probe.reports("simulator/lockstep_timeout")}
    assert late <= {0}, late
    assert probe.clock_ns > 0


@pytest.mark.parametrize("mode", ["lockstep"])  # real time: in process (test_safety.py)
def test_controller_sigkilled_mid_stance_gives_the_safe_command(hopping, mode):
    """SIGKILL the controller in the middle of a stance: within one command_timeout (sim
    time) after its last command the simulator applies the safe command (tau = 0, dr_act
    held), in lockstep and in real-time mode."""
    from mdslip_core.units import RobotParams
    from mdslip_ros import conversions as cv
    from mdslip_ros import topics

    executor, probe, procs, start, logdir = hopping
    timeout, rate = 0.05, 500.0
    sim = {"command_timeout": timeout, "control_rate": rate}
    if mode == "real_time":
        sim["real_time_factor"] = 1.0
    node = probe.node
    states = []
    node.create_subscription(topics.TYPES[topics.LEG_STATE], topics.LEG_STATE,
                             lambda raw: states.append(cv.decode_joint_state(raw)),
                             topics.qos(topics.LEG_STATE), raw=True)
    nodes = start(0.02, **sim)
    n = len(states)

    def mid_stance():  # 20 stance samples (leg force > 0) in a row since we started looking
        run = 0
        for s in states[n:]:
            run = run + 1 if s[4][0] > 0.0 else 0
        return run >= 20
    assert spin_until(executor, mid_stance, WAIT), logs(nodes)
    nodes["stance_controller"].kill()
    seen = len(states)
    assert spin_until(executor, lambda: len(states) >= seen + 20, WAIT), logs(nodes)

    def safe_reports():
        """The newest command_timeout report says the safe command acts.  (On a busy
        machine a real-time episode can start before the kill: the simulator reports an
        episode once, when it starts, and again only when valid commands return.)"""
        reps = probe.reports("simulator/command_timeout")
        return reps[-1:] if reps and "no valid" in reps[-1][1] else []
    assert spin_until(executor, safe_reports, WAIT), logs(nodes)
    report = safe_reports()[-1][2]
    safe_from, last_cmd = int(report["stamp_ns"]), int(report["last_command_ns"])
    count = len(states)
    assert spin_until(executor, lambda: len(states) >= count + 20, WAIT), logs(nodes)
    dt_ns = int(1e9 / rate)
    assert timeout * 1e9 < safe_from - last_cmd <= timeout * 1e9 + dt_ns
    after = [s for s in states if s[0] > safe_from]
    assert after and all(s[4][1] == 0.0 for s in after)  # no hip torque
    p = RobotParams()
    stance = [s for s in after[:5] if s[4][0] > 0.0]
    if stance:  # still in the same stance: dr_act held at one value
        dr = [(s[4][0] + p.damping * s[3][0]) / p.stiffness + s[2][0] - p.rest_length
              for s in stance]
        assert max(dr) - min(dr) < 1e-9
    torques = [s[4][1] for s in states if last_cmd - 10 * dt_ns <= s[0] <= last_cmd]
    assert any(t != 0.0 for t in torques)  # the law was acting: it was mid-stance
    assert nodes["simulator"].alive()


def test_two_stacks_in_two_namespaces(tmp_path):
    """Two ``stack`` processes, ``--ros-args -r __ns:=/h1`` and ``/h2``, different targets,
    started together on one graph (one domain): each writes the apexes it writes when it
    runs alone in the root namespace (no cross-talk), and each bag holds its own hopper's
    topics under its namespace (plus the shared /diagnostics)."""
    from mdslip_ros import bag

    from .ros_procs import VENV_BIN, Proc

    runs = {"h1": ["--target-z", "1.2", "--target-ydot", "3.13"],
            "h2": ["--target-z", "1.3", "--target-ydot", "3.5"]}

    def cmd(ns, out, namespaced):
        base = [VENV_BIN / "stack", "--terrain", "2", "--strides", "6", "--rate", "500",
                "--out", out, "--timeout", "300", *runs[ns]]
        return base + (["--ros-args", "-r", f"__ns:=/{ns}"] if namespaced else ["--no-bag"])

    for ns in runs:  # alone, one after the other
        p = Proc(cmd(ns, tmp_path / f"alone_{ns}", False), tmp_path / f"alone_{ns}.log")
        assert p.popen.wait(600) == 0, p.output()
    with processes() as procs:
        for ns in runs:
            procs.append(Proc(cmd(ns, tmp_path / f"ns_{ns}", True), tmp_path / f"ns_{ns}.log"))
        codes = [p.popen.wait(600) for p in procs]
        assert codes == [0, 0], [p.output()[-2000:] for p in procs]
    for ns in runs:
        alone = (tmp_path / f"alone_{ns}" / "apexes.csv").read_text()
        assert (tmp_path / f"ns_{ns}" / "apexes.csv").read_text() == alone
        out = tmp_path / f"ns_{ns}" / "bag"
        names = set(bag.topic_counts(out))
        assert {f"/{ns}/hopper/joint_states", f"/{ns}/clock", "/diagnostics"} <= names
        assert all(n.startswith(f"/{ns}/") for n in names - {"/diagnostics"}), names
        statuses = {s.name.split("/")[0] for m in bag.read_bag(out, ["/diagnostics"])
                    for s in m.msg.status}
        assert ns in statuses
    assert (tmp_path / "alone_h1" / "apexes.csv").read_text() != (
        tmp_path / "alone_h2" / "apexes.csv").read_text()
