# ros2_control controllers matching urdf/hopper.urdf and the stance_controller's command
# streams (stock controllers only; SI units, REP 103, hip axis: theta > 0 = toe ahead =
# rotation about -y, see the URDF).  In a namespace the streams are <ns>/<controller>/commands,
# as the stance_controller publishes them (relative names).
#
#   stance_controller stream            -> controller               -> joint/interface
#   leg_actuator_controller/commands    -> leg_actuator_controller  -> leg_actuator/position
#   hip_position_controller/commands    -> hip_position_controller  -> hip/position
#   hip_effort_controller/commands      -> hip_effort_controller    -> hip/effort
#
# command_guard publishes these streams (the stance_controller's stamped hopper/leg_command,
# forwarded; the safe command when the controller falls silent).  hip_mode (guard) says which
# hip stream(s) are sent: position_and_effort (both; the hardware uses position in flight,
# effort in stance) or position (SLIP only).  Load only the matching hip controller(s).
# Keys use the wildcard form /**/<node> so that the file applies in any namespace
# (ros2_control's controller_manager and controllers run under <ns>/ with -r __ns:=/<ns>).
/**/controller_manager:
  ros__parameters:
    update_rate: 1000  # Hz, the control_rate

    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster
    leg_actuator_controller:
      type: forward_command_controller/ForwardCommandController
    hip_position_controller:
      type: forward_command_controller/ForwardCommandController
    hip_effort_controller:
      type: forward_command_controller/ForwardCommandController

/**/joint_state_broadcaster:
  ros__parameters:
    joints: [leg, hip]
    interfaces: [position, velocity, effort]

/**/leg_actuator_controller:
  ros__parameters:
    joints: [leg_actuator]
    interface_name: position

/**/hip_position_controller:
  ros__parameters:
    joints: [hip]
    interface_name: position

/**/hip_effort_controller:
  ros__parameters:
    joints: [hip]
    interface_name: effort
