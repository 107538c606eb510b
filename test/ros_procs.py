"""Test helpers for ROS tests: node executables as subprocesses, a private rclpy context.

Subprocesses inherit the environment test/conftest.py set up (private ROS_DOMAIN_ID,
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
        """Send ``sig``, wait up to ``timeout`` s, then SIGKILL; return the exit code."""
        if self.alive():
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
        for p in procs:
            p.stop()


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
