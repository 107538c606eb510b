"""/diagnostics reporting shared by the nodes (diagnostic_msgs/DiagnosticArray).

Two kinds of status, both on the absolute ``/diagnostics`` topic:

* **event reports**: one DiagnosticStatus named ``<node>/<check>`` (``<node>`` is the
  node's fully qualified name without the leading slash, e.g. ``simulator`` or
  ``h1/simulator``) with key/value details, published when the event happens;
  ``counts`` keeps how often each check fired;
* **heartbeat** (the ``diagnostic_updater`` convention): every ``period`` seconds of the
  *steady* clock, whatever the ROS time does, one status named ``<node>: status`` with the
  worst level reported since the previous heartbeat, the lifecycle state and the node's
  own health values.  A node that stops (crash, hang) stops its heartbeat, so a monitor
  (``rqt_runtime_monitor``, ``diagnostic_aggregator``, :func:`stale`) shows it as stale.

Repeated rejections are **throttled** (a flood of bad input must not cost a log line and a
diagnostic per message): the first ``bad_input`` per topic in a ``period`` is logged and
published at once; the next ones in that period are only counted, and the next report (or
the heartbeat) says how many were rejected meanwhile (``suppressed``).  ``counts`` always
counts every one, so the heartbeat's ``count/bad_input`` is exact.

Stamps: ``stamp()`` (default: the node's ROS clock) gives the header stamp, so every
status is stamped in the graph's one time base (see docs/ros.md, "Time").
"""
from __future__ import annotations

import time
from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSPolicyKind

from . import topics

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)
HARDWARE_ID = "mdslip"


def node_label(node) -> str:
    """The node's fully qualified name without the leading slash (``h1/simulator``)."""
    return node.get_fully_qualified_name().lstrip("/")


def policy_name(kind) -> str:
    try:
        return QoSPolicyKind(int(kind)).name
    except ValueError:
        return f"policy {int(kind)}"


class Diagnostics:
    """Publisher of diagnostics for ``node``; ``report`` also writes the log line.

    ``health()`` (optional) returns the node's key/values for the heartbeat and
    ``state()`` its lifecycle state label."""

    def __init__(self, node, period: float = 1.0, stamp=None, health=None, state=None):
        self.node = node
        self.label = node_label(node)
        self.pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                         topics.qos(topics.DIAGNOSTICS))
        self.counts: Counter = Counter()
        self.period = period
        self.suppressed: Counter = Counter()  # topic -> bad inputs not reported yet
        self.last_bad: dict = {}              # topic -> steady time of its last report
        self.worst = OK            # worst level reported since the last heartbeat
        self.last_message = ""
        self.beats = 0
        self.closed = False
        self.stamp = stamp or (lambda: node.get_clock().now().to_msg())
        self.health = health or dict
        self.state = state or (lambda: "active")
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = node.create_timer(period, self.heartbeat, clock=self.steady)

    def _publish(self, status: DiagnosticStatus):
        if self.closed:  # a timer event queued before the node was destroyed
            return
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.stamp()
        self.pub.publish(msg)

    def report(self, check: str, level, message: str, log: bool = True, **values):
        """Publish one status ``<node>/<check>`` at ``level`` with ``values`` as key/values."""
        self.counts[check] += 1
        if level > self.worst:
            self.worst, self.last_message = level, f"{check}: {message}"
        if log:  # one call site per severity: rclpy refuses a severity change per call site
            text, logger = f"{check}: {message}", self.node.get_logger()
            if level == ERROR:
                logger.error(text)
            elif level == WARN:
                logger.warning(text)
            else:
                logger.info(text)
        self._publish(DiagnosticStatus(
            level=level, name=f"{self.label}/{check}", message=message, hardware_id=HARDWARE_ID,
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()]))

    def bad_input(self, topic: str, error: Exception, action: str):
        """A rejected message: log + WARN naming the topic, the reason and the safe action;
        throttled per topic to one report per ``period`` (the others are counted)."""
        now = time.monotonic()
        if now - self.last_bad.get(topic, -1e300) < self.period:
            self.counts["bad_input"] += 1
            self.suppressed[topic] += 1
            self.worst = max(self.worst, WARN)
            return
        self.last_bad[topic] = now
        n = self.suppressed.pop(topic, 0)
        more = f" ({n} more rejected on {topic} in the last {self.period:g} s)" if n else ""
        self.report("bad_input", WARN, f"rejected message on {topic}: {error}; {action}{more}",
                    topic=topic, reason=str(error), action=action, suppressed=n)

    def _flush_suppressed(self):
        """One summary per topic with rejections not reported yet (at the heartbeat)."""
        for topic, n in sorted(self.suppressed.items()):
            self.counts["bad_input"] -= 1  # the summary is no new rejection
            self.report("bad_input", WARN, f"{n} more rejected messages on {topic} in the last "
                        f"{self.period:g} s", topic=topic, suppressed=n)
        self.suppressed.clear()

    def heartbeat(self):
        """The periodic ``<node>: status`` (steady clock)."""
        if self.closed:
            return
        self._flush_suppressed()
        state = self.state()
        level, message = self.worst, self.last_message or "ok"
        if state != "active":
            level, message = max(level, WARN), f"{state}" + (
                f"; {self.last_message}" if self.last_message else "")
        self.worst, self.last_message = OK, ""
        self.beats += 1
        values = {"lifecycle_state": state, **self.health(),
                  **{f"count/{k}": v for k, v in sorted(self.counts.items())}}
        self._publish(DiagnosticStatus(
            level=level, name=f"{self.label}: status", message=message, hardware_id=HARDWARE_ID,
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()]))

    # -- QoS events -----------------------------------------------------------------------------
    def incompatible_qos(self, topic: str, role: str):
        """Event callback for an entity on ``topic``: reports ``incompatible_qos`` (ERROR)."""
        def callback(info):
            policy = policy_name(info.last_policy_kind)
            self.report("incompatible_qos", ERROR, f"{role} on {topic}: a matching endpoint "
                        f"has an incompatible {policy} policy ({info.total_count} so far); no "
                        "messages flow between them", topic=topic, role=role, policy=policy,
                        total_count=info.total_count)
        return callback

    def destroy(self):
        self.closed = True
        self.node.destroy_timer(self.timer)


def stale(last_seen: dict, now: float, timeout: float) -> list[str]:
    """Names in ``last_seen`` ({status name: receive time}) not heard from for ``timeout``."""
    return sorted(n for n, t in last_seen.items() if now - t > timeout)
