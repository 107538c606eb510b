"""ROS test environment: DDS on loopback, an rcl log dir, the venv's ament index, and a
private ROS domain id for every test marked ``ros`` (see test/ros/domains.py)."""
import os
import tempfile

import pytest
from domains import private_domain

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(101 + os.getpid() % 100))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="mdslip_roslog_"))
_venv = os.environ.get("VIRTUAL_ENV") or os.path.dirname(os.path.dirname(os.sys.executable))
if _venv not in os.environ.get("AMENT_PREFIX_PATH", "").split(":"):
    os.environ["AMENT_PREFIX_PATH"] = ":".join(
        p for p in (_venv, os.environ.get("AMENT_PREFIX_PATH")) if p)


@pytest.fixture(autouse=True)
def ros_domain():
    """A private domain id for every test here (each module is marked ``ros``)."""
    with private_domain() as domain:
        yield domain


@pytest.fixture
def ctx():
    """A private, initialised rclpy context for one test (shut down afterwards)."""
    rclpy = pytest.importorskip("rclpy")
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.shutdown(context=context)
