"""Private ROS domain ids for tests.

Every test marked ``ros`` (test/ros/conftest.py) and every fixture that opens a graph of its
own (``with private_domain():``) runs on a ROS domain id that no other test uses at the
same time on this machine: ids 1-100 (Fast DDS ports below the ephemeral range) are
claimed with an exclusive ``flock`` under the temp dir, so test sessions running side by
side never share a graph.  The least recently released id is taken first, which gives the
participants of the previous user of an id time to leave.
"""
import contextlib
import fcntl
import os
import tempfile
from pathlib import Path

DOMAINS = range(1, 101)
LOCKS = Path(tempfile.gettempdir()) / "mdslip_ros_domains"


def _claim() -> tuple[int, int, Path]:
    LOCKS.mkdir(exist_ok=True)
    paths = [LOCKS / f"{d}.lock" for d in DOMAINS]
    for path in sorted(paths, key=lambda p: p.stat().st_mtime if p.exists() else 0.0):
        fd = os.open(path, os.O_CREAT | os.O_RDWR)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return int(path.stem), fd, path
    raise RuntimeError(f"no free ROS domain id in {DOMAINS.start}-{DOMAINS.stop - 1}: every "
                       f"one is locked by a running test session (locks in {LOCKS})")


@contextlib.contextmanager
def private_domain():
    """Claim a domain id for the block; ROS_DOMAIN_ID names it (rclpy and subprocesses)."""
    domain, fd, path = _claim()
    old = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    try:
        yield domain
    finally:
        if old is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = old
        os.utime(path)  # released now: taken last by the next claim
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
