"""Launch the mdslip hopper graph (one process per node) with config/hopper.yaml.

    ros2 launch mdslip_ros hopper.launch.py [use_sim_time:=true] [namespace:=h1]
        [params_file:=...] [record:=true] [bag:=<dir>] [plant:=analytic|mujoco]

Starts terrain, simulator, stance_controller, command_guard (the only publisher of the
ros2_control forward command streams) and apex_planner (the graph the ``stack``
executable runs in one process) as managed (lifecycle) nodes with
``autostart: false``, and drives each through configure and activate with
launch_ros's lifecycle support (ChangeState events, OnStateTransition handlers).
With ``record:=true`` the recorder runs too.  ``plant:=mujoco`` runs ``mujoco_driver`` (the
MuJoCo robot behind the ros2_control command streams) instead of the simulator.  Every node
reads its ``ros__parameters`` from ``params_file`` and gets ``use_sim_time`` from the launch
argument (default true: the simulator's /clock is the one time base; the simulator itself
paces on the steady clock either way).  ``namespace`` puts the whole hopper in a namespace
(topic names are relative) with its own /clock.

Path arguments (``params_file``, ``bag``) are passed as strings, never re-typed by
YAML (``bag:=2024`` is the directory "2024", not the integer 2024).
Needs the ROS ``launch`` / ``launch_ros`` packages (a ROS install; they are not on PyPI).
"""
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.events import matches_action
from launch.substitutions import EqualsSubstitution, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare
from lifecycle_msgs.msg import Transition

from launch import LaunchDescription

PACKAGE = "mdslip_ros"
GRAPH = ("terrain", "simulator", "stance_controller", "command_guard", "apex_planner")
"""Executables of the hopper graph; each node is named after its executable."""
PLANTS = {"analytic": "simulator", "mujoco": "mujoco_driver"}
"""``plant:=`` choice -> the plant's executable (one of them runs)."""


def _common():
    """Parameters every node gets besides the params file."""
    return {"use_sim_time": ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool)}


def _managed(executable, params):
    """A lifecycle node started unconfigured, then configured and activated by events (a
    plant only when ``plant:=`` chose it)."""
    plant = {exe: name for name, exe in PLANTS.items()}.get(executable)
    when = {} if plant is None else {"condition": IfCondition(EqualsSubstitution(
        LaunchConfiguration("plant"), plant))}
    node = LifecycleNode(package=PACKAGE, executable=executable, name=executable,
                         namespace=LaunchConfiguration("namespace"),
                         parameters=[params, {**_common(), "autostart": False}],
                         ros_arguments=["-r", ["/clock:=", _clock()]],
                         output="screen", emulate_tty=True, **when)
    configure = EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                            transition_id=Transition.TRANSITION_CONFIGURE),
                          **when)
    activate = RegisterEventHandler(OnStateTransition(
        target_lifecycle_node=node, goal_state="inactive",
        entities=[EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                              transition_id=Transition.TRANSITION_ACTIVATE))]))
    return [node, activate, configure]


def _clock():
    """/clock of the hopper: ``<namespace>/clock`` (``/clock`` in the root namespace)."""
    return PathJoinSubstitution(["/", LaunchConfiguration("namespace"), "clock"])


def generate_launch_description():
    params = LaunchConfiguration("params_file")
    args = [
        DeclareLaunchArgument(
            "params_file",
            default_value=PathJoinSubstitution([FindPackageShare(PACKAGE), "config",
                                                "hopper.yaml"]),
            description="YAML file with the nodes' ros__parameters"),
        DeclareLaunchArgument("use_sim_time", default_value="true",
                              description="every node uses the simulator's /clock (the "
                              "simulator itself paces on the steady clock either way)"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the whole hopper (relative topics)"),
        DeclareLaunchArgument("record", default_value="false",
                              description="also run the recorder (rosbag2, MCAP)"),
        DeclareLaunchArgument("bag", default_value="",
                              description="bag directory for the recorder (empty: mdslip_<time>)"),
        DeclareLaunchArgument("plant", default_value="analytic", choices=list(PLANTS),
                              description="the hopper: the analytic simulator or the MuJoCo "
                              "robot (mujoco_driver, ros2_control command streams)"),
    ]
    actions = [a for exe in (*GRAPH, PLANTS["mujoco"]) for a in _managed(exe, params)]
    recorder = Node(package=PACKAGE, executable="recorder", name="recorder",
                    namespace=LaunchConfiguration("namespace"),
                    parameters=[{**_common(),
                                 "output": ParameterValue(LaunchConfiguration("bag"),
                                                          value_type=str)}],
                    ros_arguments=["-r", ["/clock:=", _clock()]],
                    output="screen", emulate_tty=True, sigterm_timeout="10",
                    condition=IfCondition(LaunchConfiguration("record")))
    return LaunchDescription(args + actions + [recorder])
