"""``stance_controller``: answers every leg state with an actuator command.

* touchdown event: builds the stance law of the chosen model from the measured
  touchdown state with the current plan's controls
  (``MDSLIP.stance_law(td, C0, C1)``, ``TDSLIP.stance_law(td, alpha)``,
  ``SLIP.stance_law(td)``) and answers with its command at stance time 0;
* leg state in stance: ``law(t - t_td, x) -> (dr_act, tau)``;
* leg state in flight, liftoff event, new plan: the leg angle command theta_td
  with no torque and dr_act = 0, or ``-flight_retract`` from the liftoff to the next plan
  (the apex) for a leg with mass (:func:`mdslip_core.models.flight.flight_leg_command`).

**Events by their own stamps**: the phase of a sample is decided by its stamp, not by
arrival order.  A stance is the interval [touchdown stamp, liftoff stamp); a touchdown
that arrives after later samples (a debounced contact estimator, a reordering) still
starts its stance: the law is built from the touchdown state with t = 0 at its stamp,
and every later sample is answered by the law at ``t = stamp - touchdown stamp``;
samples already answered are not answered again (they were answered as what they were
then).  A late liftoff ends the stance at its stamp the same way.  Only events that
belong to an earlier stance (a touchdown older than the last liftoff, a liftoff older
than the current touchdown) are dropped.

Each command is published stamped (``LEG_COMMAND``, the stamp of the state it answers);
``command_guard`` forwards it to the ros2_control forward command streams.  Bad input
is never applied: the answer is the safe command (tau = 0, dr_act and the leg angle
held where they are).  The safe command also answers every sample while
the e-stop (``hopper/estop``, latched Bool) is pressed and is sent once on lifecycle
deactivation.  A steady-clock watchdog publishes the safe command when the last leg
state in stance is older than ``watchdog_timeout``.

The leg states are read by joint name (``leg_joint``, ``hip_joint``; other joints are
ignored) from raw CDR bytes (:func:`mdslip_ros.conversions.leg_state_from_raw`).
"""
from __future__ import annotations

import math
import time
from collections import deque

from rclpy.clock import Clock, ClockType

from mdslip_core.models.flight import flight_leg_command
from mdslip_core.state import Command

from . import conversions as cv
from . import topics
from .diagnostics import ERROR, OK, WARN
from .entry import run
from .managed import ManagedNode
from .params import joint_names, make_model, robot_params
from .specs import STANCE_CONTROLLER as SPECS


class StanceController(ManagedNode):
    """The stance controller node; ``sent`` keeps the last commands sent."""

    SPECS = SPECS

    def __init__(self, name: str = "stance_controller", **kwargs):
        self.law = None
        self.estop = False
        super().__init__(name, **kwargs)

    # -- lifecycle -----------------------------------------------------------------------------
    def configure(self):
        cfg = self.cfg
        self.p = robot_params(cfg)
        self.model_name, self.model = cfg["model"], make_model(cfg["model"], self.p)
        self.state_joints, self.command_joints = joint_names(cfg)
        if cfg["hip_mode"] == "position" and self.model_name != "SLIP":
            raise ValueError(f"hip_mode 'position' sends no hip torque; {self.model_name} "
                             "needs it in stance (use position_and_effort)")
        if cfg["hip_mode"] == "effort":
            raise ValueError("hip_mode 'effort' is refused: an effort-only hip cannot be held "
                             "at the touchdown angle in flight (the controller has no flight "
                             "hold law; the hip would land vertical); give the hip a position "
                             "interface and use position_and_effort")
        self.theta_td = cfg["theta_td_default"]
        self.controls = {n: 0.0 for n in self.model.controls}
        self.law = None           # stance law of the latest stance (None: none yet)
        self.t0_ns = -1           # its touchdown stamp
        self.tlo_ns = -1          # its liftoff stamp (None while the stance lasts)
        self.plan_ns = -1         # stamp of the newest plan (the apex it answers)
        self.retract = cv.core(cfg["flight_retract"], "length", self.p)
        self.last_dr = 0.0        # dr_act of the newest command sent (held by the safe one)
        self.theta_now = None     # measured leg angle of the newest sample (held likewise)
        self.last_ns = -1         # newest sample stamp
        self.watchdog_tripped = False
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.last_rx = time.monotonic()
        self.sent = deque(maxlen=100)  # the last commands sent (dimensionless)
        self.samples = 0
        self.writer = cv.JointStateWriter(self.command_joints, topics.BODY_FRAME, (2, 0, 2))
        self.pub = self.publisher(topics.LEG_COMMAND)
        self._publish = self.raw_publish(self.pub)
        for name, cb in ((topics.LEG_STATE, self._on_leg_state), (topics.TOUCHDOWN, self._on_td),
                         (topics.LIFTOFF, self._on_liftoff)):
            self.subscription(name, lambda raw, n=name, c=cb: c(raw, n), raw=True)
        self.subscription(topics.PLAN, self._on_plan)
        self.estop_subscriptions(self._on_estop)
        period = min(cfg["watchdog_timeout"] / 4.0, 0.05)
        self.timer(period, self._watchdog, self.steady)

    def activate(self):
        self.last_rx, self.watchdog_tripped = time.monotonic(), False

    def deactivate(self):
        """The safe command once (stamped with the newest answered sample)."""
        if self.last_ns >= 0:
            self.send(self.safe_command(), self.last_ns)
        self.diag.report("safe_command", WARN, "deactivated: safe command sent (tau = 0, "
                         "dr_act held)", stamp_ns=self.last_ns)

    def health(self) -> dict:
        if not hasattr(self, "p"):
            return {}
        return {"phase": "stance" if self.in_stance else "flight", "estop": self.estop,
                "samples": self.samples, "last_stamp_ns": self.last_ns,
                "model": self.model_name}

    @property
    def in_stance(self) -> bool:
        """The newest stance has not ended."""
        return self.law is not None and self.tlo_ns is None

    def stance_at(self, ns: int) -> bool:
        """Sample stamp ``ns`` lies in the latest stance [touchdown, liftoff)."""
        return (self.law is not None and ns >= self.t0_ns
                and (self.tlo_ns is None or ns < self.tlo_ns))

    # -- commands ------------------------------------------------------------------------------
    def flight_command(self) -> Command:
        """Hip to theta_td, no torque; the leg retracted by ``flight_retract`` in the ascent
        (after the newest liftoff, before the plan of the next apex)."""
        ascending = self.law is not None and self.tlo_ns is not None \
            and self.tlo_ns > self.plan_ns
        return flight_leg_command(self.theta_td, self.retract, ascending)

    def safe_command(self) -> Command:
        """No torque; dr_act and the leg angle held where they are (the newest command's
        dr_act, the newest measured angle)."""
        theta = self.theta_td if self.theta_now is None else self.theta_now
        return Command(self.last_dr, 0.0, theta)

    def send(self, cmd: Command, ns: int):
        self._publish(self.writer.encode(ns, *cv.command_values(cmd, self.p)))
        self.last_dr = cmd.dr_act
        self.sent.append(cmd)

    def stance_command(self, ns: int, x) -> Command:
        """The stance law's (dr_act, tau) at the sample ``ns`` for leg state ``x``."""
        t = cv.core_time((ns - self.t0_ns) * 1e-9, self.p)
        dr, tau = self.law(t, (x.r, x.theta, x.rdot, x.thetadot))
        cmd = Command(float(dr), float(tau), x.theta)
        if not (math.isfinite(cmd.dr_act) and math.isfinite(cmd.tau)):
            raise ValueError(f"stance law gave a non-finite command {cmd}")
        return cmd

    # -- inputs ----------------------------------------------------------------------------------
    def _read(self, raw, topic: str):
        """(ns, leg state) of a sample newer than the last answered one; (ns, None) if the
        sample is bad (the safe command answers it); None if it is dropped (old stamp or
        not active)."""
        if not self.active:
            return None
        try:
            ns, x = cv.leg_state_from_raw(raw, self.p, self.state_joints)
            error = None
        except ValueError as e:
            ns, x, error = cv.stamp_of_raw(raw), None, e
        if ns < 0:
            self.diag.bad_input(topic, error, "message dropped, no answer (no valid stamp to "
                                "answer with)")
            return None
        if ns >= self.last_ns:
            self.last_ns = ns
            if x is not None:
                self.theta_now = x.theta
        self.last_rx, self.watchdog_tripped = time.monotonic(), False
        self.samples += 1
        if error is not None:
            self.diag.bad_input(topic, error, "safe command sent")
        return ns, x

    def _on_leg_state(self, raw, topic):
        got = self._read(raw, topic)
        if got is None:
            return
        ns, x = got
        cmd = None
        if x is not None and not self.estop:
            try:
                cmd = self.stance_command(ns, x) if self.stance_at(ns) else self.flight_command()
            except ValueError as e:
                self.diag.bad_input(topic, e, "safe command sent")
        self.send(cmd or self.safe_command(), ns)

    def _event_is_old(self, topic: str, ns: int, since: int, what: str) -> bool:
        """An event stamped before ``since`` (it belongs to an earlier stance): dropped."""
        if ns > since or (ns == since and topic == topics.LIFTOFF):
            return False
        self.diag.bad_input(topic, ValueError(f"stamp {ns} ns is not after the {what} at "
                                              f"{since} ns"), "event dropped, no answer")
        return True

    def _on_td(self, raw, topic):
        got = self._read(raw, topic)
        if got is None:
            return
        ns, td = got
        since, what = ((self.t0_ns, "current touchdown") if self.in_stance
                       else (self.tlo_ns, "last liftoff"))
        if self.law is not None and self._event_is_old(topic, ns, since, what):
            return
        if td is None:
            self.law = None
            self.send(self.safe_command(), ns)
            return
        try:
            law = self.model.stance_law(td, **self.controls)
            self.law, self.t0_ns, self.tlo_ns = law, ns, None
            cmd = self.stance_command(ns, td)
            if law.failure:
                self.diag.report("stance_law", WARN, f"the law predicts {law.failure.name} "
                                 "from this touchdown", failure=law.failure.name)
        except ValueError as e:
            self.diag.bad_input(topic, e, "no stance law; safe command sent")
            self.law = None
            self.send(self.safe_command(), ns)
            return
        self.send(self.safe_command() if self.estop else cmd, ns)

    def _on_liftoff(self, raw, topic):
        got = self._read(raw, topic)
        if got is None:
            return
        ns = got[0]
        if self.in_stance:
            if self._event_is_old(topic, ns, self.t0_ns, "current touchdown"):
                return
            self.tlo_ns = ns
        # in flight a liftoff (repeated or stray) is answered and changes nothing
        self.send(self.safe_command() if self.estop else self.flight_command(), ns)

    def _on_plan(self, msg):
        """A plan answers an apex: if that apex is newer than the touchdown of the current
        stance (a stance that ended without liftoff, e.g. a fall and reset), the hopper is in
        flight.  A late plan for the apex before this stance only updates the next stride."""
        if not self.active:
            return
        try:
            ns = cv.from_stamp(msg.header.stamp)
        except ValueError as e:
            self.diag.bad_input(topics.PLAN, e, "plan ignored, no answer")
            return
        try:
            self.theta_td, self.controls = cv.plan_from_msg(msg, self.model_name, self.p)
        except ValueError as e:
            self.diag.bad_input(topics.PLAN, e, "previous plan kept")
        self.plan_ns = max(self.plan_ns, ns)
        if self.in_stance and ns > self.t0_ns:
            self.tlo_ns = ns  # the stance ended without a liftoff (fall, reset)
        if not self.in_stance and ns >= self.last_ns:
            self.last_ns = ns
            self.send(self.safe_command() if self.estop else self.flight_command(), ns)

    def _on_estop(self, msg):
        if bool(msg.data) == self.estop:
            return
        self.estop = bool(msg.data)
        if self.estop:
            self.diag.report("estop", ERROR, "e-stop pressed: every answer is the safe command "
                             "(tau = 0, dr_act held, leg angle held) until released")
            if self.active and self.last_ns >= 0:
                self.send(self.safe_command(), self.last_ns)
        else:
            self.diag.report("estop", OK, "e-stop released: control resumed")

    def _watchdog(self):
        if not self.active:
            return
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
