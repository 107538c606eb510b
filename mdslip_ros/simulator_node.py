"""``simulator``: the hybrid hopper plant (:class:`mdslip_core.plant.Plant`) on ROS topics.

Lockstep (``real_time_factor = 0``, default): the plant advances one control tick
only when the stance controller's command stamped with the current sample has
arrived; after an apex only when the planner's plan *and* the controller's
answer to it (both stamped with the apex) have arrived.  A sample that gets no
answer within ``lockstep_timeout`` wall seconds is advanced without it and reported
on /diagnostics.  Real time (``real_time_factor > 0``): a steady-clock timer advances
the ticks due by ``1/(control_rate*real_time_factor)`` s each with the latest command (up
to RT_MAX_TICKS per call; a longer lag is reported, not caught up in a burst).  Events
(touchdown, liftoff, apex) split a tick and are answered like a tick.

Safety: a command is valid for ``command_timeout`` s of sim time after the sample it
answers (its stamp); after that, under the e-stop and while inactive the *safe command*
acts (tau = 0, dr_act and the leg angle held where they are).  Inputs and outputs live in
:mod:`mdslip_ros.simulator_io`.

Time: the plant's time is the graph's time base (published on ``/clock``, stamping all
the simulator sends); pacing and timeouts use the steady clock only.  Real-robot effects
(default ideal): stroke and torque limits, seeded sensor noise, a control delay.
"""
from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.task import Future
from std_srvs.srv import Trigger

from mdslip_core.plant import Event, Limits, Phase, Plant, warm_up
from mdslip_core.state import Apex, Command

from . import conversions as cv
from . import topics
from .diagnostics import ERROR, OK, WARN
from .entry import run
from .managed import ManagedNode
from .params import joint_names, robot_params
from .plant_run import PlantRun
from .simulator_io import SimulatorIO
from .specs import SIMULATOR as SPECS

#: ticks per real-time timer call at most: a timer call that comes late (a loaded machine)
#: catches up a few ticks, so the mean rate is control_rate; never a long burst
RT_MAX_TICKS = 4



class Simulator(SimulatorIO, PlantRun, ManagedNode):
    """The simulator node; ``apexes`` (dimensionless Apex list) and ``falls`` record the run."""

    SPECS = SPECS

    def __init__(self, name: str = "simulator", **kwargs):
        self.plant = None
        self.apexes: list[Apex] = []
        self.apex_ns = -1  # stamp of the last apex published
        self.falls = 0
        self.done = False
        self.finished = Future()  # completed when max_strides apexes are done
        self.estop = False
        super().__init__(name, **kwargs)

    # -- lifecycle -----------------------------------------------------------------------------
    def configure(self):
        cfg = self.cfg
        if cfg["command_source"] == "ros2_control" and cfg["real_time_factor"] == 0.0:
            raise ValueError("command_source 'ros2_control' needs real_time_factor > 0 (the "
                             "forward command streams carry no stamp to lock step on)")
        self.p = robot_params(cfg)
        self.state_joints, self.command_joints = joint_names(cfg)
        self.dt = cv.core(1.0 / cfg["control_rate"], "time", self.p)
        self.plant = Plant(self.p.k, self.p.c, limits=self._limits())
        warm_up()  # the compiled stance kernel loads here, not in the first stance
        self.rng = np.random.default_rng(cfg["noise_seed"])
        self.timeout_ns = int(round(cfg["command_timeout"] * 1e9))
        self.apexes, self.falls, self.done = [], 0, False
        self.started = False
        self.tick = 0
        self.awaiting = None   # (ns, need_plan) of the sample waiting for its answer
        self.answer = {}       # what arrived for the awaited sample: "command", "plan"
        self.cmd = Command()   # last command received (held until command_timeout)
        self.cmd_ns = 0        # stamp of the sample the last command answered
        self.timed_out = False
        self.pending = deque() # commands in flight for the control delay
        self.sat_count = [0, 0]
        self.t_marker = self.t_state = -math.inf
        self.created = time.monotonic()
        self.wait_since = time.monotonic()
        self.terrain_ok = False
        self.last_sample = None  # (publisher, bytes) of the newest lockstep sample
        self.streams = {}        # ros2_control mode: latest value per stream
        self.state_period = cv.core(1.0 / cfg["state_rate"], "time", self.p)
        self.marker_period = (cv.core(1.0 / cfg["marker_rate"], "time", self.p)
                              if cfg["marker_rate"] > 0.0 else None)
        self._now = (math.nan, 0)
        self.leg_writer = cv.JointStateWriter(self.state_joints, topics.BODY_FRAME)
        self.odom_writer = cv.odom_template()
        self.clock_writer = cv.clock_template()
        self.marker_writer = cv.hopper_marker_template(self.p)
        self._make_publishers()
        self._make_subscriptions()
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer(0.01, self._watch, self.steady)
        self.clock_shared = False
        self.timer(cfg["diagnostic_period"], self._check_clock, self.steady)
        if cfg["real_time_factor"] > 0.0:
            self.rt_origin, self.rt_reported = None, -math.inf
            period = 1.0 / (cfg["control_rate"] * cfg["real_time_factor"])
            self.timer(period, self._real_time_tick, self.steady)
        self.service(Trigger, topics.RESET_SERVICE, self._reset_srv)

    def activate(self):
        if self.started and self.awaiting is not None and self.last_sample is not None:
            self.wait_since = time.monotonic()  # ask again for the sample we stopped at
            publish, data = self.last_sample
            publish(data)

    def deactivate(self):
        if self.plant is not None:
            self.cmd = self.safe_command()
            self.diag.report("safe_command", WARN, "deactivated: the plant holds the safe "
                             "command and does not advance", stamp_ns=self.now_ns())

    def health(self) -> dict:
        if self.plant is None:
            return {}
        return {"sim_time_s": cv.si(self.plant.t, "time", self.p), "tick": self.tick,
                "phase": self.plant.phase.name.lower(), "strides": max(len(self.apexes) - 1, 0),
                "falls": self.falls, "estop": self.estop, "command_timed_out": self.timed_out,
                "mode": "lockstep" if self.lockstep else "real_time"}

    def diagnostics_stamp(self):
        return cv.to_stamp(self.now_ns() if self.plant is not None else 0)

    def now_ns(self) -> int:
        """The plant's time as a stamp [ns] (the lockstep key), computed once per time."""
        t = self.plant.t
        if t != self._now[0]:
            self._now = (t, cv.stamp_ns(t, self.p))
        return self._now[1]

    # -- set-up -----------------------------------------------------------------------------
    def _limits(self) -> Limits:
        s, t = self.cfg["dr_act_stroke"], self.cfg["tau_max"]
        s = cv.core(s, "length", self.p) if s > 0 else math.inf
        t = cv.core(t, "torque", self.p) if t > 0 else math.inf
        return Limits(-s, s, t)

    def _make_publishers(self):
        self.pubs = {n: self.publisher(n) for n in (
            topics.ODOM, topics.LEG_STATE, topics.CONTACT, topics.TOUCHDOWN, topics.LIFTOFF,
            topics.APEX, topics.CLOCK, topics.HOPPER_MARKERS)}
        self.leg_pub = self.raw_publish(self.pubs[topics.LEG_STATE])

    def _make_subscriptions(self):
        self.subs = {topics.LEG_COMMAND: self.subscription(topics.LEG_COMMAND, self._on_command,
                                                           raw=True),
                     topics.PLAN: self.subscription(topics.PLAN, self._on_plan),
                     topics.TERRAIN_PROFILE: self.subscription(topics.TERRAIN_PROFILE,
                                                               self._on_terrain)}
        self.estop_subscriptions(self._on_estop)
        if self.cfg["command_source"] == "ros2_control":
            for t in topics.CONTROLLER_COMMANDS:
                self.subs[t] = self.subscription(t, lambda m, t=t: self._on_stream(t, m))

    @property
    def lockstep(self) -> bool:
        return self.cfg["real_time_factor"] == 0.0

    def initial_apex(self) -> Apex:
        return Apex(cv.core(self.cfg["initial_apex_z"], "length", self.p),
                    cv.core(self.cfg["initial_apex_xdot"], "velocity", self.p))

    def _on_plan(self, msg):
        ns = self._plan_stamp(msg)
        if ns is None:
            return
        if self.active and self.awaiting is not None and ns == self.awaiting[0]:
            self.answer["plan"] = True
            self._maybe_advance()

    def safe_command(self) -> Command:
        """No torque, dr_act and the leg angle held where they are (the values acting now:
        never a jump back to the touchdown values)."""
        if self.plant.phase != Phase.STANCE:
            return Command(0.0, 0.0, self.cmd.theta)
        return Command(self.plant.cmd.dr_act, 0.0, self.cmd.theta)

    def _reset_srv(self, request, response):
        self.reset()
        response.success, response.message = True, "reset to the initial apex"
        return response

    # -- lockstep -----------------------------------------------------------------------------
    def _start(self):
        if not self.started:
            self.started = True
            self.cmd_ns = self.now_ns()
            self.reset()

    def _watch(self):
        """Start without terrain after terrain_timeout; advance a timed-out sample."""
        if not self.active:
            return
        now = time.monotonic()
        if not self.started:
            late = now - self.created >= self.cfg["terrain_timeout"]
            if self.terrain_ok and self._peers_ready() or late:
                if not self.terrain_ok:
                    self.diag.report("terrain", WARN, "no terrain profile; flat ground at z = 0")
                self._start()
            return
        if self.lockstep and self.awaiting and now - self.wait_since > self.cfg["lockstep_timeout"]:
            missing = [k for k in ("command", "plan") if k not in self.answer
                       and (k == "command" or self.awaiting[1])]
            self.diag.report("lockstep_timeout", WARN, f"no {' and no '.join(missing)} for the "
                             f"sample at {self.awaiting[0]} ns; advancing without it",
                             stamp_ns=self.awaiting[0])
            self.answer = {"command": True, "plan": True}
            self._maybe_advance()

    def _peers_ready(self) -> bool:
        """Every lockstep link is matched both ways (no first sample, event or answer is
        lost to discovery): the planner and the controller listen to our samples and
        events, and their plans and commands reach us."""
        listened = (topics.APEX, topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF)
        answered = (topics.LEG_COMMAND, topics.PLAN)
        if not self.lockstep:
            return True
        return (all(self.pubs[t].get_subscription_count() > 0 for t in listened)
                and all(self.subs[t].get_publisher_count() > 0 for t in answered))

    def _await(self, need_plan: bool = False):
        self.awaiting = (self.now_ns(), need_plan)
        self.answer = {}
        self.wait_since = time.monotonic()

    def _maybe_advance(self):
        if ("command" in self.answer and (not self.awaiting[1] or "plan" in self.answer)
                and self.active):
            self.awaiting = None
            self.step()

    def reset(self):
        """Back to the initial apex (time keeps running); publishes the apex event.  A fall
        found at an apex itself (the toe below the ground there) takes one control period,
        so the reset apex is stamped after the apex that failed (the planner answers only
        newer apexes)."""
        t = self.plant.t
        if self.apexes and cv.stamp_ns(t, self.p) <= self.apex_ns:
            self.tick += 1
            t = self.tick * self.dt
        self.plant.reset(self.initial_apex(), t)
        self.cmd = Command(0.0, 0.0, self.cmd.theta)
        self.pending.clear()
        self._publish_apex()

    def step(self):
        """Advance to the next tick or event, publish it and wait for its answer."""
        if not self.done:
            self._advance(self._applied())

    def _real_time_tick(self):
        """Real-time mode: advance ``RT_MAX_TICKS`` tick(s) with the latest command unless sim
        time is ahead of wall time x real_time_factor; a lag of more than 10 ticks is
        reported (once per wall second)."""
        if not self.started or not self.active:
            return
        now = time.monotonic()
        if self.rt_origin is None:
            self.rt_origin = (now, self.plant.t)
        goal = self.rt_origin[1] + cv.core_time((now - self.rt_origin[0]) * self.cfg[
            "real_time_factor"], self.p)
        for _ in range(RT_MAX_TICKS):
            if self.done or self.plant.t >= goal:
                break
            t_next = (self.tick + 1) * self.dt
            while not self.done and self.plant.t < t_next:
                self._advance(self._applied())
        if goal - self.plant.t > 10 * self.dt and now - self.rt_reported > 1.0:
            self.rt_reported = now
            lag = cv.si(goal - self.plant.t, "time", self.p)
            self.diag.report("real_time_lag", WARN, f"sim time lags the wall clock by "
                             f"{lag:.3f} s", lag=lag)

    def _applied(self) -> Command:
        """The command acting from now: the one received ``control_delay`` samples ago, or
        the safe command (e-stop, or no valid command for ``command_timeout``)."""
        cmd = self._delayed(self.cmd)
        now = self.now_ns()
        if now - self.cmd_ns > self.timeout_ns:
            if not self.timed_out:
                self.timed_out = True
                age = (now - self.cmd_ns) * 1e-9
                self.diag.report("command_timeout", ERROR, f"no valid command for {age:.4f} s "
                                 f"(command_timeout {self.cfg['command_timeout']} s); the safe "
                                 "command acts", stamp_ns=now, last_command_ns=self.cmd_ns)
            return self.safe_command()
        if self.timed_out:
            self.timed_out = False
            self.diag.report("command_timeout", OK, "valid commands again", stamp_ns=now)
        return self.safe_command() if self.estop else cmd

    def _delayed(self, cmd: Command) -> Command:
        """The command to apply now: the one received ``control_delay`` samples ago."""
        delay = self.cfg["control_delay"]
        if delay == 0:
            return cmd
        self.pending.append(cmd)
        while len(self.pending) > delay + 1:
            self.pending.popleft()
        return self.pending[0] if len(self.pending) > delay else Command(0.0, 0.0, cmd.theta)

    def _advance(self, applied: Command):
        event = self.plant.advance((self.tick + 1) * self.dt, applied)
        self._count_saturation()
        if not self._plant_finite():
            self._on_fall(f"NON_FINITE_STATE under the command {applied}")
            return
        if event == Event.NONE:
            self.tick += 1
            self._publish_tick()
        elif event == Event.TOUCHDOWN:
            self._publish_event(topics.TOUCHDOWN, contact=True)
        elif event == Event.LIFTOFF:
            self._publish_event(topics.LIFTOFF, contact=False)
            self._report_saturation()
        elif event == Event.APEX:
            self._publish_apex()
        else:
            self._on_fall()

    def _plant_finite(self) -> bool:
        """The plant's time, body and leg state are finite (an absurd but finite command,
        e.g. tau = 1e138 N m, can drive the ideal plant to overflow)."""
        p = self.plant
        return all(map(math.isfinite, (p.t, *p.body_state(), *p.leg_state().as_array())))

    def _on_fall(self, name: str | None = None):
        """A fall (the plant's failure code, or ``name``): reported, then a reset (or the end,
        without ``reset_on_fall``)."""
        self.falls += 1
        name = name or self.plant.failure.name
        if not math.isfinite(self.plant.t):  # keep the time base: the reset starts at the tick
            self.plant.t = self.tick * self.dt
        t = cv.si(self.plant.t, "time", self.p)
        self.diag.report("fall", ERROR, f"fall: {name} at t = {t:.4f} s", failure=name)
        self._after_fall()


def main(args=None) -> int:
    return run(Simulator, args)


if __name__ == "__main__":
    raise SystemExit(main())
