"""SI messages <-> dimensionless core values: the only place where units change.

Scales come from :class:`mdslip_core.units.RobotParams` (Table 1).  Packing
functions build the messages of :mod:`mdslip_ros.topics` from core values;
unpacking functions validate an incoming message and raise ``ValueError``
naming the bad field (the nodes turn that into a log line and a diagnostic).
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension

from mdslip_core.state import Apex, Command, PolarState
from mdslip_core.terrain import CsvTerrain, Flat
from mdslip_core.units import RobotParams, to_dimensionless, to_si

from . import topics

#: SI quantity of each plan field (see topics.PLAN_UNITS)
_CONTROL_QUANTITY = {"theta_td": "angle", "C0": "velocity", "C1": "angle", "alpha": "power"}


# scalars -------------------------------------------------------------------------------
#: Dimensionless -> SI and back (mdslip_core.units; ``power`` is the TD-SLIP alpha's unit).
si, core = to_si, to_dimensionless


# time ----------------------------------------------------------------------------------
def stamp_ns(t_core: float, p: RobotParams) -> int:
    """Dimensionless time -> integer nanoseconds of SI time (the lockstep key)."""
    return int(round(si(t_core, "time", p) * 1e9))


def to_stamp(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _set_stamp(stamp: Time, ns: int):
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def from_stamp(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _finite(name: str, values) -> list[float]:
    out = [float(v) for v in values]
    for i, v in enumerate(out):
        if not math.isfinite(v):
            raise ValueError(f"{name}[{i}] must be finite, got {v!r}")
    return out


def _by_name(msg: JointState, names: tuple[str, ...], field: str, what: str) -> list[float]:
    """Values of ``field`` ordered as ``names``; checks names, lengths and finiteness."""
    values = getattr(msg, field)
    got = list(msg.name)
    if got == list(names) and len(values) == len(names) and math.isfinite(sum(values)):
        return list(values)  # the usual message: right order, all finite
    if len(set(got)) != len(got) or set(got) != set(names):
        raise ValueError(f"{what}: joint names must be {list(names)}, got {got}")
    if len(values) != len(got):
        raise ValueError(f"{what}: {field} needs {len(got)} entries, got {len(values)}")
    vals = _finite(f"{what}.{field}", values)
    index = {n: i for i, n in enumerate(got)}
    return [vals[index[n]] for n in names]


# leg state (JointState [leg, hip]) -------------------------------------------------------
def leg_state_msg(x: PolarState, force: float, tau: float, ns: int, p: RobotParams,
                  out: JointState | None = None) -> JointState:
    """Leg state in SI: position (r m, theta rad), velocity (m/s, rad/s), effort (N, N m).

    ``out``: a message from an earlier call to refill (cheaper than a new one)."""
    s = p.scales
    msg = out or JointState(header=Header(frame_id=topics.BODY_FRAME),
                            name=list(topics.STATE_JOINTS))
    _set_stamp(msg.header.stamp, ns)
    msg.position = [x.r * s["length"], x.theta]
    msg.velocity = [x.rdot * s["velocity"], x.thetadot * s["angular_velocity"]]
    msg.effort = [force * s["force"], tau * s["torque"]]
    return msg


def leg_state_from_msg(msg: JointState, p: RobotParams) -> PolarState:
    """Dimensionless leg state of a LEG_STATE / TOUCHDOWN / LIFTOFF message."""
    r, th = _by_name(msg, topics.STATE_JOINTS, "position", "leg state")
    rd, thd = _by_name(msg, topics.STATE_JOINTS, "velocity", "leg state")
    if r <= 0.0:
        raise ValueError(f"leg state: leg length must be in (0, inf) m, got {r!r}")
    return PolarState(core(r, "length", p), th, core(rd, "velocity", p),
                      core(thd, "angular_velocity", p))


# commands --------------------------------------------------------------------------------
def command_msg(cmd: Command, ns: int, p: RobotParams,
                out: JointState | None = None) -> JointState:
    """Stamped command: position (dr_act m, theta_ref rad), effort (0, tau N m)."""
    msg = out or JointState(header=Header(frame_id=topics.BODY_FRAME),
                            name=list(topics.COMMAND_JOINTS))
    _set_stamp(msg.header.stamp, ns)
    msg.position = [si(cmd.dr_act, "length", p), cmd.theta]
    msg.effort = [0.0, si(cmd.tau, "torque", p)]
    return msg


def command_from_msg(msg: JointState, p: RobotParams) -> Command:
    dr, th = _by_name(msg, topics.COMMAND_JOINTS, "position", "leg command")
    _, tau = _by_name(msg, topics.COMMAND_JOINTS, "effort", "leg command")
    return Command(core(dr, "length", p), core(tau, "torque", p), th)


def forward_command_msg(cmd: Command, p: RobotParams) -> Float64MultiArray:
    """ros2_control forward command: data as topics.COMMAND_LAYOUT."""
    msg = Float64MultiArray(data=[si(cmd.dr_act, "length", p), cmd.theta,
                                  si(cmd.tau, "torque", p)])
    msg.layout.dim = [MultiArrayDimension(label="interfaces", size=3, stride=3)]
    return msg


def forward_command_from_msg(msg: Float64MultiArray, p: RobotParams) -> Command:
    if len(msg.data) != len(topics.COMMAND_LAYOUT):
        raise ValueError(f"forward command: data needs {len(topics.COMMAND_LAYOUT)} entries "
                         f"{list(topics.COMMAND_LAYOUT)}, got {len(msg.data)}")
    dr, th, tau = _finite("forward command.data", msg.data)
    return Command(core(dr, "length", p), core(tau, "torque", p), th)


# body and apex (Odometry) ---------------------------------------------------------------
def odom_msg(body, ns: int, p: RobotParams) -> Odometry:
    """Body (y, z, ydot, zdot) -> Odometry in odom: x forward, z up, identity orientation."""
    y, z, yd, zd = body
    msg = Odometry(header=_header(ns, topics.WORLD_FRAME), child_frame_id=topics.BODY_FRAME)
    msg.pose.pose.position.x = si(y, "length", p)
    msg.pose.pose.position.z = si(z, "length", p)
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.linear.x = si(yd, "velocity", p)
    msg.twist.twist.linear.z = si(zd, "velocity", p)
    return msg


def apex_msg(apex: Apex, ns: int, p: RobotParams) -> Odometry:
    return odom_msg((apex.y, apex.z, apex.ydot, 0.0), ns, p)


def apex_from_msg(msg: Odometry, p: RobotParams, what: str = "apex") -> Apex:
    """Apex (z, ydot, y) of an APEX / TARGET_APEX message."""
    x, z, xd = _finite(f"{what} (pose.position.x, pose.position.z, twist.linear.x)",
                       (msg.pose.pose.position.x, msg.pose.pose.position.z,
                        msg.twist.twist.linear.x))
    return Apex(core(z, "length", p), core(xd, "velocity", p), core(x, "length", p))


# plans -----------------------------------------------------------------------------------
def plan_msg(model: str, theta_td: float, controls: dict, ns: int, p: RobotParams) -> JointState:
    """Stride plan: name = topics.PLAN_FIELDS[model], position = SI values."""
    names = topics.PLAN_FIELDS[model]
    values = {"theta_td": theta_td, **controls}
    return JointState(header=_header(ns, topics.BODY_FRAME), name=list(names),
                      position=[si(values[n], _CONTROL_QUANTITY[n], p) for n in names])


def plan_from_msg(msg: JointState, model: str, p: RobotParams) -> tuple[float, dict]:
    """(theta_td, controls) of a PLAN message, dimensionless."""
    names = topics.PLAN_FIELDS[model]
    vals = dict(zip(names, _by_name(msg, names, "position", f"{model} plan"), strict=True))
    conv = {n: core(v, _CONTROL_QUANTITY[n], p) for n, v in vals.items()}
    if not -math.pi / 2 < conv["theta_td"] < math.pi / 2:
        raise ValueError(f"plan: theta_td must be in (-pi/2, pi/2) rad, got {conv['theta_td']}")
    return conv.pop("theta_td"), conv


# terrain (Path) ----------------------------------------------------------------------------
def profile_msg(y, z, ns: int, p: RobotParams) -> Path:
    """Ground profile samples (dimensionless y, z arrays) as a Path in odom."""
    msg = Path(header=_header(ns, topics.WORLD_FRAME))
    ys, zs = si(np.asarray(y), "length", p), si(np.asarray(z), "length", p)
    for yi, zi in zip(ys, zs, strict=True):
        pose = PoseStamped(header=msg.header)
        pose.pose.position.x, pose.pose.position.z = float(yi), float(zi)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def profile_from_msg(msg: Path, p: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """Dimensionless (y, z) samples of a TERRAIN_PROFILE message (y strictly increasing)."""
    if len(msg.poses) < 2:
        raise ValueError(f"terrain profile needs >= 2 poses, got {len(msg.poses)}")
    y = np.array(_finite("profile x", (q.pose.position.x for q in msg.poses)))
    z = np.array(_finite("profile z", (q.pose.position.z for q in msg.poses)))
    if np.any(np.diff(y) <= 0.0):
        raise ValueError("terrain profile: pose x must be strictly increasing")
    return core(y, "length", p), core(z, "length", p)


def terrain_from_profile(msg: Path, p: RobotParams, source: str = topics.TERRAIN_PROFILE):
    """Core terrain of a profile: Flat if level, else linear interpolation (level beyond)."""
    y, z = profile_from_msg(msg, p)
    if np.all(z == z[0]):
        return Flat(float(z[0]))
    return CsvTerrain(y, z, outside="hold", source=source)


def _header(ns: int, frame: str) -> Header:
    return Header(stamp=to_stamp(ns), frame_id=frame)
