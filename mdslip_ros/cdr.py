"""Raw CDR bytes of the per-sample messages (the nodes' fast path).

The nodes publish and subscribe leg states, events and commands as CDR bytes
(``publish(bytes)``, ``raw=True`` subscriptions) through :class:`JointStateWriter` and
:func:`decode_joint_state`, and odometry, /clock and markers through :class:`_Template`
prototypes rewritten in place.  The bytes are canonical CDR: exactly what rclpy, rosbags'
typestore and an MCAP reader deserialize (``test_every_published_message_is_canonical_cdr``).
``rclpy.serialization.serialize_message`` returns a JointState with an empty array padded
with stray trailing bytes (rosbags: "CDR message size mismatch"), so the writer cuts its
prototype at the end of the last array.
"""
from __future__ import annotations

import struct

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Header

from mdslip_core.units import RobotParams

from . import topics


def checked_ns(sec: int, nanosec: int) -> int:
    """Integer nanoseconds of a stamp; ValueError unless sec >= 0 and nanosec < 1e9 (a
    normalised ROS time: any other stamp cannot be answered with the same stamp)."""
    if sec < 0 or not 0 <= nanosec < 1_000_000_000:
        raise ValueError(f"stamp must have sec >= 0 and nanosec in [0, 1e9), got sec {sec}, "
                         f"nanosec {nanosec}")
    return sec * 1_000_000_000 + nanosec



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
        data = serialize_message(proto)
        self.stamp_at, offsets = _layout(data)
        # canonical length: the end of the last array (serialize_message can leave stray
        # bytes after it when an array is empty)
        self.buf = bytearray(data[:offsets[-1] + 8 * sizes[-1]])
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

def stamp_of_raw(data: bytes) -> int:
    """Header stamp [ns] of any serialized stamped message (header first), -1 if unreadable
    or not a valid stamp (:func:`checked_ns`)."""
    try:
        return checked_ns(*_STRUCTS[_ORDER[data[1]]][1](data, 4))
    except (KeyError, IndexError, struct.error, ValueError):
        return -1
