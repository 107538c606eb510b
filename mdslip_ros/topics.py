"""The mdslip topic contract: names, message types, QoS, joint names and array layouts.

Every node and every external driver uses these constants; ``docs/ros.md`` is
the human-readable table of the same contract.  All quantities are SI and the
frames follow REP 103/105: the paper's horizontal ``y`` is ROS ``x`` (forward),
``z`` is up, the body frame is ``base_link`` and the world frame ``odom``.

Lockstep sampling (who answers whom)
------------------------------------
* every control tick the simulator publishes ``LEG_STATE`` (plus ``ODOM``,
  ``CONTACT``); the stance controller answers with one ``LEG_COMMAND`` whose
  ``header.stamp`` equals the leg state's stamp;
* at touchdown / liftoff the simulator publishes ``TOUCHDOWN`` / ``LIFTOFF`` (a
  leg state at the event time, not repeated on ``LEG_STATE``); the controller
  answers it with a ``LEG_COMMAND`` carrying the event's stamp;
* at an apex the simulator publishes ``APEX``; the planner answers with ``PLAN``
  (same stamp), and the controller answers the plan with a flight
  ``LEG_COMMAND`` (same stamp) that sets the new touchdown angle.
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry, Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from visualization_msgs.msg import MarkerArray

# frames (REP 105) ---------------------------------------------------------------
WORLD_FRAME = "odom"
BODY_FRAME = "base_link"

# joints --------------------------------------------------------------------------
LEG_JOINT = "leg"                  #: prismatic, leg length r [m] (toe to hip)
HIP_JOINT = "hip"                  #: revolute, leg angle theta from vertical [rad], + toe ahead
LEG_ACTUATOR_JOINT = "leg_actuator"  #: prismatic series actuator, dr_act [m]
STATE_JOINTS = (LEG_JOINT, HIP_JOINT)
COMMAND_JOINTS = (LEG_ACTUATOR_JOINT, HIP_JOINT)

# topics: name -> message type ------------------------------------------------
# Names are relative (resolved in the node's namespace: ``--ros-args -r __ns:=/h1`` moves a
# whole hopper to /h1/...), except /diagnostics and /clock, which are global by convention.
ODOM = "hopper/odom"                 #: Odometry, body pose/twist in odom
LEG_STATE = "hopper/joint_states"    #: JointState [leg, hip]: position r, theta;
#                                       velocity rdot, thetadot; effort leg force F, hip tau
CONTACT = "hopper/contact"           #: Bool, True in stance
TOUCHDOWN = "hopper/touchdown"       #: JointState (as LEG_STATE) at the touchdown instant
LIFTOFF = "hopper/liftoff"           #: JointState (as LEG_STATE) at the liftoff instant
APEX = "hopper/apex"                 #: Odometry at the apex (pose.z = z_a, twist.x = ydot_a)
LEG_COMMAND = "hopper/leg_command"   #: JointState [leg_actuator, hip]: position dr_act,
#                                       theta_ref; effort 0, tau (stamped, lockstep key)
ESTOP = "hopper/estop"               #: Bool, latched: true = emergency stop, false = release
LEG_ACTUATOR_COMMANDS = "leg_actuator_controller/commands"  #: Float64MultiArray [dr_act m]
HIP_POSITION_COMMANDS = "hip_position_controller/commands"  #: Float64MultiArray [theta rad]
HIP_EFFORT_COMMANDS = "hip_effort_controller/commands"      #: Float64MultiArray [tau N m]
PLAN = "apex_planner/plan"           #: JointState, name = PLAN_FIELDS[model], position = values
PREDICTED_APEX = "apex_planner/predicted_apex"  #: Odometry, the apex the plan aims at
TARGET_APEX = "apex_planner/target_apex"        #: Odometry, request a new target apex
TERRAIN_PROFILE = "terrain/profile"  #: Path, poses (x = horizontal, z = ground height)
TERRAIN_MARKERS = "terrain/markers"  #: MarkerArray, static ground line strip
HOPPER_MARKERS = "hopper/markers"    #: MarkerArray, body sphere and leg line
DIAGNOSTICS = "/diagnostics"         #: DiagnosticArray (global, diagnostic_updater convention)
CLOCK = "/clock"                     #: Clock, sim time (published by the simulator)
RESET_SERVICE = "simulator/reset"    #: std_srvs/Trigger, reset to the initial apex

#: ros2_control forward command streams (forward_command_controller/ForwardCommandController,
#: one joint and one interface each) per controller ``hip_mode``
HIP_MODES = {
    "position_and_effort": (HIP_POSITION_COMMANDS, HIP_EFFORT_COMMANDS),
    "effort": (HIP_EFFORT_COMMANDS,),
    "position": (HIP_POSITION_COMMANDS,),
}
CONTROLLER_COMMANDS = (LEG_ACTUATOR_COMMANDS, HIP_POSITION_COMMANDS, HIP_EFFORT_COMMANDS)

TYPES = {
    ODOM: Odometry, LEG_STATE: JointState, CONTACT: Bool, TOUCHDOWN: JointState,
    LIFTOFF: JointState, APEX: Odometry, LEG_COMMAND: JointState, ESTOP: Bool,
    LEG_ACTUATOR_COMMANDS: Float64MultiArray, HIP_POSITION_COMMANDS: Float64MultiArray,
    HIP_EFFORT_COMMANDS: Float64MultiArray, PLAN: JointState, PREDICTED_APEX: Odometry,
    TARGET_APEX: Odometry, TERRAIN_PROFILE: Path, TERRAIN_MARKERS: MarkerArray,
    HOPPER_MARKERS: MarkerArray, DIAGNOSTICS: DiagnosticArray, CLOCK: Clock,
}

#: PLAN field names per model; units theta_td [rad], C0 [m/s], C1 [rad], alpha [W]
PLAN_FIELDS = {
    "MDSLIP": ("theta_td", "C0", "C1"),
    "TDSLIP": ("theta_td", "alpha"),
    "SLIP": ("theta_td",),
}
PLAN_UNITS = {"theta_td": "rad", "C0": "m/s", "C1": "rad", "alpha": "W"}


# QoS -----------------------------------------------------------------------------
def _qos(depth: int, reliable: bool = True, latched: bool = False) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


STATE_QOS = _qos(50)             #: state and events: reliable so lockstep never loses a tick
COMMAND_QOS = _qos(50)           #: commands and plans: reliable
#: terrain profile, static markers, e-stop, plans (a controller that starts late gets the plan)
LATCHED_QOS = _qos(1, latched=True)
MARKER_QOS = _qos(5, reliable=False)  #: moving markers, best effort
DIAGNOSTICS_QOS = _qos(50)
CLOCK_QOS = _qos(1, reliable=False)  #: what rclpy's TimeSource subscribes with

QOS = {
    ODOM: STATE_QOS, LEG_STATE: STATE_QOS, CONTACT: STATE_QOS, TOUCHDOWN: STATE_QOS,
    LIFTOFF: STATE_QOS, APEX: STATE_QOS, LEG_COMMAND: COMMAND_QOS, ESTOP: LATCHED_QOS,
    LEG_ACTUATOR_COMMANDS: COMMAND_QOS, HIP_POSITION_COMMANDS: COMMAND_QOS,
    HIP_EFFORT_COMMANDS: COMMAND_QOS, PLAN: LATCHED_QOS, PREDICTED_APEX: STATE_QOS,
    TARGET_APEX: COMMAND_QOS, TERRAIN_PROFILE: LATCHED_QOS, TERRAIN_MARKERS: LATCHED_QOS,
    HOPPER_MARKERS: MARKER_QOS, DIAGNOSTICS: DIAGNOSTICS_QOS, CLOCK: CLOCK_QOS,
}



def qos(name: str) -> QoSProfile:
    """A fresh copy of the contract QoS of topic ``name`` (QoS overrides may change it)."""
    q = QOS[name]
    return QoSProfile(history=q.history, depth=q.depth, reliability=q.reliability,
                      durability=q.durability)


def volatile(name: str) -> QoSProfile:
    """The contract QoS of ``name`` with VOLATILE durability (matches any writer)."""
    q = qos(name)
    q.durability = DurabilityPolicy.VOLATILE
    return q


#: topics the recorder writes by default: everything published on a stack run except the
#: ros2_control forward command streams, which repeat hopper/leg_command (and which the
#: controller only sends while someone subscribes to them)
RECORDED = tuple(t for t in TYPES if t not in (CLOCK, *CONTROLLER_COMMANDS)) + (CLOCK,)
