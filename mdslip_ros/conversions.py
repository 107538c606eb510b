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
import struct

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, Header, MultiArrayDimension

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


def checked_ns(sec: int, nanosec: int) -> int:
    """Integer nanoseconds of a stamp; ValueError unless sec >= 0 and nanosec < 1e9 (a
    normalised ROS time: any other stamp cannot be answered with the same stamp)."""
    if sec < 0 or not 0 <= nanosec < 1_000_000_000:
        raise ValueError(f"stamp must have sec >= 0 and nanosec in [0, 1e9), got sec {sec}, "
                         f"nanosec {nanosec}")
    return sec * 1_000_000_000 + nanosec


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


# raw CDR (sensor_msgs/JointState) -------------------------------------------------------
# Layout (classic CDR, as Fast DDS writes for ROS 2): 4-byte encapsulation header
# (0x00 0x01 = little endian, 0x00 0x00 = big endian), then, aligned relative to byte 4:
# stamp (int32 sec, uint32 nanosec), frame_id (uint32 length incl. NUL, bytes), name
# (uint32 count, strings), position / velocity / effort (uint32 count, float64s).
_ORDER = {1: "<", 0: ">"}
_STRUCTS = {o: (struct.Struct(o + "I").unpack_from, struct.Struct(o + "iI").unpack_from)
            for o in _ORDER.values()}


_LAYOUTS: dict = {}  # frame_id length -> [(name block, its end, arrays struct, counts, size)]
_LE_U32 = struct.Struct("<I").unpack_from
_LE_STAMP = struct.Struct("<iI").unpack_from


def decode_joint_state(data: bytes):
    """(stamp ns, names tuple, position, velocity, effort) of a serialized JointState.

    Raises ValueError for bytes that are not a well-formed CDR JointState.  A message laid
    out like an earlier one (same names and array lengths: every sample of a stream) is
    read with one precompiled struct."""
    if data[:2] == b"\x00\x01" and len(data) >= 16:
        start = 16 + _LE_U32(data, 12)[0]
        start += -(start - 4) % 4
        for block, end, arrays, counts, size, names in _LAYOUTS.get(start, ()):
            if len(data) >= size and data[start:end] == block:
                v = arrays(data, end)
                if (v[0], v[1 + counts[0]], v[2 + counts[0] + counts[1]]) == counts:
                    a, b = 1 + counts[0], 2 + counts[0] + counts[1]
                    return (checked_ns(*_LE_STAMP(data, 4)), names, v[1:a], v[a + 1:b],
                            v[b + 1:])
    out = _decode_joint_state(data)
    if data[:2] == b"\x00\x01":
        _remember_layout(data, out)
    return out


def _remember_layout(data: bytes, decoded):
    """Cache the layout of a little-endian message for :func:`decode_joint_state`."""
    _, names, *arrays = decoded
    start = 16 + _LE_U32(data, 12)[0]
    start += -(start - 4) % 4
    pos = start + 4
    for _ in names:
        pos += -(pos - 4) % 4
        pos += 4 + _LE_U32(data, pos)[0]
    end = pos
    fmt, counts = "<", []
    for values in arrays:
        pad = -(pos - 4) % 4
        fmt += "x" * pad + "I"
        pos += pad + 4
        if values:
            pad = -(pos - 4) % 8
            fmt += "x" * pad + f"{len(values)}d"
            pos += pad + 8 * len(values)
        counts.append(len(values))
    entries = _LAYOUTS.setdefault(start, [])
    if len(entries) < 8:
        entries.append((bytes(data[start:end]), end, struct.Struct(fmt).unpack_from,
                        tuple(counts), pos, names))


def _decode_joint_state(data: bytes):
    order = _ORDER.get(data[1]) if len(data) >= 2 and data[0] == 0 else None
    if order is None:
        raise ValueError(f"not a CDR-encoded message (header {bytes(data[:4]).hex()})")
    u32, stamp = _STRUCTS[order]
    try:
        sec, nsec = stamp(data, 4)
        pos = 16 + u32(data, 12)[0]                  # past frame_id
        pos += -(pos - 4) % 4
        (count,) = u32(data, pos)
        pos += 4
        if count > 10000:
            raise ValueError(f"{count} joint names")
        names = []
        for _ in range(count):
            pos += -(pos - 4) % 4
            (n,) = u32(data, pos)
            names.append(bytes(data[pos + 4:pos + 3 + n]).decode())
            pos += 4 + n
        arrays = []
        for _ in range(3):
            pos += -(pos - 4) % 4
            (m,) = u32(data, pos)
            pos += 4
            if m:
                pos += -(pos - 4) % 8
                if pos + 8 * m > len(data):
                    raise ValueError(f"array of {m} doubles past the end")
                arrays.append(struct.unpack_from(f"{order}{m}d", data, pos))
                pos += 8 * m
            else:
                arrays.append(())
    except (struct.error, UnicodeDecodeError) as e:
        raise ValueError(f"malformed JointState bytes ({e})") from None
    if pos > len(data):
        raise ValueError("malformed JointState bytes (truncated)")
    return checked_ns(sec, nsec), tuple(names), arrays[0], arrays[1], arrays[2]


def _layout(data: bytes) -> tuple[int, list[int]]:
    """Byte offsets of the stamp and of each array's first double (little endian)."""
    u32 = _STRUCTS["<"][0]
    pos = 16 + u32(data, 12)[0]
    pos += -(pos - 4) % 4
    (count,) = u32(data, pos)
    pos += 4
    for _ in range(count):
        pos += -(pos - 4) % 4
        pos += 4 + u32(data, pos)[0]
    offsets = []
    for _ in range(3):
        pos += -(pos - 4) % 4
        (m,) = u32(data, pos)
        pos += 4
        if m:
            pos += -(pos - 4) % 8
        offsets.append(pos)
        pos += 8 * m
    return 4, offsets


class JointStateWriter:
    """Serialized JointState with fixed names and frame, refilled in place per sample.

    ``sizes``: entries in (position, velocity, effort); a field of size 0 is empty."""

    def __init__(self, names, frame_id: str, sizes=(2, 2, 2)):
        proto = JointState(header=Header(frame_id=frame_id), name=list(names))
        proto.position, proto.velocity, proto.effort = ([0.0] * n for n in sizes)
        self.buf = bytearray(serialize_message(proto))
        self.stamp_at, offsets = _layout(self.buf)
        self.fields = [(struct.Struct(f"<{n}d").pack_into, off)
                       for n, off in zip(sizes, offsets, strict=True) if n]
        self._stamp = struct.Struct("<iI").pack_into

    def encode(self, ns: int, *values) -> bytes:
        """Bytes of the message stamped ``ns`` with one tuple per non-empty field."""
        buf = self.buf
        self._stamp(buf, self.stamp_at, *divmod(ns, 1_000_000_000))
        for (pack, off), v in zip(self.fields, values, strict=True):
            pack(buf, off, *v)
        return bytes(buf)


def _find_once(data: bytes, pattern: bytes, what: str) -> int:
    i = data.find(pattern)
    if i < 0 or data.find(pattern, i + 1) >= 0:
        raise RuntimeError(f"sentinel for {what} not unique in the serialized prototype")
    return i


class _Template:
    """A serialized prototype message with doubles and stamps rewritten in place.

    ``sentinels``: field name -> the unique double the prototype holds there;
    ``stamps``: (sec, nanosec) sentinels of the prototype's stamps (default: the header
    stamp at byte 4)."""

    def __init__(self, proto, sentinels: dict, stamps=None):
        data = serialize_message(proto)
        self.buf = bytearray(data)
        self.at = {n: _find_once(data, struct.pack("<d", v), n) for n, v in sentinels.items()}
        self.stamps_at = [4] if stamps is None else [
            _find_once(data, struct.pack("<iI", *st), "stamp") for st in stamps]
        self._d = struct.Struct("<d").pack_into
        self._stamp = struct.Struct("<iI").pack_into

    def encode(self, ns: int | None = None, **values) -> bytes:
        if ns is not None:
            sec_nsec = divmod(ns, 1_000_000_000)
            for at in self.stamps_at:
                self._stamp(self.buf, at, *sec_nsec)
        for name, v in values.items():
            self._d(self.buf, self.at[name], v)
        return bytes(self.buf)


def odom_template(frame: str = "", child: str = "") -> _Template:
    """Serialized Odometry in ``frame`` (identity orientation) with x, z, xdot, zdot fields."""
    proto = Odometry(header=Header(frame_id=frame or topics.WORLD_FRAME),
                     child_frame_id=child or topics.BODY_FRAME)
    proto.pose.pose.orientation.w = 1.0
    sent = {"x": 1.0000000000000123e-300, "z": 2.0000000000000123e-300,
            "xdot": 3.0000000000000123e-300, "zdot": 4.0000000000000123e-300}
    proto.pose.pose.position.x, proto.pose.pose.position.z = sent["x"], sent["z"]
    proto.twist.twist.linear.x, proto.twist.twist.linear.z = sent["xdot"], sent["zdot"]
    return _Template(proto, sent)


def clock_template() -> _Template:
    return _Template(Clock(), {})


def hopper_marker_template(p: RobotParams) -> _Template:
    """Serialized MarkerArray: body SPHERE (id 0, fields x, z) and leg LINE_STRIP (id 1,
    hip (hx, hz) to toe (tx, tz)) in odom; sizes scale with the leg length."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray
    sent = {n: (i + 1) * 1.0000000000000321e-300 for i, n in enumerate(
        ("x", "z", "hx", "hz", "tx", "tz"))}
    stamps = [(0x5EC00001, 0x5EC00002), (0x5EC00003, 0x5EC00004)]
    body = Marker(ns="hopper", id=0, type=Marker.SPHERE, action=Marker.ADD)
    body.header.frame_id = topics.WORLD_FRAME
    body.header.stamp = Time(sec=stamps[0][0], nanosec=stamps[0][1])
    body.pose.position.x, body.pose.position.z = sent["x"], sent["z"]
    body.pose.orientation.w = 1.0
    body.scale.x = body.scale.y = body.scale.z = 0.15 * p.rest_length
    body.color.r, body.color.a = 0.9, 1.0
    leg = Marker(ns="hopper", id=1, type=Marker.LINE_STRIP, action=Marker.ADD)
    leg.header.frame_id = topics.WORLD_FRAME
    leg.header.stamp = Time(sec=stamps[1][0], nanosec=stamps[1][1])
    leg.pose.orientation.w = 1.0
    leg.scale.x = 0.02 * p.rest_length
    leg.color.b, leg.color.a = 0.9, 1.0
    leg.points = [Point(x=sent["hx"], z=sent["hz"]), Point(x=sent["tx"], z=sent["tz"])]
    return _Template(MarkerArray(markers=[body, leg]), sent, stamps)


BOOL_BYTES = {v: bytes(serialize_message(Bool(data=v))) for v in (False, True)}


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


def stamp_of_raw(data: bytes) -> int:
    """Header stamp [ns] of any serialized stamped message (header first), -1 if unreadable
    or not a valid stamp (:func:`checked_ns`)."""
    try:
        return checked_ns(*_STRUCTS[_ORDER[data[1]]][1](data, 4))
    except (KeyError, IndexError, struct.error, ValueError):
        return -1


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


def leg_state_from_msg(msg: JointState, p: RobotParams, names=topics.STATE_JOINTS) -> PolarState:
    """Dimensionless leg state of a LEG_STATE / TOUCHDOWN / LIFTOFF message."""
    r, th = _by_name(msg, names, "position", "leg state")
    rd, thd = _by_name(msg, names, "velocity", "leg state")
    if r <= 0.0:
        raise ValueError(f"leg state: leg length must be in (0, inf) m, got {r!r}")
    return PolarState(core(r, "length", p), th, core(rd, "velocity", p),
                      core(thd, "angular_velocity", p))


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
