"""Launch the mdslip hopper graph (one process per node) with config/hopper.yaml.

    ros2 launch mdslip_ros hopper.launch.py [params_file:=...] [record:=true] [bag:=<dir>]

Starts terrain, simulator, stance_controller and apex_planner (the same graph the
``stack`` executable runs in one process) and, with ``record:=true``, the recorder.
Every node reads its ``ros__parameters`` from ``params_file``.
Needs the ROS ``launch`` / ``launch_ros`` packages (a ROS install; they are not on PyPI).
"""
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

PACKAGE = "mdslip_ros"
GRAPH = ("terrain", "simulator", "stance_controller", "apex_planner")
"""Executables of the hopper graph; each node is named after its executable."""


def _node(executable, params, **kwargs):
    return Node(package=PACKAGE, executable=executable, name=executable,
                parameters=[params], output="screen", emulate_tty=True, **kwargs)


def generate_launch_description():
    params = LaunchConfiguration("params_file")
    args = [
        DeclareLaunchArgument(
            "params_file",
            default_value=PathJoinSubstitution([FindPackageShare(PACKAGE), "config",
                                                "hopper.yaml"]),
            description="YAML file with the nodes' ros__parameters"),
        DeclareLaunchArgument("record", default_value="false",
                              description="also run the recorder (rosbag2, MCAP)"),
        DeclareLaunchArgument("bag", default_value="",
                              description="bag directory for the recorder (empty: mdslip_<time>)"),
    ]
    nodes = [_node(exe, params) for exe in GRAPH]
    recorder = Node(package=PACKAGE, executable="recorder", name="recorder",
                    parameters=[params, {"output": LaunchConfiguration("bag")}],
                    output="screen", emulate_tty=True, sigterm_timeout="10",
                    condition=IfCondition(LaunchConfiguration("record")))
    return LaunchDescription(args + nodes + [recorder])
