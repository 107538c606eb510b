# mdslip ROS 2 stack parameters (ros__parameters per node).  SI units, REP 103/105.
# Robot: 10 kg, 1 m leg, k = 36 and c = 0.96 dimensionless (paper Table 1).  Every node that
# models the robot must get the same robot block.  Float parameters accept integers (1 = 1.0).
# use_sim_time comes from the launch argument (default true: the simulator's /clock is the
# one time base of every stamp).  Node keys /**/<name> match the node in any namespace
# (namespace:=h1).  QoS can be overridden per topic with
# qos_overrides./<topic>.<publisher|subscription>.<history|depth|reliability>.
/**:
  ros__parameters:
    mass: 10.0
    rest_length: 1.0
    stiffness: 3531.6            # N/m   -> k = stiffness * rest_length / (mass * gravity) = 36
    damping: 30.068082745662384  # N s/m -> c = damping * sqrt(rest_length / gravity) / mass = 0.96
    gravity: 9.81

/**/simulator:
  ros__parameters:
    autostart: true              # false: wait for the lifecycle transitions (the launch file)
    diagnostic_period: 1.0       # s, heartbeat on /diagnostics (steady clock)
    leg_joint: leg
    hip_joint: hip
    leg_actuator_joint: leg_actuator
    control_rate: 1000.0         # Hz; one lockstep sample per tick (plus events)
    real_time_factor: 0.0        # 0 = lockstep sim time (deterministic)
    lockstep_timeout: 1.0        # s of wall time before a sample is advanced without its answer
    command_timeout: 0.05        # s of sim time a command stays valid; then the safe command
    command_source: leg_command  # leg_command | ros2_control (real-time mode only)
    initial_apex_z: 1.5          # m
    initial_apex_xdot: 6.89      # m/s (2.2 sqrt(g r0))
    reset_on_fall: true
    max_strides: 0               # 0 = run until stopped
    dr_act_stroke: 0.0           # m, 0 = ideal actuator
    tau_max: 0.0                 # N m, 0 = ideal motor
    noise_position_std: 0.0
    noise_velocity_std: 0.0
    noise_seed: 0
    control_delay: 0             # samples
    terrain_timeout: 2.0
    state_rate: 200.0
    marker_rate: 30.0

/**/stance_controller:
  ros__parameters:
    autostart: true
    diagnostic_period: 1.0
    leg_joint: leg
    hip_joint: hip
    leg_actuator_joint: leg_actuator
    model: MDSLIP
    theta_td_default: 0.25
    watchdog_timeout: 0.25
    hip_mode: position_and_effort  # position_and_effort | position (SLIP); effort is refused
    flight_retract: 0.0  # [m] leg shortened from liftoff to apex (a leg with mass); 0 = the paper

/**/command_guard:
  ros__parameters:
    autostart: true
    diagnostic_period: 1.0
    leg_joint: leg
    hip_joint: hip
    leg_actuator_joint: leg_actuator
    command_timeout: 0.05          # s: no new hopper/leg_command this long -> safe command
    hip_mode: position_and_effort  # position_and_effort | position (SLIP only)

/**/apex_planner:
  ros__parameters:
    autostart: true
    diagnostic_period: 1.0
    model: MDSLIP
    planner_mode: blind          # blind | terrain | fixed
    spare: symmetric
    target_z: 1.5
    target_xdot: 6.89
    fixed_theta_td: 0.25
    fixed_C0: 0.0
    fixed_C1: 0.0
    fixed_alpha: 0.0
    friction: 0.0                # ground mu: contact-feasible plans only; 0 = off (paper)
    apex_correction: 0.0         # gain of the aim correction by the apex misses; 0 = off

/**/terrain:
  ros__parameters:
    autostart: true
    diagnostic_period: 1.0
    terrain: paper               # paper | flat | csv
    terrain_number: 3
    flat_height: 0.0
    csv_path: ""
    profile_start: -2.0
    profile_length: 400.0
    profile_spacing: 0.02

/**/mujoco_driver:   # stack --plant mujoco / plant:=mujoco (the MuJoCo robot of urdf/hopper.urdf)
  ros__parameters:
    autostart: true
    diagnostic_period: 1.0
    control_rate: 1000.0  # Hz
    real_time_factor: 0.0
    lockstep_timeout: 1.0  # s
    initial_apex_z: 1.5  # m
    initial_apex_xdot: 6.89  # m/s
    reset_on_fall: true
    max_strides: 0
    terrain_timeout: 2.0  # s
    start_settle: 1.0  # s
    state_rate: 200.0  # Hz
    hip_mode: position_and_effort
    leg_mass_fraction: 0.05
    friction: 0.8
    tau_max: 500.0  # N m
    servo_bandwidth: 40.0  # Hz
    reflected_mass: 5.0  # kg
    hip_bandwidth: 15.0  # Hz
    timestep: 0.00025  # s
    contact_timeconst: 0.001  # s
    contact_dampratio: 1.0
    contact_threshold: 5.0  # N
    debounce: 0.0  # s
    event_stamp: contact
