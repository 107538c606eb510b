"""An independent MCAP reader for the bag tests: the file walked record by record by the
format's opcodes (magic, schema, channel, message, chunk, metadata, footer), without the
mcap or rosbags libraries."""
import struct


def _string(buf, pos):
    (n,) = struct.unpack_from("<I", buf, pos)
    return buf[pos + 4:pos + 4 + n].decode(), pos + 4 + n


def _string_map(buf, pos):
    (n,) = struct.unpack_from("<I", buf, pos)
    end, out = pos + 4 + n, {}
    pos += 4
    while pos < end:
        key, pos = _string(buf, pos)
        out[key], pos = _string(buf, pos)
    return out, end


def _records(buf, pos, end):
    while pos < end:
        op, n = struct.unpack_from("<BQ", buf, pos)
        yield op, buf[pos + 9:pos + 9 + n]
        pos += 9 + n


def walk_mcap(path):
    """Independent MCAP reader (spec opcodes): channels, schemas, messages, metadata."""
    data = path.read_bytes()
    magic = b"\x89MCAP0\r\n"
    assert data[:8] == magic and data[-8:] == magic
    channels, schemas, counts, metadata = {}, {}, {}, {}

    def visit(op, rec):
        if op == 0x03:  # schema
            sid, = struct.unpack_from("<H", rec)
            schemas[sid], _ = _string(rec, 2)
        elif op == 0x04:  # channel
            cid, sid = struct.unpack_from("<HH", rec)
            topic, pos = _string(rec, 4)
            encoding, pos = _string(rec, pos)
            channels[cid] = (topic, schemas[sid], encoding, _string_map(rec, pos)[0])
        elif op == 0x05:  # message
            cid, = struct.unpack_from("<H", rec)
            counts[channels[cid][0]] = counts.get(channels[cid][0], 0) + 1
        elif op == 0x06:  # chunk (uncompressed): start, end, size, crc, compression, records
            compression, pos = _string(rec, 28)
            assert compression == ""
            (n,) = struct.unpack_from("<Q", rec, pos)
            for inner in _records(rec, pos + 8, pos + 8 + n):
                visit(*inner)
        elif op == 0x0C:  # metadata
            name, pos = _string(rec, 0)
            metadata[name] = _string_map(rec, pos)[0]

    for op, rec in _records(data, 8, len(data) - 8):
        if op == 0x02:  # footer: the summary is a repeat of what was seen
            break
        visit(op, rec)
    return channels, counts, metadata
