"""The simulator's inputs and outputs: commands and streams, e-stop, terrain in; leg states,
events, odometry, /clock, markers and saturation reports out (a part of
:class:`mdslip_ros.simulator_node.Simulator`, split off to keep modules short; the stepping
and the lockstep stay there)."""
from __future__ import annotations

import math

from mdslip_core.plant import Phase
from mdslip_core.state import Command, PolarState

from . import conversions as cv
from . import topics
from .diagnostics import ERROR, OK, WARN


class SimulatorIO:
    """Mixin of :class:`Simulator`: the subscription callbacks and the publishing helpers."""

    def _check_clock(self):
        """One /clock per time base: a second publisher on ours (two namespaced hoppers
        without ``-r /clock:=/<ns>/clock``) makes sim time jump back and forth: ``clock``
        ERROR naming the topic and the count, OK once it is gone."""
        name = self.pubs[topics.CLOCK].topic_name
        others = self.count_publishers(name) - 1
        if (others > 0) != self.clock_shared:
            self.clock_shared = others > 0
            if others > 0:
                self.diag.report("clock", ERROR, f"{others} other publisher(s) on {name}: sim "
                                 "time is not one time base; give each hopper its own clock "
                                 f"(-r /clock:=/<ns>/clock)", topic=name, publishers=others + 1)
            else:
                self.diag.report("clock", OK, f"this simulator is the only publisher on {name}")

    # -- inputs -----------------------------------------------------------------------------
    def _on_terrain(self, msg):
        try:
            self.plant.terrain = cv.terrain_from_profile(msg, self.p)
        except ValueError as e:
            self.diag.bad_input(topics.TERRAIN_PROFILE, e, "terrain unchanged")
            return
        self.diag.report("terrain", OK, f"terrain profile received ({len(msg.poses)} samples)")
        self.terrain_ok = True

    def _on_estop(self, msg):
        if bool(msg.data) == self.estop:
            return
        self.estop = bool(msg.data)
        if self.estop:
            self.diag.report("estop", ERROR, "e-stop pressed: the safe command acts until "
                             "released", stamp_ns=self.now_ns())
        else:
            self.diag.report("estop", OK, "e-stop released", stamp_ns=self.now_ns())

    def _on_command(self, raw):
        try:
            ns, cmd = cv.command_from_raw(raw, self.p, self.command_joints)
        except ValueError as e:
            ns, cmd = cv.stamp_of_raw(raw), self.safe_command()
            self.diag.bad_input(topics.LEG_COMMAND, e, "safe command applied (tau = 0, "
                                "dr_act and the leg angle held)")
        if not self.active:
            return
        if not self.lockstep:
            if self.cfg["command_source"] == "leg_command" and ns >= self.cmd_ns:
                self.cmd, self.cmd_ns = cmd, ns
            return
        if self.awaiting is None or ns != self.awaiting[0]:
            self.diag.report("stale_command", WARN, f"command stamped {ns} ns does not answer "
                             f"the current sample; ignored", log=False, stamp_ns=ns)
            return
        self.cmd, self.cmd_ns = cmd, ns
        self.answer["command"] = True
        self._maybe_advance()

    def _on_stream(self, topic, msg):
        """ros2_control mode: the latest value of each forward command stream."""
        if not self.active:
            return
        s, st = self.p.scales, dict(self.streams)
        try:
            st[topic] = cv.stream_value_from_msg(msg, topic)
            cmd = cv.check_command(Command(
                st.get(topics.LEG_ACTUATOR_COMMANDS, 0.0) / s["length"],
                st.get(topics.HIP_EFFORT_COMMANDS, 0.0) / s["torque"],
                st.get(topics.HIP_POSITION_COMMANDS, self.cmd.theta)))
        except ValueError as e:
            self.streams.clear()
            self.cmd = self.safe_command()
            self.diag.bad_input(topic, e, "safe command applied")
            return
        self.streams, self.cmd = st, cmd
        self.cmd_ns = self.now_ns()

    # -- outputs -------------------------------------------------------------------------------
    def _noisy(self, x: PolarState) -> PolarState:
        sp, sv = self.cfg["noise_position_std"], self.cfg["noise_velocity_std"]
        if sp == 0.0 and sv == 0.0:
            return x
        e = self.rng.standard_normal(4)
        return PolarState(x.r + cv.core(sp * e[0], "length", self.p), x.theta + sp * e[1],
                          x.rdot + cv.core(sv * e[2], "velocity", self.p),
                          x.thetadot + cv.core(sv * e[3], "angular_velocity", self.p))

    def _leg_bytes(self, x: PolarState, ns: int) -> bytes:
        values = cv.leg_state_values(self._noisy(x), self.plant.leg_force(), self.plant.cmd.tau,
                                     self.p)
        return self.leg_writer.encode(ns, *values)

    def _publish_sample(self, publish, data: bytes):
        if self.lockstep:
            self.last_sample = (publish, data)
        publish(data)

    def _publish_tick(self):
        ns = self.now_ns()
        if self.plant.t - self.t_state >= self.state_period:
            self.t_state = self.plant.t
            self._publish_state(ns)
        if self.marker_period is not None and self.plant.t - self.t_marker >= self.marker_period:
            self._publish_markers(ns)
        if self.lockstep:
            self._await()
        self._publish_sample(self.leg_pub, self._leg_bytes(self.plant.leg_state(), ns))

    def _publish_state(self, ns: int):
        y, z, yd, zd = self.plant.body_state()
        s = self.p.scales
        L, V = s["length"], s["velocity"]
        self.pubs[topics.CLOCK].publish(self.clock_writer.encode(ns))
        self.pubs[topics.ODOM].publish(self.odom_writer.encode(ns, x=y * L, z=z * L,
                                                               xdot=yd * V, zdot=zd * V))
        self.pubs[topics.CONTACT].publish(cv.BOOL_BYTES[self.plant.phase == Phase.STANCE])

    def _publish_event(self, topic: str, contact: bool):
        ns = self.now_ns()
        self.pubs[topics.CONTACT].publish(cv.BOOL_BYTES[contact])
        if self.lockstep:
            self._await()
        self._publish_sample(self.pubs[topic].publish, self._leg_bytes(self.plant.event_state,
                                                                         ns))

    def _publish_apex(self):
        apex = self.plant.apex
        self.apexes.append(apex)
        ns = self.now_ns()
        n = self.cfg["max_strides"]
        if n and len(self.apexes) > n:
            self._finish(f"{n} strides done")
            return
        if self.lockstep:
            self._await(need_plan=True)
        self.last_sample = None  # the apex is answered by the planner, not re-asked
        self.apex_ns = ns
        self.pubs[topics.APEX].publish(cv.apex_msg(apex, ns, self.p))

    def _publish_markers(self, ns: int):
        self.t_marker = self.plant.t
        y, z, _, _ = self.plant.body_state()
        x = self.plant.leg_state()
        L = self.p.scales["length"]
        toe_y, toe_z = y + x.r * math.sin(x.theta), z - x.r * math.cos(x.theta)
        self.pubs[topics.HOPPER_MARKERS].publish(self.marker_writer.encode(
            ns, x=y * L, z=z * L, hx=y * L, hz=z * L, tx=toe_y * L, tz=toe_z * L))

    def _count_saturation(self):
        for i, flag in enumerate(self.plant.saturated):
            self.sat_count[i] += int(flag)

    def _report_saturation(self):
        if any(self.sat_count):
            self.diag.report("saturation", WARN, f"actuator saturation in the last stance: "
                             f"dr_act {self.sat_count[0]} samples, tau {self.sat_count[1]} samples",
                             dr_act_samples=self.sat_count[0], tau_samples=self.sat_count[1])
        self.sat_count = [0, 0]
