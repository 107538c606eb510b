"""``command_guard``: the only publisher of the ros2_control forward command streams.

A stock ``forward_command_controller/ForwardCommandController`` holds the last value it
received forever (no stamp, no timeout), so a controller that dies, hangs or loses the
network would leave its last hip torque applied.  The guard sits between the stance
controller and the streams:

* input: the controller's stamped ``hopper/leg_command`` (JointState: position [dr_act m,
  theta_ref rad], effort [0, tau N m], stamp = the state it answers), plus
  ``hopper/joint_states`` (the hip angle and the newest stamp) and ``hopper/estop``;
* output: ``leg_actuator_controller/commands`` [dr_act], and per ``hip_mode``
  ``hip_position_controller/commands`` [theta_ref] and ``hip_effort_controller/commands``
  [tau] (Float64MultiArray, SI), each command forwarded as it arrives;
* take-over: when the newest command is older than ``command_timeout`` on the steady clock
  (controller killed, hung or cut off; robot time only: under ``use_sim_time`` sim time can
  stand still, a lockstep plant waits for its answers, and a busy machine would read as a
  dead controller, so there only the stamp rule below applies, in the time base), or the
  newest leg state's stamp is more than ``command_timeout`` past the newest command's stamp
  (commands lost while the driver runs), or the e-stop is pressed, it publishes the **safe
  command** (dr_act held at its last value, hip position held at the angle measured at the
  take-over, hip torque 0), again every check period, and reports ``command_timeout`` (or
  ``estop``) ERROR; fresh commands (stamped within ``command_timeout`` of the newest leg
  state) resume forwarding (OK).

The take-over happens at most ``command_timeout`` after the last command arrived: the
check runs every ``command_timeout / 10`` and fires one period early.  With no subscriber
on the streams (a lockstep simulation on ``hopper/leg_command``) nothing is guarded.
The guard holds no model and no maths; its own failure mode (it dies: the streams hold
its last value) is the driver's to catch: docs/ros.md, "command_guard".
"""
from __future__ import annotations

import time

from rclpy.clock import Clock, ClockType

from . import conversions as cv
from . import topics
from .diagnostics import ERROR, OK
from .entry import run
from .float64_array import StreamWriter
from .managed import ManagedNode
from .params import joint_names
from .specs import COMMAND_GUARD as SPECS


class CommandGuard(ManagedNode):
    """The guard node; ``held`` is the last (dr_act m, theta rad, tau N m) on the streams."""

    SPECS = SPECS

    def __init__(self, name: str = "command_guard", **kwargs):
        super().__init__(name, **kwargs)

    def configure(self):
        cfg = self.cfg
        self.state_joints, self.command_joints = joint_names(cfg)
        self.timeout = cfg["command_timeout"]
        self.timeout_ns = int(round(self.timeout * 1e9))
        self.wall = not self.get_parameter("use_sim_time").value  # steady rule: robot time only
        self.period = self.timeout / 10.0
        self.held = None          # last values on the streams (None: nothing sent yet)
        self.cmd_ns = -1          # stamp of the newest forwarded command
        self.state_ns = -1        # stamp of the newest leg state
        self.hip_theta = None     # measured hip angle of the newest leg state [rad]
        self.last_rx = None       # steady time of the newest forwarded command
        self.guarding = None      # reason of the take-over (None: forwarding)
        self.safe = None          # the safe command of the current take-over
        self.estop = False
        self.forwarded = self.takeovers = 0
        self.writer = StreamWriter()
        self.streams = {t: self.publisher(t) for t in (
            topics.LEG_ACTUATOR_COMMANDS, *topics.HIP_MODES[cfg["hip_mode"]])}
        self.subscription(topics.LEG_COMMAND, self._on_command, raw=True)
        self.subscription(topics.LEG_STATE, self._on_state, raw=True)
        self.estop_subscriptions(self._on_estop)
        self.timer(self.period, self._check, Clock(clock_type=ClockType.STEADY_TIME))

    def deactivate(self):
        if self.held is not None:
            self.take_over("deactivated")

    def health(self) -> dict:
        if not hasattr(self, "held"):
            return {}
        return {"guarding": self.guarding or "", "forwarded": self.forwarded,
                "takeovers": self.takeovers, "last_command_ns": getattr(self, "cmd_ns", -1)}

    # -- outputs -------------------------------------------------------------------------------
    def publish(self, dr_act: float, theta: float, tau: float):
        values = {topics.LEG_ACTUATOR_COMMANDS: dr_act, topics.HIP_POSITION_COMMANDS: theta,
                  topics.HIP_EFFORT_COMMANDS: tau}
        for topic, pub in self.streams.items():
            pub.publish(self.writer.encode(values[topic]))  # stream_msg's bytes
        self.held = (dr_act, theta, tau)

    def safe_values(self) -> tuple[float, float, float]:
        """dr_act held, hip at the measured angle (else the last commanded one), no torque."""
        dr, theta, _ = self.held if self.held is not None else (0.0, 0.0, 0.0)
        return dr, theta if self.hip_theta is None else self.hip_theta, 0.0

    def take_over(self, reason: str):
        """Publish the safe command (fixed at the take-over); report once per take-over."""
        if self.guarding is None:
            self.safe = self.safe_values()
        self.publish(*self.safe)
        if self.guarding is None:
            self.guarding = reason
            self.takeovers += 1
            check = "estop" if reason == "estop" else "command_timeout"
            self.diag.report(check, ERROR, f"{reason}: safe command on the streams (dr_act "
                             f"held at {self.held[0]:.6g} m, hip held at {self.held[1]:.6g} "
                             "rad, tau = 0)", last_command_ns=self.cmd_ns,
                             state_ns=self.state_ns)

    # -- inputs --------------------------------------------------------------------------------
    def _on_command(self, raw):
        if not self.active:
            return
        try:
            ns, (dr, theta), tau = cv.stream_command_from_raw(raw, self.command_joints)
        except ValueError as e:
            self.diag.bad_input(topics.LEG_COMMAND, e, "not forwarded; safe command")
            if self.held is not None:
                self.take_over("bad command")
            return
        if self.estop:
            return
        if self.state_ns - ns > self.timeout_ns:
            return  # too old to act on: the leg state it answers is past command_timeout
        # forwarded in arrival order, the controller's decision order, even when stamped
        # before the previous command: the answer to a late touchdown (a debounced contact)
        # is the first stance command, and a counting lockstep driver waits for it
        self.cmd_ns, self.last_rx = max(self.cmd_ns, ns), time.monotonic()
        self.publish(dr, theta, tau)
        self.forwarded += 1
        if self.guarding is not None:
            self.diag.report("command_timeout", OK, f"commands are back ({self.guarding} "
                             "over): forwarding", stamp_ns=ns)
            self.guarding = None

    def _on_state(self, raw):
        if not self.active:
            return
        try:
            ns, theta = cv.hip_angle_from_raw(raw, self.state_joints)
        except ValueError:
            return  # the controller reports bad leg states; the guard only holds the angle
        if ns >= self.state_ns:
            self.state_ns, self.hip_theta = ns, theta

    def _on_estop(self, msg):
        if bool(msg.data) == self.estop:
            return
        self.estop = bool(msg.data)
        if self.estop and self.active and self.held is not None:
            self.take_over("estop")
        elif not self.estop:
            self.diag.report("estop", OK, "e-stop released: forwarding the next command")
            self.last_rx = time.monotonic()  # a full timeout for the controller to answer

    def _check(self):
        if not self.active or self.held is None:
            return
        if self.guarding is not None:
            self.publish(*self.safe)  # a stream subscriber that joins late gets it too
            return
        if self.estop:
            self.take_over("estop")
            return
        if not any(p.get_subscription_count() for p in self.streams.values()):
            return  # no driver on the streams (e.g. a lockstep simulation): nothing to guard
        age = time.monotonic() - self.last_rx
        if self.wall and age + self.period > self.timeout:
            self.take_over(f"no command for {age:.3f} s")
        elif self.state_ns - self.cmd_ns > self.timeout_ns:
            self.take_over(f"leg state {(self.state_ns - self.cmd_ns) * 1e-9:.3f} s past the "
                           "newest command's stamp")


def main(args=None) -> int:
    return run(CommandGuard, args)


if __name__ == "__main__":
    raise SystemExit(main())
