"""The one value of a forward command stream message, read from and written as CDR bytes.

A ``std_msgs/Float64MultiArray`` on the wire (classic CDR, alignment relative to byte 4):
encapsulation header (4 bytes), ``layout.dim`` (uint32 count, then per dimension: label
string (uint32 length with the NUL, bytes), ``size`` uint32, ``stride`` uint32),
``layout.data_offset`` uint32, ``data`` (uint32 count, float64s aligned to 8).  Reading the
bytes skips building message objects per sample (the driver takes three streams per tick);
the checks are :func:`mdslip_ros.conversions.stream_value_from_msg`'s, with the same
messages, so a raw and a message subscription accept and refuse the same commands
(``test_raw_stream_value_agrees_with_the_message_reader``).  :class:`StreamWriter` writes
the bytes rclpy serializes for :func:`mdslip_ros.conversions.stream_msg` (its template,
with the value patched in), so the guard publishes three streams per sample without
building messages (``test_stream_writer_bytes_are_rclpys``).
"""
from __future__ import annotations

import math
import struct

_ORDER = {b"\x00\x01": "<", b"\x00\x00": ">"}


def stream_value_from_raw(data: bytes, topic: str) -> float:
    """The single finite value of a serialized Float64MultiArray (ValueError otherwise)."""
    order = _ORDER.get(bytes(data[:2]))
    if order is None:
        raise ValueError(f"{topic}: not a CDR-encoded message")
    u32 = struct.Struct(order + "I").unpack_from
    try:
        pos, dims = 4, []
        (n,) = u32(data, pos)
        if n > 1000:
            raise ValueError(f"{n} layout dimensions")
        pos += 4
        for _ in range(n):
            (length,) = u32(data, pos)
            pos += 4 + length
            pos += -(pos - 4) % 4
            size, _stride = struct.unpack_from(order + "II", data, pos)
            dims.append(size)
            pos += 8
        offset, count = struct.unpack_from(order + "II", data, pos)
        pos += 8
        values = ()
        if count:
            pos += -(pos - 4) % 8
            if count > 1000 or pos + 8 * count > len(data):
                raise ValueError(f"data of {count} doubles past the end")
            values = struct.unpack_from(f"{order}{count}d", data, pos)
    except struct.error as e:
        raise ValueError(f"{topic}: malformed Float64MultiArray bytes ({e})") from None
    if count != 1:
        raise ValueError(f"{topic}: data needs 1 entry (one joint), got {count}")
    if offset != 0 or (dims and math.prod(dims) != 1):
        raise ValueError(f"{topic}: layout must describe 1 entry at offset 0, got sizes "
                         f"{dims}, data_offset {offset}")
    if not math.isfinite(values[0]):
        raise ValueError(f"{topic}.data[0] must be finite, got {values[0]!r}")
    return values[0]


class StreamWriter:
    """``encode(value)``: the CDR bytes of ``conversions.stream_msg(value)``, from a template
    that rclpy serialized once (the double found by a sentinel, so no layout is assumed)."""

    _SENTINEL = -1.2345678901234567e-300

    def __init__(self):
        from rclpy.serialization import serialize_message

        from .conversions import stream_msg
        self._template = bytes(serialize_message(stream_msg(self._SENTINEL)))
        order = _ORDER[self._template[:2]]
        self._pack = struct.Struct(order + "d")
        self._at = self._template.index(self._pack.pack(self._SENTINEL))

    def encode(self, value: float) -> bytes:
        v = self._pack.pack(float(value))
        return self._template[:self._at] + v + self._template[self._at + 8:]
