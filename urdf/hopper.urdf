<?xml version="1.0"?>
<!--
  mdslip hopper: a point-mass body (base_link) with one telescopic leg on a hip.

  Frames follow REP 103: x forward (the direction of travel, the paper's y), y left,
  z up.  The hopper moves in the x-z plane; odom -> base_link comes from hopper/odom
  (or the driver's state estimate), not from this description.

  Joints (names are the defaults of the nodes' leg_joint / hip_joint /
  leg_actuator_joint parameters; use your own names there if they differ):

  * hip (revolute): the leg angle theta from the vertical.  theta > 0 puts the toe
    AHEAD of the hip (+x).  In REP 103 that is a rotation about -y, hence
    axis="0 -1 0": a positive joint position swings the toe forward.  A driver whose
    hip encoder counts the other way must negate position, velocity and effort.
  * leg (prismatic): the leg length r, hip to toe, along the leg (axis 0 0 -1 in the
    leg frame: positive = longer).  State only; the spring acts along it.
  * leg_actuator (prismatic): the series actuator dr_act that shifts the spring's rest
    length (r0 + dr_act).  It is a side branch of leg_link so that the leg joint alone
    gives the toe position.
-->
<robot name="mdslip_hopper">
  <link name="base_link">
    <inertial>
      <mass value="10.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <visual><geometry><sphere radius="0.075"/></geometry></visual>
  </link>

  <link name="leg_link">
    <inertial>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0042" ixy="0" ixz="0" iyy="0.0042" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
    </visual>
  </link>
  <joint name="hip" type="revolute">
    <parent link="base_link"/>
    <child link="leg_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <!-- theta > 0 = toe ahead (+x) = rotation about -y (REP 103) -->
    <axis xyz="0 -1 0"/>
    <limit lower="-1.5" upper="1.5" effort="500" velocity="50"/>
  </joint>

  <link name="toe_link">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.0033" ixy="0" ixz="0" iyy="0.0033" iyz="0" izz="0.00005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.4"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="leg" type="prismatic">
    <parent link="leg_link"/>
    <child link="toe_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.0" upper="1.2" effort="10000" velocity="20"/>
  </joint>

  <link name="actuator_link">
    <inertial>
      <mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/>
    </inertial>
  </link>
  <joint name="leg_actuator" type="prismatic">
    <parent link="leg_link"/>
    <child link="actuator_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.3" upper="0.3" effort="10000" velocity="5"/>
  </joint>

  <!--
    ros2_control: what the stack's command streams need (config/controllers.yaml).
    leg_actuator: command position (dr_act, from leg_actuator_controller).
    hip: command position (theta_ref in flight, hip_position_controller) and effort
         (tau in stance, hip_effort_controller): the stance_controller's hip_mode
         position_and_effort.  The hardware applies effort in stance and position in
         flight (its own contact sensing), or drops the interface it lacks (hip_mode
         effort / position).
    leg: state only (r, rdot, leg force); hip and leg together are what
         joint_state_broadcaster publishes for hopper/joint_states.
    mock_components/GenericSystem lets the controllers be wired without hardware;
    replace it with the robot's SystemInterface plugin.
  -->
  <ros2_control name="MdslipHopper" type="system">
    <hardware>
      <plugin>mock_components/GenericSystem</plugin>
    </hardware>
    <joint name="leg">
      <state_interface name="position"><param name="initial_value">1.0</param></state_interface>
      <state_interface name="velocity"/>
      <state_interface name="effort"/>
    </joint>
    <joint name="hip">
      <command_interface name="position">
        <param name="min">-1.5</param>
        <param name="max">1.5</param>
      </command_interface>
      <command_interface name="effort">
        <param name="min">-500</param>
        <param name="max">500</param>
      </command_interface>
      <state_interface name="position"/>
      <state_interface name="velocity"/>
      <state_interface name="effort"/>
    </joint>
    <joint name="leg_actuator">
      <command_interface name="position">
        <param name="min">-0.3</param>
        <param name="max">0.3</param>
      </command_interface>
      <state_interface name="position"/>
    </joint>
  </ros2_control>
</robot>
