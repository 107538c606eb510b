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

from ros_procs import (  # noqa: E402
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


def graph_params(timeout: float) -> dict:
    return {"terrain": {"terrain": "flat"},
            "simulator": {"lockstep_timeout": timeout, "initial_apex_z": TARGET_Z,
                          "initial_apex_xdot": TARGET_XDOT},
            "apex_planner": {"target_z": TARGET_Z, "target_xdot": TARGET_XDOT}}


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
    def start(timeout):
        nodes = start_graph(procs, tmp_path, graph_params(timeout))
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
    nodes["stance_controller"].kill()
    # the simulator keeps advancing, one held-command sample per timeout, each reported
    assert spin_until(executor, lambda: len(held(probe, "no command")) >= 10, WAIT), logs(nodes)
    tenth = held(probe, "no command")[9]
    assert spin_until(executor, lambda: probe.clock_ns > tenth, WAIT)  # sim time moved on
    assert nodes["simulator"].alive() and nodes["apex_planner"].alive()

    nodes["stance_controller"] = start_node(procs, "stance_controller", logdir)
    back = len(probe.apexes)
    assert spin_until(executor, lambda: strides_clean(probe, back), WAIT), (
        probe.apexes[back:], logs(nodes))
