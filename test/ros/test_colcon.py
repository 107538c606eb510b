"""colcon (from PyPI) builds the package as ament_python and its executables run like ``ros2 run``.

colcon silently falls back to a plain ``python`` package when package.xml does not
validate (e.g. a bad maintainer email); the install tree then looks almost the same, so
the package type colcon identified is checked from its log and from the
``ament_prefix_path`` hook only ament_python packages get. A deliberately broken copy
proves the check catches the fallback.
"""
from __future__ import annotations

import ast
import os
import py_compile
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from rclpy.event_handler import PublisherEventCallbacks  # noqa: E402
from ruamel.yaml import YAML  # noqa: E402
from std_msgs.msg import Bool  # noqa: E402

from mdslip_ros import bag  # noqa: E402

from .ros_procs import Proc, processes, ros_context, spin_until  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
COLCON = Path(sys.executable).parent / "colcon"
PKG = "mdslip_ros"
_SKIP = shutil.ignore_patterns(".venv", ".git", "__pycache__", "*.egg-info", "out", "build",
                               "install", "log", ".pytest_cache", ".ruff_cache", "*.mcap")


def console_scripts() -> list[str]:
    """Console script names declared in setup.py."""
    text = (REPO / "setup.py").read_text()
    return re.findall(r'"(\w+) = [\w.]+:main"', text)


def colcon_build(ws: Path, edit=None) -> subprocess.CompletedProcess:
    """Copy the repo to ``ws/src/mdslip_ros`` (``edit(src)`` may alter it) and build it."""
    src = ws / "src" / PKG
    shutil.copytree(REPO, src, ignore=_SKIP)
    if edit:
        edit(src)
    return subprocess.run([COLCON, "build", "--base-paths", "src"], cwd=ws, capture_output=True,
                          text=True, timeout=240, stdin=subprocess.DEVNULL)


def identified_type(ws: Path) -> str:
    """The package type colcon identified, from its build log."""
    log = (ws / "log" / "latest_build" / "logger_all.log").read_text()
    found = re.search(rf"Package '[^']*' with type '([\w.]+)' and name '{PKG}'", log)
    return found.group(1) if found else ""


def sourced_env(ws: Path) -> dict:
    """The environment after ``. install/setup.sh``, as a ROS user has it."""
    out = subprocess.run(["sh", "-c", ". ./install/setup.sh && env -0"], cwd=ws,
                         capture_output=True, check=True, timeout=60).stdout
    return dict(item.split("=", 1) for item in out.decode().split("\0") if "=" in item)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp("colcon_ws")
    result = colcon_build(ws)
    assert result.returncode == 0, result.stdout + result.stderr
    return ws


def test_built_as_ament_python(workspace):
    prefix = workspace / "install" / PKG
    assert identified_type(workspace) == "ros.ament_python"
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / PKG).is_file()
    assert (prefix / "share" / PKG / "package.xml").is_file()
    assert (prefix / "share" / PKG / "hook" / "ament_prefix_path.dsv").is_file()
    scripts = console_scripts()
    assert {"simulator", "stance_controller", "apex_planner", "terrain", "recorder",
            "stack"} <= set(scripts)
    for name in scripts:
        exe = prefix / "lib" / PKG / name
        assert exe.is_file() and os.access(exe, os.X_OK), name


def test_invalid_maintainer_email_is_caught(tmp_path):
    """The checks above fail for the plain-python fallback colcon builds silently."""
    def break_email(src):
        xml = src / "package.xml"
        xml.write_text(re.sub(r'email="[^"]*"', 'email="not-an-email"', xml.read_text()))

    result = colcon_build(tmp_path, break_email)
    assert result.returncode == 0  # colcon does not complain ...
    assert identified_type(tmp_path) == "python"  # ... but it is no longer ament_python
    assert not (tmp_path / "install" / PKG / "share" / PKG / "hook" /
                "ament_prefix_path.dsv").exists()


def test_sourced_install_is_used(workspace):
    """After sourcing, the ament index and Python both resolve to the colcon install."""
    env = sourced_env(workspace)
    code = ("from ament_index_python.packages import get_package_prefix as g; import mdslip_ros;"
            f"print(g('{PKG}')); print(mdslip_ros.__file__)")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=workspace, capture_output=True,
                         text=True, check=True, timeout=60).stdout.split()
    prefix = workspace / "install" / PKG
    assert Path(out[0]) == prefix
    assert Path(out[1]).is_relative_to(prefix)


def test_installed_recorder_runs_like_ros2_run(workspace, tmp_path):
    """``<prefix>/lib/mdslip_ros/recorder --ros-args ...`` joins the private domain and records."""
    env = sourced_env(workspace)
    exe = workspace / "install" / PKG / "lib" / PKG / "recorder"
    out = tmp_path / "bag"
    sent = 25
    with ros_context() as (ctx, executor), processes() as procs:
        node = rclpy.create_node("colcon_probe", context=ctx)
        executor.add_node(node)
        matched = []
        pub = node.create_publisher(Bool, "/colcon_probe", 100, event_callbacks=(
            PublisherEventCallbacks(matched=lambda s: matched.append(s.current_count))))
        procs.append(Proc([exe, "--ros-args", "-r", "__node:=colcon_recorder",
                           "-p", f"output:={out}", "-p", "topics:=[/colcon_probe]"],
                          tmp_path / "log", env=env))
        assert spin_until(executor, lambda: matched and matched[-1] > 0, 60), \
            f"the installed recorder never subscribed to /colcon_probe:\n{procs[0].output()}"
        assert spin_until(executor, lambda: "colcon_recorder" in node.get_node_names(), 60), \
            f"node colcon_recorder (remapped name) never seen: {node.get_node_names()}"
        for i in range(sent):
            pub.publish(Bool(data=i % 2 == 0))
        assert procs[0].stop() == 0, procs[0].output()
        node.destroy_node()
    assert bag.topic_counts(out) == {"/colcon_probe": sent}
    assert [m.msg.data for m in bag.read_bag(out)] == [i % 2 == 0 for i in range(sent)]


def test_installed_terrain_publishes_like_ros2_run(workspace, tmp_path):
    """``ros2 run mdslip_ros terrain``: the executable is found through the ament index of
    the sourced workspace and publishes the latched terrain profile on the private domain."""
    from mdslip_ros import topics

    env = sourced_env(workspace)
    find = ("from ament_index_python.packages import get_package_prefix as g;"
            f"print(g('{PKG}'))")
    prefix = Path(subprocess.run([sys.executable, "-c", find], env=env, cwd=workspace,
                                 capture_output=True, text=True, check=True,
                                 timeout=60).stdout.strip())
    exe = prefix / "lib" / PKG / "terrain"
    profiles = []
    with ros_context() as (ctx, executor), processes() as procs:
        node = rclpy.create_node("colcon_terrain_probe", context=ctx)
        executor.add_node(node)
        node.create_subscription(topics.TYPES[topics.TERRAIN_PROFILE], topics.TERRAIN_PROFILE,
                                 profiles.append, topics.QOS[topics.TERRAIN_PROFILE])
        procs.append(Proc([exe, "--ros-args", "-p", "terrain:=flat", "-p", "flat_height:=0.25"],
                          tmp_path / "log", env=env))
        assert spin_until(executor, lambda: profiles, 60), \
            f"no latched {topics.TERRAIN_PROFILE} from the installed terrain node:\n" \
            f"{procs[0].output()}"
        node.destroy_node()
    heights = {p.pose.position.z for p in profiles[0].poses}
    assert heights == {0.25} and profiles[0].header.frame_id == topics.WORLD_FRAME


def launch_references(path: Path) -> tuple[set, list]:
    """Executables (GRAPH and ``executable=`` literals) and path parts a launch file names."""
    tree = ast.parse(path.read_text())
    exes, parts = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
                getattr(t, "id", "") == "GRAPH" for t in node.targets):
            exes |= {e.value for e in node.value.elts}
        elif isinstance(node, ast.keyword) and node.arg == "executable" and isinstance(
                node.value, ast.Constant):
            exes.add(node.value.value)
        elif isinstance(node, ast.Constant) and str(node.value).endswith(".yaml"):
            parts.append(node.value)
    return exes, parts


def test_installed_launch_file_references_exist(workspace):
    """The launch file cannot run here (no launch/launch_ros on PyPI): it is compiled and
    every executable and parameter file it names is checked in the colcon install."""
    share = workspace / "install" / PKG / "share" / PKG
    launch_file = share / "launch" / "hopper.launch.py"
    py_compile.compile(str(launch_file), cfile=str(workspace / "launch.pyc"), doraise=True)
    exes, yamls = launch_references(launch_file)
    assert {"terrain", "simulator", "stance_controller", "apex_planner", "recorder"} <= exes
    for exe in exes:
        assert (workspace / "install" / PKG / "lib" / PKG / exe).is_file(), exe
    assert yamls == ["hopper.yaml"]
    config = YAML(typ="safe").load((share / "config" / "hopper.yaml").read_text())
    for exe in exes - {"recorder"}:  # every graph node finds its ros__parameters
        keys = [k for k in (exe, f"/{exe}", f"/**/{exe}", "/**") if k in config]
        assert keys and "ros__parameters" in config[keys[0]], exe
