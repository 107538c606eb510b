"""``stance_controller``: answers every leg state with an actuator command.

* touchdown event: builds the stance law of the chosen model from the measured
  touchdown state with the current plan's controls
  (``MDSLIP.stance_law(td, C0, C1)``, ``TDSLIP.stance_law(td, alpha)``,
  ``SLIP.stance_law(td)``) and answers with its command at stance time 0;
* leg state in stance: ``law(t - t_td, x) -> (dr_act, tau)``;
* leg state in flight, liftoff event, new plan: the leg angle command theta_td
  with no torque and dr_act = 0.

Each command is published stamped (``LEG_COMMAND``, the stamp of the state it
answers) and as a ros2_control forward command.  Bad input is never applied:
the answer is the safe command (tau = 0, dr_act held at its touchdown value,
leg angle held).  A steady-clock watchdog publishes the safe command when the
last leg state in stance is older than ``watchdog_timeout``.
"""
from __future__ import annotations

import math
import time
from collections import deque

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from mdslip_core.state import Command

from . import conversions as cv
from . import topics
from .diagnostics import ERROR, WARN, Diagnostics
from .entry import run
from .params import MODEL, ROBOT, Spec, declare_model_node

SPECS = ROBOT + (
    MODEL,
    Spec("theta_td_default", 0.25, "touchdown angle used before the first plan [rad]",
         -1.5, 1.5),
    Spec("watchdog_timeout", 0.25, "stance leg state older than this (steady clock) gives the "
         "safe command [s]", 1e-4, 60.0),
)


class StanceController(Node):
    """The stance controller node; ``sent`` keeps the last commands sent."""

    def __init__(self, name: str = "stance_controller", **kwargs):
        super().__init__(name, **kwargs)
        self.cfg, self.p, self.model_name, self.model = declare_model_node(self, SPECS)
        self.diag = Diagnostics(self)
        self.theta_td = self.cfg["theta_td_default"]
        self.controls = {n: 0.0 for n in self.model.controls}
        self.law = None           # stance law of the current stance (None in flight)
        self.t0_ns = 0            # touchdown stamp
        self.dr_td = 0.0          # dr_act at touchdown (held by the safe command)
        self.last_ns = -1         # newest leg-state stamp answered
        self.watchdog_tripped = False
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.last_rx = time.monotonic()
        self._out = None  # reused command message
        self.sent = deque(maxlen=100)  # the last commands sent (dimensionless)
        self.pub = self.create_publisher(topics.TYPES[topics.LEG_COMMAND], topics.LEG_COMMAND,
                                         topics.QOS[topics.LEG_COMMAND])
        self.fwd = self.create_publisher(topics.TYPES[topics.FORWARD_COMMAND],
                                         topics.FORWARD_COMMAND, topics.QOS[topics.FORWARD_COMMAND])
        for name, cb in ((topics.LEG_STATE, self._on_leg_state), (topics.TOUCHDOWN, self._on_td),
                         (topics.LIFTOFF, self._on_liftoff), (topics.PLAN, self._on_plan)):
            self.create_subscription(topics.TYPES[name], name, cb, topics.QOS[name])
        self.fwd_listened = False  # forward commands go out only when someone listens
        period = min(self.cfg["watchdog_timeout"] / 4.0, 0.05)
        self.create_timer(period, self._watchdog, clock=self.steady)

    @property
    def in_stance(self) -> bool:
        return self.law is not None

    # -- commands ------------------------------------------------------------------------------
    def flight_command(self) -> Command:
        return Command(0.0, 0.0, self.theta_td)

    def safe_command(self) -> Command:
        """No torque, dr_act held at its touchdown value, leg angle held."""
        if self.in_stance:
            return Command(self.dr_td, 0.0, self.law.touchdown.theta)
        return self.flight_command()

    def send(self, cmd: Command, ns: int):
        self._out = cv.command_msg(cmd, ns, self.p, self._out)
        self.pub.publish(self._out)
        if self.fwd_listened:
            self.fwd.publish(cv.forward_command_msg(cmd, self.p))
        self.sent.append(cmd)

    def stance_command(self, ns: int, x) -> Command:
        """The stance law's (dr_act, tau) at the sample ``ns`` for leg state ``x``."""
        t = cv.core((ns - self.t0_ns) * 1e-9, "time", self.p)
        dr, tau = self.law(t, (x.r, x.theta, x.rdot, x.thetadot))
        cmd = Command(float(dr), float(tau), x.theta)
        if not all(math.isfinite(v) for v in (cmd.dr_act, cmd.tau)):
            raise ValueError(f"stance law gave a non-finite command {cmd}")
        return cmd

    # -- inputs ----------------------------------------------------------------------------------
    def _stamp(self, msg, topic: str):
        """Stamp in ns if newer than the last answered one, else None (reported)."""
        ns = cv.from_stamp(msg.header.stamp)
        if ns < self.last_ns:
            self.diag.bad_input(topic, ValueError(f"stamp {ns} ns is older than {self.last_ns} "
                                                  "ns"), "message dropped, no answer")
            return None
        self.last_ns = ns
        return ns

    def _on_leg_state(self, msg):
        ns = self._stamp(msg, topics.LEG_STATE)
        if ns is None:
            return
        self.last_rx, self.watchdog_tripped = time.monotonic(), False
        try:
            x = cv.leg_state_from_msg(msg, self.p)
            cmd = self.stance_command(ns, x) if self.in_stance else self.flight_command()
        except ValueError as e:
            self.diag.bad_input(topics.LEG_STATE, e, "safe command sent")
            cmd = self.safe_command()
        self.send(cmd, ns)

    def _on_td(self, msg):
        ns = self._stamp(msg, topics.TOUCHDOWN)
        if ns is None:
            return
        self.last_rx, self.watchdog_tripped = time.monotonic(), False
        try:
            td = cv.leg_state_from_msg(msg, self.p)
            law = self.model.stance_law(td, **self.controls)
            self.law, self.t0_ns = law, ns
            cmd = self.stance_command(ns, td)
            if law.failure:
                self.diag.report("stance_law", WARN, f"the law predicts {law.failure.name} "
                                 "from this touchdown", failure=law.failure.name)
        except ValueError as e:
            self.diag.bad_input(topics.TOUCHDOWN, e, "no stance law; safe command sent")
            self.law, self.dr_td = None, 0.0
            self.send(Command(0.0, 0.0, self.theta_td), ns)
            return
        self.dr_td = cmd.dr_act
        self.send(cmd, ns)

    def _on_liftoff(self, msg):
        ns = self._stamp(msg, topics.LIFTOFF)
        if ns is None:
            return
        self.law = None
        self.send(self.flight_command(), ns)

    def _on_plan(self, msg):
        """A plan answers an apex: if that apex is newer than the touchdown of the current
        stance (a stance that ended without liftoff, e.g. a fall and reset), the hopper is in
        flight.  A late plan for the apex before this stance only updates the next stride."""
        ns = cv.from_stamp(msg.header.stamp)
        try:
            self.theta_td, self.controls = cv.plan_from_msg(msg, self.model_name, self.p)
        except ValueError as e:
            self.diag.bad_input(topics.PLAN, e, "previous plan kept")
        if self.in_stance and ns > self.t0_ns:
            self.law = None
        if not self.in_stance and ns >= self.last_ns:
            self.last_ns = ns
            self.send(self.flight_command(), ns)

    def _watchdog(self):
        self.fwd_listened = self.fwd.get_subscription_count() > 0  # graph query, not per sample
        if not self.in_stance or self.watchdog_tripped:
            return
        age = time.monotonic() - self.last_rx
        if age > self.cfg["watchdog_timeout"]:
            self.watchdog_tripped = True
            self.diag.report("watchdog", ERROR, f"leg state is {age:.3f} s old in stance; safe "
                             "command (tau = 0, dr_act held)", age=age)
            self.send(self.safe_command(), self.last_ns)


def main(args=None) -> int:
    return run(StanceController, args)


if __name__ == "__main__":
    raise SystemExit(main())
