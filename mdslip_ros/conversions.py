"""SI messages <-> dimensionless core values: the only place where units change.

Scales come from :class:`mdslip_core.units.RobotParams` (Table 1).  Packing
functions build the messages of :mod:`mdslip_ros.topics` from core values;
unpacking functions validate an incoming message and raise ``ValueError``
naming the bad field (the nodes turn that into a log line and a diagnostic).

The per-sample messages (leg states, events, commands) also have a *raw* form: the
nodes publish and subscribe them as CDR bytes (``publish(bytes)``, ``raw=True``
subscriptions) through :class:`JointStateWriter` and :func:`decode_joint_state`, which
skip building Python message objects.  The bytes on the wire are exactly what rclpy
serialises (``test_raw_codec_matches_rclpy``), so the topics and their contract are
unchanged for every other node, driver, recorder and tool.

Joint states are read **by name**: the joints a reader needs are picked out of
``msg.name`` wherever they are, extra joints are ignored, and a missing joint, a wrong
array length or a non-finite value of a needed joint is a ``ValueError``.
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
from .cdr import (  # noqa: F401  (the raw codec, re-exported: one conversions API)
    BOOL_BYTES,
    JointStateWriter,
    checked_ns,
    clock_template,
    decode_joint_state,
    hopper_marker_template,
    odom_template,
    stamp_of_raw,
)

#: SI quantity of each plan field (see topics.PLAN_UNITS)
_CONTROL_QUANTITY = {"theta_td": "angle", "C0": "velocity", "C1": "angle", "alpha": "power"}


# scalars -------------------------------------------------------------------------------
#: Dimensionless -> SI and back (mdslip_core.units; ``power`` is the TD-SLIP alpha's unit).
si, core = to_si, to_dimensionless


# time ----------------------------------------------------------------------------------
def stamp_ns(t_core: float, p: RobotParams) -> int:
    """Dimensionless time -> integer nanoseconds of SI time (the lockstep key).  The same
    float product as ``si(t_core, "time", p)`` without its checks (a per-sample path; a
    plant time is finite: the simulator checks its state every step)."""
    return int(round(t_core * p.scales["time"] * 1e9))


def core_time(seconds: float, p: RobotParams) -> float:
    """SI seconds -> dimensionless time: ``core(seconds, "time", p)`` (the same division)
    without its checks, for the per-sample paths (the argument is a difference of finite
    stamps or clock readings)."""
    return seconds / p.scales["time"]


def to_stamp(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _set_stamp(stamp: Time, ns: int):
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)



def from_stamp(stamp: Time) -> int:
    """Integer nanoseconds of ``stamp`` (ValueError for a stamp :func:`checked_ns` refuses)."""
    return checked_ns(int(stamp.sec), int(stamp.nanosec))


def _finite(name: str, values) -> list[float]:
    out = [float(v) for v in values]
    for i, v in enumerate(out):
        if not math.isfinite(v):
            raise ValueError(f"{name}[{i}] must be finite, got {v!r}")
    return out


_INDEX: dict = {}  # (names in the message, names wanted) -> indexes


def _indexes(got, names: tuple[str, ...], what: str) -> tuple[int, ...]:
    """Positions of ``names`` in the message's joint names ``got`` (extra joints ignored)."""
    key = (got, names)
    found = _INDEX.get(key)
    if found is None:
        got = list(got)
        missing = [n for n in names if n not in got]
        if missing:
            raise ValueError(f"{what}: joint(s) {missing} missing; names must include "
                             f"{list(names)}, got {got}")
        dup = sorted({n for n in names if got.count(n) > 1})
        if dup:
            raise ValueError(f"{what}: joint(s) {dup} appear more than once in {got}")
        if len(_INDEX) > 1000:
            _INDEX.clear()
        found = _INDEX[key] = tuple(got.index(n) for n in names)
    return found


def _pick(values, n_names: int, index, field: str, what: str) -> list[float]:
    """``values[i]`` for i in ``index``; checks the array length and finiteness."""
    if len(values) != n_names:
        raise ValueError(f"{what}: {field} needs {n_names} entries (one per name), "
                         f"got {len(values)}")
    out = [float(values[i]) for i in index]
    for v in out:
        if not math.isfinite(v):
            raise ValueError(f"{what}: {field} must be finite, got {out}")
    return out


def _by_name(msg: JointState, names: tuple[str, ...], field: str, what: str) -> list[float]:
    """Values of ``field`` ordered as ``names``; checks names, lengths and finiteness."""
    got = tuple(msg.name)
    return _pick(getattr(msg, field), len(got), _indexes(got, names, what), field, what)



_isfinite = math.isfinite


def leg_state_from_raw(data: bytes, p: RobotParams, names=topics.STATE_JOINTS):
    """(stamp ns, dimensionless PolarState) of a serialized LEG_STATE / event message."""
    ns, got, position, velocity, _ = decode_joint_state(data)
    if got == names and len(position) == len(velocity) == 2:  # the usual sample
        (r, th), (rd, thd) = position, velocity
        if not (_isfinite(r) and _isfinite(th) and _isfinite(rd) and _isfinite(thd)):
            _pick(position, 2, (0, 1), "position", "leg state")  # raises, naming the field
            _pick(velocity, 2, (0, 1), "velocity", "leg state")
    else:
        index = _indexes(got, names, "leg state")
        r, th = _pick(position, len(got), index, "position", "leg state")
        rd, thd = _pick(velocity, len(got), index, "velocity", "leg state")
    s = p.scales
    if r <= 0.0:
        raise ValueError(f"leg state: leg length must be in (0, inf) m, got {r!r}")
    return ns, PolarState(r / s["length"], th, rd / s["velocity"], thd / s["angular_velocity"])


def check_command(cmd: Command) -> Command:
    """``cmd`` if physically possible: |dr_act| below one rest length, |theta| <= pi (a
    finite but absurd command drives the ideal plant to overflow); else ValueError."""
    if not (abs(cmd.dr_act) < 1.0 and abs(cmd.theta) <= math.pi):
        raise ValueError(f"leg command: dr_act must be within one rest length and theta in "
                         f"[-pi, pi] rad, got dr_act {cmd.dr_act!r} r0, theta {cmd.theta!r}")
    return cmd


def command_from_raw(data: bytes, p: RobotParams, names=topics.COMMAND_JOINTS):
    """(stamp ns, dimensionless Command) of a serialized LEG_COMMAND message."""
    ns, got, position, _, effort = decode_joint_state(data)
    if got == names and len(position) == len(effort) == 2:  # the usual command
        (dr, th), (_, tau) = position, effort
        if not (_isfinite(dr) and _isfinite(th) and _isfinite(tau)):
            _pick(position, 2, (0, 1), "position", "leg command")  # raises, naming the field
            _pick(effort, 2, (0, 1), "effort", "leg command")
    else:
        index = _indexes(got, names, "leg command")
        dr, th = _pick(position, len(got), index, "position", "leg command")
        _, tau = _pick(effort, len(got), index, "effort", "leg command")
    s = p.scales
    return ns, check_command(Command(dr / s["length"], tau / s["torque"], th))



def stream_command_from_raw(data: bytes, names=topics.COMMAND_JOINTS):
    """(stamp ns, (dr_act m, theta_ref rad), tau N m) of a serialized LEG_COMMAND, SI as
    sent (the command guard forwards them to the streams unchanged)."""
    ns, got, position, _, effort = decode_joint_state(data)
    index = _indexes(got, names, "leg command")
    dr, th = _pick(position, len(got), index, "position", "leg command")
    _, tau = _pick(effort, len(got), index, "effort", "leg command")
    return ns, (dr, th), tau


def hip_angle_from_raw(data: bytes, names=topics.STATE_JOINTS) -> tuple[int, float]:
    """(stamp ns, hip angle rad) of a serialized LEG_STATE."""
    ns, got, position, _, _ = decode_joint_state(data)
    return ns, _pick(position, len(got), _indexes(got, names, "leg state"), "position",
                     "leg state")[1]


# leg state (JointState [leg, hip]) -------------------------------------------------------
def leg_state_values(x: PolarState, force: float, tau: float, p: RobotParams):
    """SI (position, velocity, effort) pairs of a leg state (see :func:`leg_state_msg`)."""
    s = p.scales
    return ((x.r * s["length"], x.theta), (x.rdot * s["velocity"], x.thetadot * s[
        "angular_velocity"]), (force * s["force"], tau * s["torque"]))


def leg_state_msg(x: PolarState, force: float, tau: float, ns: int, p: RobotParams,
                  out: JointState | None = None, names=topics.STATE_JOINTS) -> JointState:
    """Leg state in SI: position (r m, theta rad), velocity (m/s, rad/s), effort (N, N m).

    ``out``: a message from an earlier call to refill (cheaper than a new one)."""
    s = p.scales
    msg = out or JointState(header=Header(frame_id=topics.BODY_FRAME), name=list(names))
    _set_stamp(msg.header.stamp, ns)
    msg.position = [x.r * s["length"], x.theta]
    msg.velocity = [x.rdot * s["velocity"], x.thetadot * s["angular_velocity"]]
    msg.effort = [force * s["force"], tau * s["torque"]]
    return msg


# commands --------------------------------------------------------------------------------
def command_values(cmd: Command, p: RobotParams):
    """SI (position, effort) pairs of a command (see :func:`command_msg`)."""
    s = p.scales
    return (cmd.dr_act * s["length"], cmd.theta), (0.0, cmd.tau * s["torque"])


def command_msg(cmd: Command, ns: int, p: RobotParams, out: JointState | None = None,
                names=topics.COMMAND_JOINTS) -> JointState:
    """Stamped command: position (dr_act m, theta_ref rad), effort (0, tau N m)."""
    msg = out or JointState(header=Header(frame_id=topics.BODY_FRAME), name=list(names))
    _set_stamp(msg.header.stamp, ns)
    msg.position = [si(cmd.dr_act, "length", p), cmd.theta]
    msg.effort = [0.0, si(cmd.tau, "torque", p)]
    return msg


def command_from_msg(msg: JointState, p: RobotParams, names=topics.COMMAND_JOINTS) -> Command:
    dr, th = _by_name(msg, names, "position", "leg command")
    _, tau = _by_name(msg, names, "effort", "leg command")
    return Command(core(dr, "length", p), core(tau, "torque", p), th)


# ros2_control forward command streams (Float64MultiArray, one joint each) ----------------
def stream_msg(value: float) -> Float64MultiArray:
    """One ForwardCommandController command: data = [value] (SI)."""
    msg = Float64MultiArray(data=[float(value)])
    msg.layout.dim = [MultiArrayDimension(label="joints", size=1, stride=1)]
    return msg


def stream_values(cmd: Command, p: RobotParams) -> dict:
    """SI value of each ros2_control stream (topics.CONTROLLER_COMMANDS) for ``cmd``."""
    s = p.scales
    return {topics.LEG_ACTUATOR_COMMANDS: cmd.dr_act * s["length"],
            topics.HIP_POSITION_COMMANDS: cmd.theta,
            topics.HIP_EFFORT_COMMANDS: cmd.tau * s["torque"]}


def stream_value_from_msg(msg: Float64MultiArray, topic: str) -> float:
    """The single finite value of a forward command stream message (an empty layout, or
    one describing that single entry)."""
    if len(msg.data) != 1:
        raise ValueError(f"{topic}: data needs 1 entry (one joint), got {len(msg.data)}")
    dims = [d.size for d in msg.layout.dim]
    if msg.layout.data_offset != 0 or (dims and math.prod(dims) != 1):
        raise ValueError(f"{topic}: layout must describe 1 entry at offset 0, got sizes "
                         f"{dims}, data_offset {msg.layout.data_offset}")
    return _finite(f"{topic}.data", msg.data)[0]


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


#: terrain profile limits [m]: coordinates within +-PROFILE_LIMIT (the terrain node's
#: profile_start and profile_length ranges stay inside), samples at least
#: PROFILE_MIN_SPACING apart (the plant's touchdown search steps by the sample spacing),
#: at most PROFILE_MAX_SAMPLES poses
PROFILE_LIMIT, PROFILE_MIN_SPACING, PROFILE_MAX_SAMPLES = 1e7, 1e-6, 1_000_000


def profile_from_msg(msg: Path, p: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """Dimensionless (y, z) samples of a TERRAIN_PROFILE message (y increasing by at least
    PROFILE_MIN_SPACING, every coordinate within +-PROFILE_LIMIT)."""
    if not 2 <= len(msg.poses) <= PROFILE_MAX_SAMPLES:
        raise ValueError(f"terrain profile needs 2 to {PROFILE_MAX_SAMPLES} poses, got "
                         f"{len(msg.poses)}")
    y = np.array(_finite("profile x", (q.pose.position.x for q in msg.poses)))
    z = np.array(_finite("profile z", (q.pose.position.z for q in msg.poses)))
    if np.any(np.abs(y) > PROFILE_LIMIT) or np.any(np.abs(z) > PROFILE_LIMIT):
        raise ValueError(f"terrain profile: pose x and z must be within +-{PROFILE_LIMIT:g} m")
    if np.any(np.diff(y) < PROFILE_MIN_SPACING):
        raise ValueError("terrain profile: pose x must increase by at least "
                         f"{PROFILE_MIN_SPACING:g} m from pose to pose")
    return core(y, "length", p), core(z, "length", p)


def terrain_from_profile(msg: Path, p: RobotParams, source: str = topics.TERRAIN_PROFILE):
    """Core terrain of a profile: Flat if level, else linear interpolation (level beyond)."""
    y, z = profile_from_msg(msg, p)
    if np.all(z == z[0]):
        return Flat(float(z[0]))
    return CsvTerrain(y, z, outside="hold", source=source)


def _header(ns: int, frame: str) -> Header:
    return Header(stamp=to_stamp(ns), frame_id=frame)
