"""Test helpers for ROS tests: node executables as subprocesses, a private rclpy context.

Subprocesses inherit the environment test/ros/conftest.py set up (private ROS_DOMAIN_ID,
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_LOG_DIR, AMENT_PREFIX_PATH).
"""
from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor

VENV_BIN = Path(sys.executable).parent


def executable(name: str, prefix: Path | None = None) -> Path:
    """Console script ``name`` from the venv, or from ``<prefix>/lib/mdslip_ros`` (colcon)."""
    return (prefix / "lib" / "mdslip_ros" / name) if prefix else VENV_BIN / name


class Proc:
    """A node executable run as a subprocess; output goes to ``log`` (never a pipe)."""

    def __init__(self, cmd: list, log: Path, env: dict | None = None):
        self.cmd = [str(c) for c in cmd]
        self.log = Path(log)
        self._out = self.log.open("ab")
        self.popen = subprocess.Popen(self.cmd, stdout=self._out, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, env=env)

    def alive(self) -> bool:
        return self.popen.poll() is None

    def stop(self, sig=signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` (None: none), wait up to ``timeout`` s, then SIGKILL; the exit code."""
        if self.alive():
            if sig is not None:
                self.popen.send_signal(sig)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        if not self._out.closed:
            self._out.close()
        return self.popen.returncode

    def kill(self) -> None:
        """SIGKILL (a crash: no cleanup at all)."""
        if self.alive():
            self.popen.kill()
            self.popen.wait()

    def output(self) -> str:
        if not self._out.closed:
            self._out.flush()
        return self.log.read_text(errors="replace")


@contextlib.contextmanager
def processes():
    """Collect :class:`Proc` objects; every one is stopped on exit, whatever happened."""
    procs: list[Proc] = []
    try:
        yield procs
    finally:
        stop_all(procs)


def stop_all(procs: list, timeout: float = 10.0) -> None:
    """SIGINT every process at once, give them ``timeout`` s together, then SIGKILL."""
    for p in procs:
        if p.alive():
            p.popen.send_signal(signal.SIGINT)
    end = time.monotonic() + timeout
    for p in procs:
        p.stop(sig=None, timeout=max(0.0, end - time.monotonic()))


@contextlib.contextmanager
def ros_context():
    """A private initialised rclpy context and a SingleThreadedExecutor on it."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    try:
        yield ctx, executor
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=ctx)


def spin_until(executor, cond, timeout: float) -> bool:
    """Spin ``executor`` until ``cond()`` is true or ``timeout`` s passed; return ``cond()``."""
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
    return bool(cond())


GRAPH = ("terrain", "simulator", "stance_controller", "apex_planner")


def graph_command(name: str, params: dict | None = None, prefix: Path | None = None) -> list:
    """``<exe> --ros-args -p k:=v ...`` for one node of the hopper graph."""
    args = [f"{k}:={v}" for k, v in (params or {}).items()]
    return [executable(name, prefix), "--ros-args", *[a for kv in args for a in ("-p", kv)]]


def start_node(procs: list, name: str, logdir: Path, params: dict | None = None,
               prefix: Path | None = None) -> Proc:
    """Start graph node ``name`` (log ``logdir/<name>.log``) and add it to ``procs``."""
    proc = Proc(graph_command(name, params, prefix), Path(logdir) / f"{name}.log")
    procs.append(proc)
    return proc


def start_graph(procs: list, logdir: Path, params: dict | None = None,
                prefix: Path | None = None) -> dict:
    """Start every GRAPH node; ``params`` maps node name -> parameters. {name: Proc}."""
    return {n: start_node(procs, n, logdir, (params or {}).get(n), prefix) for n in GRAPH}


def logs(nodes: dict) -> str:
    """The tails of the nodes' logs, for assertion messages."""
    return "\n".join(f"--- {n}\n{p.output()[-1500:]}" for n, p in nodes.items())


class Probe:
    """Listens to the stack's apex events, plans, diagnostics and clock (light topics only).

    ``apexes``: (stamp_ns, z [m], xdot [m/s]); ``plans``: stamp_ns set;
    ``diagnostics``: (status name, message, {key: value}); ``clock_ns``: newest /clock;
    ``falls_at``: number of apexes received when each ``*/fall`` report arrived.
    """

    def __init__(self, node):
        from mdslip_ros import topics

        self.node = node
        self.apexes, self.plans, self.diagnostics, self.clock_ns = [], set(), [], 0
        self.falls_at = []
        sub = node.create_subscription
        sub(topics.TYPES[topics.APEX], topics.APEX, self._apex, topics.QOS[topics.APEX])
        sub(topics.TYPES[topics.PLAN], topics.PLAN,
            lambda m: self.plans.add(_ns(m.header.stamp)), topics.QOS[topics.PLAN])
        sub(topics.TYPES[topics.DIAGNOSTICS], topics.DIAGNOSTICS, self._diag,
            topics.QOS[topics.DIAGNOSTICS])
        sub(topics.TYPES[topics.CLOCK], topics.CLOCK,
            lambda m: setattr(self, "clock_ns", max(self.clock_ns, _ns(m.clock))),
            topics.QOS[topics.CLOCK])

    def _apex(self, m):
        self.apexes.append((_ns(m.header.stamp), m.pose.pose.position.z, m.twist.twist.linear.x))

    def _diag(self, m):
        for s in m.status:
            self.diagnostics.append((s.name, s.message, {v.key: v.value for v in s.values}))
            if s.name.endswith("/fall"):
                self.falls_at.append(len(self.apexes))

    def reports(self, name: str) -> list:
        """Diagnostics statuses called ``name`` (e.g. ``simulator/lockstep_timeout``)."""
        return [d for d in self.diagnostics if d[0] == name]


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec
