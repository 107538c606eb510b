"""``recorder``: writes the stack's topics to a rosbag2 bag (MCAP + metadata.yaml) via rosbags.

Subscriptions are raw (the CDR bytes are written untouched) and are created as topics
appear in the graph, so late publishers are recorded too. Each topic's request QoS is
adapted to its publishers' offers the way ``ros2 bag record`` does (reliable / transient
local only when every publisher offers it), and the offered profiles are stored in the bag
so that ``ros2 bag play`` re-offers them. On SIGINT/SIGTERM the node first drains what is
still queued, then closes the bag, so it is complete and readable.  Every ``flush_period``
(steady clock) what was recorded goes to disk, so a bag whose recorder was killed can be
rebuilt with ``recorder --reindex <bag dir>`` (:func:`mdslip_ros.bag.reindex`).
"""
from __future__ import annotations

import importlib
import signal
import sys
import threading
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.validate_full_topic_name import validate_full_topic_name
from rclpy.validate_topic_name import validate_topic_name

from mdslip_ros import paramfile
from mdslip_ros.bag import BagWriter, qos_from_rclpy
from mdslip_ros.bag import main as bag_main
from mdslip_ros.diagnostics import Diagnostics
from mdslip_ros.params import declare
from mdslip_ros.specs import recorder_specs

SPECS = recorder_specs()
_SKIPPED = ("/rosout", "/parameter_events")  # per-node infrastructure, never bagged


def message_class(msgtype: str):
    """Python class of ``pkg/msg/Name`` (the typesupport a raw subscription needs)."""
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def request_qos(offers, depth: int) -> QoSProfile:
    """Subscription QoS compatible with every offered profile (as ``ros2 bag record``)."""
    reliable = bool(offers) and all(
        o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(
        o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class RecorderNode(Node):
    """Record topics to a rosbag2 bag; :meth:`close` (or destroying the node) finishes it."""

    def __init__(self, name: str = "recorder", **kwargs):
        super().__init__(name, **kwargs)
        p = declare(self, SPECS)
        self._wanted = self._resolve_topics(p["topics"], p["all_topics"])
        self._all = bool(p["all_topics"])
        self._depth = int(p["queue_depth"])
        self.drain_quiet = float(p["drain_quiet"])
        output = p["output"] or time.strftime("mdslip_%Y%m%d_%H%M%S", time.gmtime())
        self.bag = BagWriter(output, storage=p["storage"])
        self._subs = {}
        self._last_rx = time.monotonic()
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # runs with use_sim_time too
        self._timer = self.create_timer(float(p["discovery_period"]), self.discover,
                                        clock=steady)
        self._flush_timer = self.create_timer(float(p["flush_period"]), self.flush, clock=steady)
        self.diag = Diagnostics(self, period=p["diagnostic_period"], health=lambda: {
            "bag": str(self.bag.path), "topics": len(self.bag.counts),
            "messages": sum(self.bag.counts.values())})
        self.get_logger().info(f"recording to {self.bag.path} ({p['storage']})")
        self.discover()

    def _resolve_topics(self, names, all_topics: bool) -> set[str]:
        if not names and not all_topics:
            raise ValueError("topics: give at least one topic name, or set all_topics:=true")
        resolved = set()
        for name in names:
            try:
                validate_topic_name(name)
                full = self.resolve_topic_name(name)
                validate_full_topic_name(full)
                resolved.add(full)
            except (NameValidationException, _rclpy.RCLError) as exc:  # rcl's resolve errors
                raise ValueError(f"topics: {name!r} is not a valid topic name ({exc})") from None
        return resolved

    def _wants(self, topic: str) -> bool:
        return topic not in _SKIPPED if self._all else topic in self._wanted

    def discover(self) -> None:
        """Subscribe to wanted topics that now have publishers (called periodically)."""
        if not self.bag.is_open:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or not self._wants(topic):
                continue
            infos = [i for i in self.get_publishers_info_by_topic(topic)
                     if i.topic_type == types[0]]
            if infos:
                self._subscribe(topic, types[0], infos)

    def _subscribe(self, topic: str, msgtype: str, infos) -> None:
        offers = [i.qos_profile for i in infos]
        type_hash = str(infos[0].topic_type_hash)
        type_hash = type_hash if type_hash.startswith("RIHS01_") else None
        self.bag.add_topic(topic, msgtype, [qos_from_rclpy(o) for o in offers], type_hash)
        qos = request_qos(offers, self._depth)
        self._subs[topic] = self.create_subscription(
            message_class(msgtype), topic, lambda raw, t=topic: self._on_message(t, raw),
            qos, raw=True)
        self.get_logger().info(
            f"recording {topic} [{msgtype}] {qos.reliability.name.lower()}/"
            f"{qos.durability.name.lower()} from {len(infos)} publisher(s)")

    def _on_message(self, topic: str, raw: bytes) -> None:
        if self.bag.is_open:
            self.bag.write(topic, self.get_clock().now().nanoseconds, raw)
            self._last_rx = time.monotonic()

    def flush(self) -> None:
        """Everything written so far to disk (recoverable by reindex after a crash)."""
        if self.bag.is_open:
            self.bag.flush()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        return dict(self.bag.counts)

    def drain(self, executor, max_wait: float = 10.0) -> None:
        """Spin until no message arrived for ``drain_quiet`` s (at most ``max_wait`` s)."""
        start = time.monotonic()
        self._last_rx = start
        while (time.monotonic() - self._last_rx < self.drain_quiet
               and time.monotonic() - start < max_wait and self.context.ok()):
            executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        """Close the bag (index + metadata.yaml); later messages are ignored."""
        if self.bag.is_open:
            self.bag.close()
            total = sum(self.bag.counts.values())
            self.get_logger().info(
                f"closed {self.bag.path}: {total} messages on {len(self.bag.counts)} topics")

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def _stop_on_signals() -> threading.Event:
    """SIGINT/SIGTERM set the returned event instead of killing the context at once."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def main(args=None) -> int:
    """Console script ``recorder``: record until SIGINT/SIGTERM, then drain and close.
    ``recorder --reindex <bag dir>`` rebuilds the bag of a recorder that died."""
    argv = sys.argv[1:] if args is None else list(args)
    if "--reindex" in argv:
        return bag_main(["reindex", *argv[argv.index("--reindex") + 1:]])
    if not paramfile.args_ok("recorder", sys.argv if args is None else args):
        return 1
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = _stop_on_signals()
    node = None
    code = 0
    try:
        from rclpy.parameter import Parameter
        node = RecorderNode(parameter_overrides=[  # -p after --params-file wins
            Parameter(k, value=v) for k, v in paramfile.cli_parameters(
                sys.argv if args is None else args).items()])
        executor = EventsExecutor()  # far cheaper per message than a wait-set executor
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        node.drain(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:  # refused parameters (range named)
        rclpy.logging.get_logger("recorder").error(f"refused: {exc}")
        code = 1  # as the other node executables (mdslip_ros.entry)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
