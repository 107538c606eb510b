"""``mujoco_driver``: a MuJoCo hopper behind the stock ros2_control contract (a managed node).

The robot is ``urdf/hopper.urdf`` in MuJoCo (:mod:`mdslip_ros.mujoco_model`, stepped by
:class:`mdslip_ros.mujoco_plant.MujocoHopper`).  It is driven only as a ros2_control system
with stock ``forward_command_controller/ForwardCommandController`` s is: the three command
streams ``leg_actuator_controller/commands`` [dr_act m], ``hip_position_controller/commands``
[theta_ref rad] and ``hip_effort_controller/commands`` [tau N m] (Float64MultiArray, no
stamps; the ones of ``hip_mode``).  Each stream's last valid value is held, as the stock
controllers hold it (no timeout); a NaN/inf, wrong-length, mis-laid-out or absurd
(|dr_act| >= r0, |theta| > pi) command is dropped and reported on /diagnostics
(``bad_input``, the first one of each stream and then at most once a second, with the count).

It publishes what a real driver publishes (README topic contract): ``hopper/joint_states``
every control tick (``leg``, ``hip``, ``leg_actuator`` by name, from MuJoCo's sensors),
``hopper/touchdown`` / ``hopper/liftoff`` from the debounced toe contact (late by
``debounce``; stamped at the contact's true instant or at its detection, ``event_stamp``;
the polar state from the body's motion about the toe point), ``hopper/apex``,
``hopper/odom``, ``hopper/contact`` and ``/clock`` (sim time) at ``state_rate``, and its
heartbeat on /diagnostics.  Falls are reported (``fall``) and reset to the initial apex.

Lockstep (``real_time_factor = 0``, default): after every sample (tick or event) MuJoCo waits
until one new message has arrived on every command stream it consumes (the controller's
answer: streams carry no stamp, so the answer is counted, one message per stream per
sample), after an apex also for the plan stamped with the apex; then it advances to the next
tick or event.  Runs are deterministic and bit-identical.  A sample with no answer within
``lockstep_timeout`` wall seconds is advanced with the held commands (reported).  Real time
(``real_time_factor > 0``): a steady timer advances one tick per
``1/(control_rate * real_time_factor)`` s with the held commands.
"""
from __future__ import annotations

import math
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.task import Future
from std_srvs.srv import Trigger

from mdslip_core.state import Apex

from . import conversions as cv
from . import topics
from .diagnostics import ERROR, OK, WARN
from .entry import run, run_nodes
from .float64_array import stream_value_from_raw
from .managed import ManagedNode
from .params import robot_params
from .plant_run import PlantRun
from .specs import MUJOCO_DRIVER as SPECS

# the events of mdslip_ros.mujoco_plant (imported at configure: the SPECS need no mujoco)
TOUCHDOWN, LIFTOFF, APEX, FALL, STANCE = "touchdown", "liftoff", "apex", "fall", "stance"

JOINTS = ("leg", "hip", "leg_actuator")  #: joint names of the URDF (the contract's names)
RESET_SERVICE = "mujoco_driver/reset"



class MujocoDriver(PlantRun, ManagedNode):
    """The driver node; ``apexes`` (dimensionless Apex list) and ``falls`` record the run;
    ``frame_hook(hopper, ns)``, if set, is called after every control tick (video)."""

    SPECS = SPECS

    def __init__(self, name: str = "mujoco_driver", **kwargs):
        self.hopper = None
        self.apexes: list[Apex] = []
        self.falls, self.done, self.estop = 0, False, False
        self.finished = Future()
        self.frame_hook = None
        super().__init__(name, **kwargs)

    # -- lifecycle -----------------------------------------------------------------------------
    def configure(self):
        from .mujoco_model import HopperSpec
        from .mujoco_plant import MujocoHopper
        cfg = self.cfg
        self.p = robot_params(cfg)
        self.spec = HopperSpec(
            mass=self.p.mass, rest_length=self.p.rest_length, stiffness=self.p.stiffness,
            damping=self.p.damping, gravity=self.p.gravity,
            **{k: cfg[k] for k in ("leg_mass_fraction", "friction", "tau_max", "servo_bandwidth",
                                   "reflected_mass", "timestep", "contact_timeconst",
                                   "contact_dampratio")})
        self.hopper = MujocoHopper(
            self.spec, 1.0 / cfg["control_rate"], debounce=cfg["debounce"],
            contact_threshold=cfg["contact_threshold"], hip_bandwidth=cfg["hip_bandwidth"],
            hip_mode=cfg["hip_mode"], event_stamp=cfg["event_stamp"])
        self.streams = (topics.LEG_ACTUATOR_COMMANDS, *topics.HIP_MODES[cfg["hip_mode"]])
        self.held = {t: 0.0 for t in topics.CONTROLLER_COMMANDS}
        self.dropped = {t: 0 for t in self.streams}
        self.reported = {t: -math.inf for t in self.streams}
        self.apexes, self.falls, self.done, self.apex_ns = [], 0, False, -1
        self.started, self.terrain_ok = False, False
        self.awaiting, self.need, self.need_plan = None, set(), None
        self.created, self.ready_since = time.monotonic(), None
        self.state_every = max(1, int(round(cfg["control_rate"] / cfg["state_rate"])))
        self.ticks = 0
        self.writer = cv.JointStateWriter(JOINTS, topics.BODY_FRAME, (3, 3, 3))
        self.odom_writer, self.clock_writer = cv.odom_template(), cv.clock_template()
        self.pubs = {n: self.publisher(n) for n in (
            topics.ODOM, topics.LEG_STATE, topics.CONTACT, topics.TOUCHDOWN, topics.LIFTOFF,
            topics.APEX, topics.CLOCK)}
        self.raw = {n: self.raw_publish(self.pubs[n]) for n in (
            topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF)}
        self.subs = {t: self.subscription(t, lambda m, t=t: self._on_stream(t, m), raw=True)
                     for t in self.streams}
        self.subs[topics.PLAN] = self.subscription(topics.PLAN, self._on_plan)
        self.subscription(topics.TERRAIN_PROFILE, self._on_terrain)
        self.subscription(topics.ESTOP, self._on_estop)
        self.service(Trigger, RESET_SERVICE, self._reset_srv)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer(0.01, self._watch, steady)
        if cfg["real_time_factor"] > 0.0:
            period = 1.0 / (cfg["control_rate"] * cfg["real_time_factor"])
            self.timer(period, self._real_time_tick, steady)

    def deactivate(self):
        if self.hopper is not None:
            self.hopper.tau = 0.0
            self.diag.report("safe_command", WARN, "deactivated: no hip torque, dr_act held; "
                             "the plant does not advance", stamp_ns=self.hopper.t_ns)

    def health(self) -> dict:
        if self.hopper is None:
            return {}
        return {"sim_time_s": self.hopper.t_ns * 1e-9, "phase": self.hopper.phase,
                "strides": max(len(self.apexes) - 1, 0), "falls": self.falls,
                "estop": self.estop, "mode": "lockstep" if self.lockstep else "real_time",
                **{f"dropped {t}": n for t, n in self.dropped.items()}}

    def diagnostics_stamp(self):
        return cv.to_stamp(self.hopper.t_ns if self.hopper is not None else 0)

    @property
    def lockstep(self) -> bool:
        return self.cfg["real_time_factor"] == 0.0

    def sim_time_s(self) -> float:
        return self.hopper.t_ns * 1e-9

    # -- inputs ---------------------------------------------------------------------------------
    def _on_stream(self, topic: str, raw: bytes):
        """Hold the stream's value (a bad one is dropped); it answers the awaited sample.
        Inactive, the driver holds the safe command and takes no command (as a deactivated
        ros2_control hardware interface)."""
        if not self.active:
            return
        try:
            value = stream_value_from_raw(raw, topic)
            limit = (self.p.rest_length if topic == topics.LEG_ACTUATOR_COMMANDS else
                     math.pi if topic == topics.HIP_POSITION_COMMANDS else math.inf)
            if not abs(value) < limit or (limit == math.pi and abs(value) == math.pi):
                raise ValueError(f"{topic}: value {value!r} outside (-{limit:g}, {limit:g})")
        except ValueError as e:
            self._drop(topic, e)
        else:
            if not self.estop:
                self.held[topic] = value
                self._apply()
        if self.awaiting is not None:
            self.need.discard(topic)
            self._maybe_advance()

    def _drop(self, topic: str, error: Exception):
        self.dropped[topic] += 1
        now = time.monotonic()
        if now - self.reported[topic] >= 1.0:
            self.reported[topic] = now
            self.diag.report("bad_input", WARN, f"rejected message on {topic}: {error}; "
                             "dropped, last value held", topic=topic, reason=str(error),
                             action="dropped, last value held", dropped=self.dropped[topic])

    def _apply(self):
        h = self.hopper
        h.dr_ref = self.held[topics.LEG_ACTUATOR_COMMANDS]
        h.theta_ref = self.held[topics.HIP_POSITION_COMMANDS]
        h.tau = 0.0 if self.estop else self.held[topics.HIP_EFFORT_COMMANDS]

    def _on_plan(self, msg):
        ns = self._plan_stamp(msg)
        if ns is None:
            return
        if self.awaiting is not None and ns == self.need_plan:
            self.need_plan = None
            self._maybe_advance()

    def _on_terrain(self, msg):
        try:
            y, z = cv.profile_from_msg(msg, self.p)
            L = self.p.rest_length
            self.hopper.set_terrain((np.asarray(y) * L, np.asarray(z) * L))
        except ValueError as e:
            self.diag.bad_input(topics.TERRAIN_PROFILE, e, "terrain unchanged")
            return
        self.diag.report("terrain", OK, f"terrain profile received ({len(msg.poses)} samples): "
                         "MuJoCo height field rebuilt")
        self.terrain_ok = True

    def _on_estop(self, msg):
        if bool(msg.data) == self.estop:
            return
        self.estop = bool(msg.data)
        self._apply()
        state = "pressed: no hip torque, dr_act and angle held" if self.estop else "released"
        self.diag.report("estop", ERROR if self.estop else OK, f"e-stop {state}")

    def _reset_srv(self, request, response):
        self.reset()
        response.success, response.message = True, "reset to the initial apex"
        return response

    # -- lockstep -------------------------------------------------------------------------------
    def _peers_ready(self) -> bool:
        if not self.lockstep:
            return True
        listened = (topics.APEX, topics.LEG_STATE, topics.TOUCHDOWN, topics.LIFTOFF)
        plan = self.resolve_topic_name(topics.PLAN)  # heard by the controller too (the apex's
        return (all(self.pubs[t].get_subscription_count() > 0 for t in listened)  # answer)
                and all(self.subs[t].get_publisher_count() > 0 for t in (*self.streams,
                                                                           topics.PLAN))
                and self.count_subscribers(plan) >= 2)

    def _watch(self):
        if not self.active:
            return
        now = time.monotonic()
        if not self.started:  # peers matched and settled; the terrain, or its timeout
            ready = self._peers_ready()
            self.ready_since = (self.ready_since or now) if ready else None
            settled = ready and now - self.ready_since >= self.cfg["start_settle"]
            if settled and (self.terrain_ok or now - self.created >= self.cfg["terrain_timeout"]):
                if not self.terrain_ok:
                    self.diag.report("terrain", WARN, "no terrain profile; flat ground at z = 0")
                self.started = True
                self.reset()
            return
        if self.awaiting is not None and now - self.wait_since > self.cfg["lockstep_timeout"]:
            missing = sorted(self.need) + (["plan"] if self.need_plan is not None else [])
            self.diag.report("lockstep_timeout", WARN, f"no {', '.join(missing)} for the sample "
                             f"at {self.awaiting} ns; advancing with the held commands",
                             stamp_ns=self.awaiting)
            self.need, self.need_plan = set(), None
            self._maybe_advance()

    def _await(self, ns: int, plan: bool = False):
        if self.lockstep:
            self.awaiting, self.need = ns, set(self.streams)
            self.need_plan = ns if plan else None
            self.wait_since = time.monotonic()

    def _maybe_advance(self):
        if not self.need and self.need_plan is None and self.active:
            self.awaiting = None
            self.step()

    def _real_time_tick(self):
        if self.started and self.active and not self.done:
            self.step()

    def reset(self):
        """Back to the initial apex (time keeps running); publishes the apex."""
        h = self.hopper
        if self.apexes and h.t_ns <= self.apex_ns:
            h.n += h.per_tick - h.n % h.per_tick  # stamped after the apex that failed
        h.reset(self.cfg["initial_apex_z"], self.cfg["initial_apex_xdot"],
                self.held[topics.HIP_POSITION_COMMANDS])
        self._apply()
        self._publish_apex()

    def step(self):
        """Advance to the next tick or event and publish it (lockstep: wait for its answer)."""
        while not self.done:
            event = self.hopper.advance()
            if event is None:
                self._publish_tick()
            elif event in (TOUCHDOWN, LIFTOFF):
                self._publish_event(event)
            elif event == APEX:
                self._publish_apex()
            elif event == FALL:
                self._on_fall()
            if self.lockstep or event is None:
                return

    def _on_fall(self):
        self.falls += 1
        name = self.hopper.failure
        self.diag.report("fall", ERROR, f"fall: {name} at t = {self.hopper.t_ns * 1e-9:.4f} s",
                         failure=name, stamp_ns=self.hopper.t_ns)
        self._after_fall()

    # -- outputs --------------------------------------------------------------------------------
    def _joint_bytes(self, ns: int, leg_hip=None) -> bytes:
        r, th, rd, thd, F, tau, dr, drd, f_act = self.hopper.joints()
        if leg_hip is not None:
            r, th, rd, thd, F, tau = leg_hip
        return self.writer.encode(ns, (r, th, dr), (rd, thd, drd), (F, tau, f_act))

    def _publish_state(self, ns: int):
        x, z, xd, zd = self.hopper.body()
        self.pubs[topics.CLOCK].publish(self.clock_writer.encode(ns))
        self.pubs[topics.ODOM].publish(self.odom_writer.encode(ns, x=x, z=z, xdot=xd, zdot=zd))
        self.pubs[topics.CONTACT].publish(cv.BOOL_BYTES[self.hopper.phase == STANCE])

    def _publish_tick(self):
        ns = self.hopper.t_ns
        if self.ticks % self.state_every == 0:
            self._publish_state(ns)
        self.ticks += 1
        if self.frame_hook is not None:
            self.frame_hook(self.hopper, ns)
        self._await(ns)
        self.raw[topics.LEG_STATE](self._joint_bytes(ns))

    def _publish_event(self, event: str):
        ns, state = self.hopper.event
        topic = topics.TOUCHDOWN if event == TOUCHDOWN else topics.LIFTOFF
        self.pubs[topics.CONTACT].publish(cv.BOOL_BYTES[event == TOUCHDOWN])
        self._await(ns)
        self.raw[topic](self._joint_bytes(ns, state))

    def _publish_apex(self):
        x, z, xd = self.hopper.apex
        apex = Apex(cv.core(z, "length", self.p), cv.core(xd, "velocity", self.p),
                    cv.core(x, "length", self.p))
        self.apexes.append(apex)
        n = self.cfg["max_strides"]
        if n and len(self.apexes) > n:
            self._finish(f"{n} strides done")
            return
        ns = self.apex_ns = self.hopper.t_ns
        self._await(ns, plan=True)
        self.pubs[topics.APEX].publish(cv.apex_msg(apex, ns, self.p))


def main(args=None) -> int:
    return run(MujocoDriver, args)


def robot_main(args=None) -> int:
    """``mujoco_robot``: the driver and its ``command_guard`` in one process, as a
    ros2_control hardware interface and its controllers share the controller manager's
    (a sample then crosses two processes, not three; the guard dies only with the robot)."""
    from .command_guard_node import CommandGuard
    return run_nodes([MujocoDriver, CommandGuard], args)


if __name__ == "__main__":
    raise SystemExit(main())
