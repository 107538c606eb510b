"""Test environment: DDS on loopback, a private ROS domain per run, rcl log dir."""
import os
import tempfile

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(101 + os.getpid() % 100))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="mdslip_roslog_"))
os.environ.setdefault("MPLBACKEND", "Agg")
_venv = os.environ.get("VIRTUAL_ENV") or os.path.dirname(os.path.dirname(os.sys.executable))
if _venv not in os.environ.get("AMENT_PREFIX_PATH", "").split(":"):
    os.environ["AMENT_PREFIX_PATH"] = ":".join(
        p for p in (_venv, os.environ.get("AMENT_PREFIX_PATH")) if p)
