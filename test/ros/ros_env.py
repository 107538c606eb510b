"""The ROS environment of the tests and the ROS benchmarks, set on import: DDS on
loopback, a private ROS domain id for the process, an rcl log dir, the venv's ament index."""
import os
import tempfile

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(101 + os.getpid() % 100))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="mdslip_roslog_"))
_venv = os.environ.get("VIRTUAL_ENV") or os.path.dirname(os.path.dirname(os.sys.executable))
if _venv not in os.environ.get("AMENT_PREFIX_PATH", "").split(":"):
    os.environ["AMENT_PREFIX_PATH"] = ":".join(
        p for p in (_venv, os.environ.get("AMENT_PREFIX_PATH")) if p)
