"""rosbag2 helpers on top of ``rosbags``: QoS conversion, type definitions, writing, reading.

Bags are written as rosbag2 metadata version 9 (ROS 2 Jazzy): ``metadata.yaml`` lists
``offered_qos_profiles`` per topic as a YAML sequence, and each MCAP channel carries the same
profiles as a serialized YAML string, as ``rosbag2_storage`` itself does for version 9.
This module never imports rclpy at module level, so the readers work without ROS.
"""
from __future__ import annotations

import os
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
