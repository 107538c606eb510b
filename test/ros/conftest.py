"""ROS test environment: DDS on loopback, an rcl log dir, the venv's ament index, and a
private ROS domain id for every test marked ``ros`` (see test/ros/domains.py)."""
import pytest

from . import ros_env  # noqa: F401  (sets the ROS environment)
from .domains import private_domain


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
