"""Test environment: DDS on loopback, rcl log dir, and a private ROS domain id for every
test marked ``ros`` (see test/domains.py)."""
import os
import tempfile

import pytest
from domains import private_domain

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(101 + os.getpid() % 100))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="mdslip_roslog_"))
os.environ.setdefault("MPLBACKEND", "Agg")
_venv = os.environ.get("VIRTUAL_ENV") or os.path.dirname(os.path.dirname(os.sys.executable))
if _venv not in os.environ.get("AMENT_PREFIX_PATH", "").split(":"):
    os.environ["AMENT_PREFIX_PATH"] = ":".join(
        p for p in (_venv, os.environ.get("AMENT_PREFIX_PATH")) if p)


@pytest.fixture(autouse=True)
def ros_domain(request):
    """A private domain id for every test marked ``ros``."""
    if request.node.get_closest_marker("ros") is None:
        yield None
        return
    with private_domain() as domain:
        yield domain
