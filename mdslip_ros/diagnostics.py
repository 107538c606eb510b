"""/diagnostics reporting shared by the nodes (diagnostic_msgs/DiagnosticArray).

Each report is one DiagnosticStatus named ``<node>/<check>`` with key/value
details; ``counts`` keeps how often each check fired (for summaries and tests).
"""
from __future__ import annotations

from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from . import topics

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


class Diagnostics:
    """Publisher of diagnostics for ``node``; ``report`` also writes the log line."""

    def __init__(self, node):
        self.node = node
        self.pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                         topics.DIAGNOSTICS_QOS)
        self.counts: Counter = Counter()

    def report(self, check: str, level, message: str, log: bool = True, **values):
        """Publish one status ``<node>/<check>`` at ``level`` with ``values`` as key/values."""
        self.counts[check] += 1
        if log:  # one call site per severity: rclpy refuses a severity change per call site
            text, logger = f"{check}: {message}", self.node.get_logger()
            if level == ERROR:
                logger.error(text)
            elif level == WARN:
                logger.warning(text)
            else:
                logger.info(text)
        status = DiagnosticStatus(
            level=level, name=f"{self.node.get_name()}/{check}", message=message,
            hardware_id="mdslip", values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)

    def bad_input(self, topic: str, error: Exception, action: str):
        """A rejected message: log + WARN naming the topic, the reason and the safe action."""
        self.report("bad_input", WARN, f"rejected message on {topic}: {error}; {action}",
                    topic=topic, reason=str(error), action=action)
