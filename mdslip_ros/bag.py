"""rosbag2 helpers on top of ``rosbags``: QoS conversion, type definitions, writing, reading.

Bags are written as rosbag2 metadata version 9 (ROS 2 Jazzy): ``metadata.yaml`` lists
``offered_qos_profiles`` per topic as a YAML sequence, and each MCAP channel carries the same
profiles as a serialized YAML string, as ``rosbag2_storage`` itself does for version 9.
This module never imports rclpy at module level, so the readers work without ROS.

A bag whose recorder died (SIGKILL, power loss) has no ``metadata.yaml`` and, for MCAP,
no summary or footer.  The recorder flushes what it has every ``flush_period``
(:meth:`BagWriter.flush`: complete MCAP chunks, or an sqlite3 commit), and
:func:`reindex` rebuilds a complete, readable bag from whatever complete records are
on disk::

    python -m mdslip_ros.bag reindex <bag dir>      # or: recorder --reindex <bag dir>
"""
from __future__ import annotations

import os
import shutil
import sqlite3
import struct
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.interfaces import (
    Nodetype,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

BAG_VERSION = 9
"""rosbag2 metadata version written (Jazzy)."""

STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
"""Storage identifiers accepted by :class:`BagWriter`."""

_NS_PER_S = 1_000_000_000


def _qos_time(duration) -> QosTime:
    """rclpy Duration (ns) -> rosbag2 ``{sec, nsec}`` (infinite stays INT64_MAX ns)."""
    sec, nsec = divmod(int(duration.nanoseconds), _NS_PER_S)
    return QosTime(sec, nsec)


def qos_from_rclpy(profile) -> Qos:
    """Convert an rclpy ``QoSProfile`` (as offered by a publisher) to a rosbags ``Qos``.

    rclpy policy enums share the rmw integer values with the rosbags enums.
    """
    return Qos(
        QosHistory(int(profile.history)),
        int(profile.depth),
        QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)),
        _qos_time(profile.deadline),
        _qos_time(profile.lifespan),
        QosLiveliness(int(profile.liveliness)),
        _qos_time(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


def _msg_file(msgtype: str) -> Path | None:
    """Find ``share/<pkg>/msg/<Name>.msg`` for ``pkg/msg/Name`` on AMENT_PREFIX_PATH."""
    pkg, _, name = msgtype.split("/")
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        path = Path(prefix) / "share" / pkg / "msg" / f"{name}.msg"
        if prefix and path.is_file():
            return path
    return None


def ensure_type(typestore, msgtype: str) -> None:
    """Register ``msgtype`` (and the types it uses) in ``typestore`` from installed .msg files.

    Raises ValueError naming the type when no definition can be found.
    """
    pending = [msgtype]
    while pending:
        name = pending.pop()
        if name in typestore.fielddefs:
            continue
        path = _msg_file(name)
        if path is None:
            raise ValueError(
                f"message type {name!r}: no definition in the rosbags Jazzy store and no "
                "share/<pkg>/msg/<Name>.msg on AMENT_PREFIX_PATH")
        types = get_types_from_msg(path.read_text(), name)
        typestore.register(types)
        pending.extend(_used_types(typestore, name))


def _used_types(typestore, msgtype: str) -> list[str]:
    """Names of the complex types a registered message refers to that are not yet known."""
    used = []
    for _, (kind, spec) in typestore.fielddefs[msgtype][1]:
        inner = spec if kind == Nodetype.NAME else (
            spec[0][1] if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE)
            and spec[0][0] == Nodetype.NAME else None)
        if isinstance(inner, str) and inner not in typestore.fielddefs:
            used.append(inner)
    return used


def jazzy_typestore():
    """A fresh rosbags type store with the ROS 2 Jazzy standard messages."""
    return get_typestore(Stores.ROS2_JAZZY)


class BagWriter:
    """Append raw CDR messages to a new rosbag2 bag (one connection per topic).

    ``path`` must not exist yet. ``storage`` is ``"mcap"`` (default) or ``"sqlite3"``.
    Timestamps are receive times in ns. Call :meth:`close` to write the index and
    ``metadata.yaml``; a bag that was never closed is not readable.
    """

    def __init__(self, path: str | os.PathLike, storage: str = "mcap", typestore=None):
        if storage not in STORAGES:
            raise ValueError(f"storage: {storage!r} is not one of {sorted(STORAGES)}")
        path = Path(path)
        if path.exists():
            raise ValueError(f"output: {str(path)!r} exists already; give a new bag directory")
        self.path = path
        self.typestore = typestore or jazzy_typestore()
        self._writer = Writer(path, version=BAG_VERSION, storage_plugin=STORAGES[storage])
        self._writer.open()
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}

    @property
    def is_open(self) -> bool:
        """True until :meth:`close` has run."""
        return self._writer is not None

    def add_topic(self, topic: str, msgtype: str, offered_qos: list[Qos] = (),
                  type_hash: str | None = None) -> None:
        """Register ``topic`` of ``msgtype`` with the publishers' offered QoS profiles.

        ``type_hash`` is the RIHS01 hash the publishers announced; it is stored when given
        (ROS does the same), otherwise the hash of the known definition is stored.
        """
        if topic in self._connections:
            raise ValueError(f"topic {topic!r} is already in the bag")
        ensure_type(self.typestore, msgtype)
        msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
        rihs01 = type_hash or self.typestore.hash_rihs01(msgtype)
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=list(offered_qos))
        self.counts[topic] = 0

    def has_topic(self, topic: str) -> bool:
        """Whether ``topic`` has a connection in the bag."""
        return topic in self._connections

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message received at ``stamp_ns``."""
        self._writer.write(self._connections[topic], int(stamp_ns), data)
        self.counts[topic] += 1

    def flush(self) -> None:
        """Put everything written so far on disk in a form :func:`reindex` can recover
        after a crash: the pending MCAP chunk is closed and the file flushed (sqlite3:
        a commit)."""
        storage = getattr(self._writer, "storage", None)
        if storage is None:
            return
        if hasattr(storage, "close_chunk"):  # MCAP
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        elif hasattr(storage, "conn"):  # sqlite3
            storage.conn.commit()

    def close(self) -> None:
        """Finish the storage file and write ``metadata.yaml`` (idempotent)."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()


@dataclass(frozen=True)
class BagMessage:
    """One message read back: topic, type, receive time (ns), raw CDR and decoded message."""

    topic: str
    msgtype: str
    stamp_ns: int
    raw: bytes
    msg: object


def read_bag(path: str | os.PathLike, topics: list[str] | None = None) -> list[BagMessage]:
    """All messages of a rosbag2 bag (optionally only ``topics``) in receive-time order."""
    out = []
    with AnyReader([Path(path)], default_typestore=jazzy_typestore()) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, stamp, raw in reader.messages(connections=conns):
            out.append(BagMessage(conn.topic, conn.msgtype, stamp, bytes(raw),
                                  reader.deserialize(raw, conn.msgtype)))
    return out


def read_metadata(path: str | os.PathLike) -> dict:
    """The ``rosbag2_bagfile_information`` mapping of a bag's ``metadata.yaml``."""
    from ruamel.yaml import YAML

    text = (Path(path) / "metadata.yaml").read_text()
    return YAML(typ="safe").load(text)["rosbag2_bagfile_information"]


def topic_counts(path: str | os.PathLike) -> dict[str, int]:
    """Message count per topic as recorded in ``metadata.yaml``."""
    info = read_metadata(path)
    return {t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"]}


# -- recovery of a bag whose recorder died ---------------------------------------------------
_MAGIC = b"\x89MCAP0\r\n"


@dataclass
class _Channel:
    topic: str
    msgtype: str
    encoding: str
    qos: list
    msgdef: str


def _mcap_str(buf, pos):
    (n,) = struct.unpack_from("<I", buf, pos)
    return bytes(buf[pos + 4:pos + 4 + n]).decode(), pos + 4 + n


def scan_mcap(path: str | os.PathLike):
    """Channels and messages of the complete records of an MCAP file, even a truncated one.

    Returns (channels {id: _Channel}, messages [(channel id, log time ns, data)]); a
    record cut off by the end of the file ends the scan."""
    from rosbags.rosbag2.storage_mcap import DECOMPRESSORS, get_qos

    data = Path(path).read_bytes()
    if data[:8] != _MAGIC:
        raise ValueError(f"{path}: not an MCAP file")
    schemas, channels, messages = {}, {}, []

    def visit(op, rec):
        if op == 0x03:      # schema: id, name, encoding, data
            (sid,) = struct.unpack_from("<H", rec)
            name, pos = _mcap_str(rec, 2)
            _, pos = _mcap_str(rec, pos)
            text, _ = _mcap_str(rec, pos)
            schemas[sid] = (name, text)
        elif op == 0x04:    # channel: id, schema id, topic, encoding, metadata
            cid, sid = struct.unpack_from("<HH", rec)
            topic, pos = _mcap_str(rec, 4)
            encoding, pos = _mcap_str(rec, pos)
            (n,) = struct.unpack_from("<I", rec, pos)
            name, text = schemas.get(sid, ("", ""))
            channels[cid] = _Channel(topic, name, encoding,
                                     get_qos(bytes(rec[pos + 4:pos + 4 + n])), text)
        elif op == 0x05:    # message: channel, sequence, log time, publish time, data
            cid, _, log_time = struct.unpack_from("<HIQ", rec)
            messages.append((cid, log_time, bytes(rec[22:])))
        elif op == 0x06:    # chunk: start, end, size, crc, compression, records
            size = struct.unpack_from("<Q", rec, 16)[0]
            compression, pos = _mcap_str(rec, 28)
            (n,) = struct.unpack_from("<Q", rec, pos)
            inner = DECOMPRESSORS[compression](bytes(rec[pos + 8:pos + 8 + n]), size)
            for op2, rec2 in _records(inner, 0, len(inner)):
                visit(op2, rec2)

    for op, rec in _records(data, 8, len(data)):
        if op in (0x02, 0x0F):  # footer, data end
            break
        visit(op, rec)
    return channels, messages


def _records(buf, pos, end):
    view = memoryview(buf)
    while pos + 9 <= end:
        op, n = struct.unpack_from("<BQ", buf, pos)
        if pos + 9 + n > end:
            return  # truncated record: the recorder died while writing it
        yield op, view[pos + 9:pos + 9 + n]
        pos += 9 + n


def _scan_sqlite(path: Path):
    from rosbags.rosbag2.metadata import parse_qos

    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        defs = {}
        try:
            defs = {t: d for t, d in conn.execute(
                "SELECT topic_type, encoded_message_definition FROM message_definitions")}
        except sqlite3.DatabaseError:
            pass
        channels = {cid: _Channel(name, typ, fmt, parse_qos(qos) if qos else [],
                                  defs.get(typ, ""))
                    for cid, name, typ, fmt, qos, *_ in conn.execute("SELECT * FROM topics")}
        messages = list(conn.execute(
            "SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id"))
    finally:
        conn.close()
    return channels, messages


def reindex(path: str | os.PathLike) -> dict[str, int]:
    """Rebuild a complete bag (storage file + ``metadata.yaml``) in place from the readable
    records of a bag whose recorder died; returns the message count per topic.

    MCAP: every complete record (chunks the recorder flushed) is kept; sqlite3: every
    committed row.  A bag that already has ``metadata.yaml`` is rebuilt the same way."""
    path = Path(path)
    mcaps, dbs = sorted(path.glob("*.mcap")), sorted(path.glob("*.db3"))
    if not mcaps and not dbs:
        raise ValueError(f"{path}: no .mcap or .db3 file to reindex")
    storage = "mcap" if mcaps else "sqlite3"
    channels, messages = {}, []
    for f in mcaps or dbs:
        ch, msgs = scan_mcap(f) if storage == "mcap" else _scan_sqlite(f)
        offset = max(channels, default=0)
        channels.update({cid + offset: c for cid, c in ch.items()})
        messages.extend((cid + offset, t, d) for cid, t, d in msgs)
    messages.sort(key=lambda m: m[1])
    tmp = Path(tempfile.mkdtemp(prefix=".reindex-", dir=path.parent))
    try:
        writer = BagWriter(tmp / path.name, storage=storage)
        topics = {}
        for cid, c in channels.items():
            if c.topic in topics:
                topics[cid] = topics[c.topic]
                continue
            try:
                ensure_type(writer.typestore, c.msgtype)
            except ValueError:
                if not c.msgdef:
                    raise
                writer.typestore.register(get_types_from_msg(c.msgdef, c.msgtype))
            writer.add_topic(c.topic, c.msgtype, c.qos)
            topics[cid] = topics[c.topic] = c.topic
        for cid, t, d in messages:
            if cid in topics:
                writer.write(topics[cid], t, d)
        writer.close()
        for f in mcaps or dbs:
            f.unlink()
        (path / "metadata.yaml").unlink(missing_ok=True)
        for f in (tmp / path.name).iterdir():
            shutil.move(str(f), path / f.name)
        return dict(writer.counts)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    """``python -m mdslip_ros.bag reindex <bag dir> ...``"""
    argv = sys.argv[1:] if argv is None else list(argv)
    if len(argv) < 2 or argv[0] != "reindex":
        print("usage: python -m mdslip_ros.bag reindex <bag dir> [<bag dir> ...]",
              file=sys.stderr)
        return 2
    status = 0
    for bag in argv[1:]:
        try:
            counts = reindex(bag)
        except (OSError, ValueError) as e:
            print(f"reindex: {bag}: {e}", file=sys.stderr)
            status = 1
            continue
        print(f"reindexed {bag}: {sum(counts.values())} messages on {len(counts)} topics")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
