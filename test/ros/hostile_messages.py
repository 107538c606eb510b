"""Hostile messages for the nodes' subscriptions (hypothesis strategies: special floats,
wrong names, lengths, stamps and frames, mutated CDR bytes) and the oracle that says
whether a message is bad (:mod:`.hostile` feeds them to real nodes)."""
from __future__ import annotations

import math
import struct

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from hypothesis import strategies as st
from nav_msgs.msg import Odometry, Path
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from mdslip_ros import topics

NAN, INF = math.nan, math.inf
SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 1e-310, 1e308, -1e308, NAN, INF, -INF]
INT32, UINT32 = (-2**31, 2**31 - 1), (0, 2**32 - 1)


# -- values ------------------------------------------------------------------------------------
def hostile(lo: float, hi: float):
    """Floats of [lo, hi] (plausible) mixed with the special values and any float."""
    return st.one_of(st.floats(lo, hi), st.sampled_from(SPECIAL),
                     st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True))


def stamps(current=None):
    """(sec, nanosec) stamps: plausible, ``current()`` (a stamp the node waits for), or any
    int32/uint32 pair (negative, huge, nanosec >= 1e9)."""
    plausible = st.tuples(st.integers(0, 1000), st.integers(0, 999_999_999))
    anything = st.tuples(st.integers(*INT32), st.integers(*UINT32))
    options = [plausible, anything, st.sampled_from([(0, 0), (INT32[1], UINT32[1]),
                                                     (INT32[0], 0), (-1, 999_999_999)])]
    if current is not None:
        options.append(st.just("current"))
    return st.one_of(*options)


def set_stamp(msg, stamp, current=None):
    """Put ``stamp`` ((sec, nanosec) or ``"current"``) in ``msg.header.stamp``."""
    if stamp == "current":
        ns = current()
        stamp = divmod(ns, 1_000_000_000) if ns is not None and ns >= 0 else (0, 0)
        stamp = stamp if stamp[0] <= INT32[1] else (0, 0)
    msg.header.stamp = Time(sec=stamp[0], nanosec=stamp[1])
    return msg


def _names(good: tuple[str, ...]):
    """Joint names: wrong, missing, duplicated, reordered, with extra joints, any text."""
    pool = [*good, "knee", "", "leg ", "hip\x00", "é"]
    return st.one_of(st.permutations([*good, "knee"]), st.lists(st.sampled_from(pool), max_size=4),
                     st.lists(st.text(max_size=6), max_size=3))


#: how a plausible JointState is spoiled: names, one array's length, values, stamp, frame
_SPOILERS = ("names", "length", "values", "stamp", "frame")


@st.composite
def joint_states(draw, good: tuple[str, ...], box=(-3.0, 3.0), current=None):
    """A plausible JointState (names ``good``, values in ``box``, stamp ``current()`` if
    given) with up to three of :data:`_SPOILERS` applied."""
    spoil = draw(st.sets(st.sampled_from(_SPOILERS), max_size=3))
    names = draw(_names(good)) if "names" in spoil else list(good)
    value = hostile(*box) if "values" in spoil else st.floats(*box)
    arrays = [draw(st.lists(value, min_size=len(names), max_size=len(names)))
              for _ in range(3)]
    if "length" in spoil:
        arrays[draw(st.integers(0, 2))] = draw(st.lists(value, max_size=5))
    msg = JointState(name=names, position=arrays[0], velocity=arrays[1], effort=arrays[2])
    msg.header.frame_id = draw(st.text(max_size=300)) if "frame" in spoil else "base_link"
    stamp = draw(stamps()) if "stamp" in spoil or current is None else "current"
    return set_stamp(msg, stamp, current)


def mutate_bytes(data: bytes):
    """Truncations, overwritten bytes, a huge u32 length/count, or the wrong byte order."""
    n = len(data)
    return st.one_of(
        st.integers(0, max(n - 1, 0)).map(lambda i: data[:i]),
        st.tuples(st.integers(0, max(n - 1, 0)), st.binary(min_size=1, max_size=8)).map(
            lambda a: data[:a[0]] + a[1] + data[a[0] + len(a[1]):]),
        st.tuples(st.integers(0, max(n - 4, 0)), st.sampled_from(
            [0xFFFFFFFF, 0x7FFFFFFF, 10001, 0x10000])).map(
            lambda a: data[:a[0]] + struct.pack("<I", a[1]) + data[a[0] + 4:]),
        st.just(b"\x00\x00" + data[2:]), st.just(data + b"\x00" * 7))


def raw_joint_states(good: tuple[str, ...], box=(-3.0, 3.0), current=None):
    """Serialized JointStates: well formed, mutated, or arbitrary bytes."""
    valid = joint_states(good, box, current).map(lambda m: bytes(serialize_message(m)))
    return st.one_of(valid, valid, valid.flatmap(mutate_bytes), st.binary(max_size=120))


@st.composite
def odometries(draw, current=None):
    msg = Odometry()
    msg.pose.pose.position.x = draw(hostile(-10.0, 10.0))
    msg.pose.pose.position.z = draw(hostile(0.0, 3.0))
    msg.twist.twist.linear.x = draw(hostile(-1.0, 8.0))
    msg.twist.twist.linear.z = draw(hostile(-1.0, 1.0))
    return set_stamp(msg, draw(stamps(current)), current)


@st.composite
def paths(draw):
    """Terrain profiles: too short, unsorted, hostile heights, or plausible."""
    xs = draw(st.lists(hostile(-5.0, 50.0), max_size=6))
    if draw(st.booleans()):
        xs = sorted(x for x in xs if not math.isnan(x))
    msg = Path()
    for x in xs:
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.z = x, draw(hostile(-0.5, 0.5))
        msg.poses.append(pose)
    return msg


@st.composite
def multi_arrays(draw):
    """Float64MultiArray commands of any length and layout."""
    msg = Float64MultiArray(data=draw(st.lists(hostile(-2.0, 2.0), max_size=3)))
    dims = st.builds(MultiArrayDimension, label=st.text(max_size=5),
                     size=st.integers(*UINT32), stride=st.integers(*UINT32))
    msg.layout.dim = draw(st.one_of(st.just([]), st.just(
        [MultiArrayDimension(label="joints", size=1, stride=1)]), st.lists(dims, max_size=2)))
    msg.layout.data_offset = draw(st.one_of(st.just(0), st.integers(*UINT32)))
    return msg


# -- oracle: is a message bad? -----------------------------------------------------------------
def _stamp_bad(stamp) -> bool:
    return stamp.nanosec >= 1_000_000_000


def joint_state_bad(msg: JointState, needs: dict) -> bool:
    """Bad: a needed joint missing or repeated, a needed array not one per name, a needed
    value not finite, or a stamp with nanosec >= 1e9 (``needs``: field -> joints read)."""
    got = list(msg.name)
    needed = {n for names in needs.values() for n in names}
    if _stamp_bad(msg.header.stamp) or any(got.count(n) != 1 for n in needed):
        return True
    for f, names in needs.items():
        values = getattr(msg, f)
        if len(values) != len(got) or not all(math.isfinite(values[got.index(n)])
                                              for n in names):
            return True
    return False


def raw_bad(data: bytes, needs: dict, check=None) -> bool:
    """Bad bytes: not a JointState rclpy can read, or a bad JointState (``check`` adds
    node-specific rules to :func:`joint_state_bad`)."""
    try:
        msg = deserialize_message(data, JointState)
    except Exception:  # noqa: BLE001 - whatever rclpy refuses is bad
        return True
    return joint_state_bad(msg, needs) or bool(check and check(msg))


def leg_length_bad(msg: JointState) -> bool:
    return not msg.position[list(msg.name).index(topics.LEG_JOINT)] > 0.0


def odom_bad(msg: Odometry) -> bool:
    v = (msg.pose.pose.position.x, msg.pose.pose.position.z, msg.twist.twist.linear.x)
    return _stamp_bad(msg.header.stamp) or not all(map(math.isfinite, v))


def path_bad(msg: Path) -> bool:
    """Bad: < 2 poses, a coordinate not finite or beyond 1e7 m, samples < 1e-6 m apart."""
    x = [q.pose.position.x for q in msg.poses]
    z = [q.pose.position.z for q in msg.poses]
    return (len(x) < 2 or not all(math.isfinite(v) and abs(v) <= 1e7 for v in x + z)
            or any(b - a < 1e-6 for a, b in zip(x, x[1:], strict=False)))


def multi_array_bad(msg: Float64MultiArray) -> bool:
    dims = msg.layout.dim
    return (len(msg.data) != 1 or not math.isfinite(msg.data[0]) or msg.layout.data_offset != 0
            or math.prod(d.size for d in dims) != 1)
