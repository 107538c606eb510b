"""The declared parameters of every node of the stack (:class:`mdslip_ros.params.Spec`).

Each node declares its own tuple from here (``SPECS``); :func:`node_specs` gathers them
for the ``--params-file`` checker (:mod:`mdslip_ros.paramfile`).  The specs live below
both the nodes and the checker, so neither imports the other (the checker used to
import every node, and every node's entry point imported the checker: a cycle).
Units are in each description (SI).
"""
from __future__ import annotations

from . import topics
from .params import JOINTS, MANAGED, MODEL, ROBOT, Spec

GUARD_HIP_MODES = ("position_and_effort", "position")

SIMULATOR = ROBOT + JOINTS + (
    Spec("control_rate", 1000.0, "control (sample) rate [Hz]", 1.0, 1e6, read_only=True),
    Spec("real_time_factor", 0.0, "0 = lockstep sim time; > 0 follow the wall clock scaled "
         "by this factor with the latest command", 0.0, 1000.0, read_only=True),
    Spec("lockstep_timeout", 1.0, "wall time a lockstep sample waits for its answer [s]",
         1e-3, 600.0),
    Spec("command_timeout", 0.05, "sim time a command stays valid after the sample it answers; "
         "older, the safe command acts [s]", 1e-4, 600.0),
    Spec("command_source", "leg_command", "commands from hopper/leg_command (stamped) or from "
         "the ros2_control forward command streams (real-time mode only)",
         choices=("leg_command", "ros2_control"), read_only=True),
    Spec("initial_apex_z", 1.2, "initial (and reset) apex height above z = 0 [m]", 1e-3, 1e3),
    Spec("initial_apex_xdot", 3.13, "initial (and reset) apex forward speed [m/s]", 0.0, 1e3),
    Spec("reset_on_fall", True, "reset to the initial apex after a fall"),
    Spec("max_strides", 0, "stop after this many apexes (0 = run forever)", 0, 10**9),
    Spec("dr_act_stroke", 0.0, "actuator stroke limit, largest abs(dr_act) [m] (0 = unlimited)",
         0.0, 1e3),
    Spec("tau_max", 0.0, "hip torque saturation, largest abs(tau) [N m] (0 = unlimited)",
         0.0, 1e9),
    Spec("noise_position_std", 0.0, "std of noise on published r [m] and theta [rad]", 0.0, 10.0),
    Spec("noise_velocity_std", 0.0, "std of noise on published rdot [m/s] and thetadot [rad/s]",
         0.0, 100.0),
    Spec("noise_seed", 0, "seed of the sensor noise generator", 0, 2**31 - 1),
    Spec("control_delay", 0, "commands act this many samples late", 0, 1000),
    Spec("terrain_timeout", 2.0, "wall time to wait for /terrain/profile before starting on "
         "flat ground [s]", 0.0, 600.0),
    Spec("state_rate", 200.0, "rate of /hopper/odom, /hopper/contact and /clock in sim time "
         "[Hz] (the leg state goes out every control tick)", 1e-3, 1e6),
    Spec("marker_rate", 30.0, "RViz hopper marker rate in sim time [Hz] (0 = off)", 0.0, 1e3),
)


STANCE_CONTROLLER = ROBOT + JOINTS + (
    MODEL,
    Spec("theta_td_default", 0.25, "touchdown angle used before the first plan [rad]",
         -1.5, 1.5),
    Spec("watchdog_timeout", 0.25, "stance leg state older than this (steady clock) gives the "
         "safe command [s]", 1e-4, 60.0),
    Spec("hip_mode", "position_and_effort", "hip actuation of the robot: "
         "position_and_effort = hip position in flight (theta_ref) and effort in stance "
         "(tau); effort = torque only (refused: no flight hold law); position = angle only "
         "(SLIP: no stance torque)", choices=tuple(topics.HIP_MODES), read_only=True),
    Spec("flight_retract", 0.0, "leg shortening from liftoff to the apex, so the toe of a leg "
         "with mass clears the ground while the hip swings to theta_td; back to the rest "
         "length from the apex (the plan) on [m]; 0 = the paper's massless leg", 0.0, 0.5,
         read_only=True),
)


APEX_PLANNER = ROBOT + (
    MODEL,
    Spec("planner_mode", "blind", "deadbeat on flat ground, deadbeat on the terrain profile, "
         "or fixed open-loop controls", choices=("blind", "terrain", "fixed")),
    Spec("spare", "symmetric", "MD-SLIP spare degree of freedom rule",
         choices=("symmetric", "C0=0", "C1=0", "min-change"), read_only=True),
    Spec("target_z", 1.2, "target apex height above z = 0 [m]", 1e-3, 1e3),
    Spec("target_xdot", 3.13, "target apex forward speed [m/s]", 1e-3, 1e3),
    Spec("fixed_theta_td", 0.25, "fixed-mode touchdown angle [rad]", -1.5, 1.5),
    Spec("fixed_C0", 0.0, "fixed-mode MD-SLIP C0 [m/s]", -1e3, 1e3),
    Spec("fixed_C1", 0.0, "fixed-mode MD-SLIP C1 [rad]", -1.5, 1.5),
    Spec("fixed_alpha", 0.0, "fixed-mode TD-SLIP alpha [W]", -1e6, 1e6),
    Spec("friction", 0.0, "ground friction coefficient mu: plans only contact-feasible "
         "strides (|T| <= mu N); 0 = off, the paper's bilateral contact", 0.0, 1e3,
         read_only=True),
    Spec("apex_correction", 0.0, "gain of the apex-to-apex correction of the aim by the "
         "integrated apex errors, for a plant the model does not describe exactly "
         "(mdslip_core.analysis.apex_correction); 0 = off", 0.0, 1.0, read_only=True),
)


TERRAIN = ROBOT + (
    Spec("terrain", "paper", "terrain source", choices=("paper", "flat", "csv"), read_only=True),
    Spec("terrain_number", 1, "paper terrain number (Fig 11)", 1, 7, read_only=True),
    Spec("flat_height", 0.0, "height of the flat terrain [m]", -1e3, 1e3, read_only=True),
    Spec("csv_path", "", "CSV file of (y, z) samples in metres", read_only=True),
    Spec("profile_start", -2.0, "first profile sample [m]", -1e5, 1e5, read_only=True),
    Spec("profile_length", 400.0, "profile length [m]", 1e-3, 1e6, read_only=True),
    Spec("profile_spacing", 0.02, "profile sample spacing [m]", 1e-4, 10.0, read_only=True),
)


COMMAND_GUARD = JOINTS + (
    Spec("command_timeout", 0.05, "a silent controller (no new hopper/leg_command for this "
         "long, steady clock, robot time only; or leg states this far past the newest "
         "command's stamp, in the time base) gets the safe command on the streams [s]",
         1e-3, 60.0, read_only=True),
    Spec("hip_mode", "position_and_effort", "hip forward command stream(s) to publish: both "
         "(position in flight, effort in stance) or position only (SLIP)",
         choices=GUARD_HIP_MODES, read_only=True),
)


MUJOCO_DRIVER = ROBOT + (
    Spec("control_rate", 1000.0, "control (sample) rate [Hz]", 1.0, 1e5, read_only=True),
    Spec("real_time_factor", 0.0, "0 = lockstep sim time; > 0 follow the wall clock scaled "
         "by this factor with the held commands", 0.0, 1000.0, read_only=True),
    Spec("lockstep_timeout", 1.0, "wall time a lockstep sample waits for its answer [s]",
         1e-3, 600.0),
    Spec("initial_apex_z", 1.2, "initial (and reset) apex height above z = 0 [m]", 1e-3, 1e3),
    Spec("initial_apex_xdot", 3.13, "initial (and reset) apex forward speed [m/s]", 0.0, 1e3),
    Spec("reset_on_fall", True, "reset to the initial apex after a fall"),
    Spec("max_strides", 0, "stop after this many apexes (0 = run forever)", 0, 10**9),
    Spec("terrain_timeout", 2.0, "wall time to wait for terrain/profile before starting on "
         "flat ground (lockstep: and never before the peers are matched) [s]", 0.0, 600.0),
    Spec("start_settle", 1.0, "lockstep: wall time the peers must stay matched before the "
         "first sample (discovery is asymmetric, and the controller polls its stream "
         "subscribers) [s]", 0.0, 60.0),
    Spec("state_rate", 200.0, "rate of hopper/odom, hopper/contact and /clock in sim time [Hz]",
         1e-3, 1e6),
    Spec("hip_mode", "position_and_effort", "hip command interface(s): position_and_effort = "
         "position servo in flight, effort in stance (own contact sensing); effort; position",
         choices=tuple(topics.HIP_MODES), read_only=True),
    Spec("leg_mass_fraction", 0.05, "mass below the hip / body mass (URDF links rescaled)",
         1e-3, 0.5, read_only=True),
    Spec("friction", 0.8, "toe-ground Coulomb friction coefficient mu", 1e-3, 10.0,
         read_only=True),
    Spec("tau_max", 500.0, "hip motor torque limit [N m]", 1e-3, 1e6, read_only=True),
    Spec("servo_bandwidth", 40.0, "leg actuator position servo natural frequency (critically "
         "damped) [Hz]", 0.01, 1e4, read_only=True),
    Spec("reflected_mass", 5.0, "leg actuator reflected (armature) mass [kg]", 1e-4, 1e5,
         read_only=True),
    Spec("hip_bandwidth", 15.0, "hip position servo natural frequency in flight [Hz]", 0.01,
         1e4, read_only=True),
    Spec("timestep", 2.5e-4, "MuJoCo physics step [s] (the control period must be a whole "
         "number of them)", 1e-6, 0.01, read_only=True),
    Spec("contact_timeconst", 0.001, "soft contact time constant (MuJoCo solref[0]) [s]", 1e-5,
         1.0, read_only=True),
    Spec("contact_dampratio", 1.0, "soft contact damping ratio (MuJoCo solref[1])", 0.01, 100.0,
         read_only=True),
    Spec("contact_threshold", 5.0, "toe touch force that counts as contact [N]", 0.0, 1e6,
         read_only=True),
    Spec("debounce", 0.0, "a contact change counts once it held this long [s]", 0.0, 1.0,
         read_only=True),
    Spec("event_stamp", "contact", "touchdown/liftoff stamp and state: the contact's true "
         "instant (buffered) or the detection", choices=("contact", "detection"),
         read_only=True),
)


def recorder_specs() -> tuple:
    """The recorder's parameters (imports :mod:`mdslip_ros.bag`, hence rosbags: the
    storage plugins are its choices)."""
    from .bag import STORAGES

    return (
        Spec("output", "", "bag directory to create (must not exist); empty: mdslip_<UTC time>",
             read_only=True),
        Spec("storage", "mcap", "rosbag2 storage plugin", choices=tuple(sorted(STORAGES)),
             read_only=True),
        Spec("topics", list(topics.RECORDED), "topics to record (relative names are resolved)",
             read_only=True),
        Spec("all_topics", False, "record every topic in the graph instead of 'topics'",
             read_only=True),
        Spec("discovery_period", 0.1, "graph poll period for late topics [s]", 0.01, 10.0,
             read_only=True),
        Spec("queue_depth", 1000, "subscription history depth per topic [messages]", 1, 100000,
             read_only=True),
        Spec("drain_quiet", 0.3, "on shutdown, stop after this long with no new message [s]",
             0.0, 10.0, read_only=True),
        Spec("flush_period", 0.5, "put what was recorded on disk this often (steady clock), so a "
             "killed recorder's bag can be reindexed [s]", 0.01, 3600.0, read_only=True),
        Spec("diagnostic_period", 1.0, "period of the heartbeat status on /diagnostics [s]",
             1e-3, 60.0, read_only=True),
    )


def node_specs() -> dict:
    """{node name: {parameter: Spec}} of every node of the stack (their declared specs;
    the recorder only where rosbags is installed)."""
    nodes = {"simulator": SIMULATOR + MANAGED, "stance_controller": STANCE_CONTROLLER + MANAGED,
             "apex_planner": APEX_PLANNER + MANAGED, "terrain": TERRAIN + MANAGED,
             "command_guard": COMMAND_GUARD + MANAGED, "mujoco_driver": MUJOCO_DRIVER + MANAGED}
    try:
        nodes["recorder"] = recorder_specs()
    except ImportError:  # the recorder (rosbags) is optional
        pass
    return {n: {s.name: s for s in specs} for n, specs in nodes.items()}
