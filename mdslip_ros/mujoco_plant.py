"""The MuJoCo hopper stepped as a ros2_control system would run it (no ROS here; SI units).

:class:`MujocoHopper` holds the compiled model (:mod:`mdslip_ros.mujoco_model`), the held
commands of the three forward command streams (dr_act [m], theta_ref [rad], tau [N m]) and
the driver's own estimates:

* **contact**: the toe's MuJoCo ``touch`` sensor above ``contact_threshold`` N is the raw
  contact; it is *debounced*: a change counts once it has held for ``debounce`` s, so
  touchdown and liftoff are detected late by the debounce, as on hardware.  The event
  is stamped at the true instant (the first raw sample of the change, ``event_stamp =
  "contact"``, with the state the driver buffered there) or at the detection
  (``"detection"``, with the state then);
* **hip**: as a ros2_control system with position and effort interfaces on the hip, the
  hardware applies the effort command in stance (its own debounced contact) and a PD
  servo to the position command in flight (natural frequency ``hip_bandwidth``, critically
  damped, gains from the leg's inertia about the hip); ``hip_mode`` ``effort`` applies the
  effort always, ``position`` the servo always;
* **touchdown / liftoff state** (r, theta, rdot, thetadot): the body relative to the toe
  point, from the body's motion (odometry) and the toe's position, as a driver estimates
  it: the joint encoders read near-zero leg rates at impact (the toe's mass stops first);
* **apex**: the body's vertical speed crossing zero in flight, the apex estimated from the
  last state before it by ballistic flight (z + zdot^2 / 2g, x + xdot zdot / g);
* **falls** (the core's ``Failure`` names): body geom touching the ground
  (``BODY_HIT_GROUND``), body at or below the toe in stance (``LEG_HORIZONTAL``), stance
  longer than the core's stance horizon (``NO_LIFTOFF``), liftoff moving backwards or down
  (``FORWARD_REVERSAL``, ``NO_FLIGHT``), an apex moving backwards (``FORWARD_REVERSAL``),
  the toe still on the ground at the apex (``APEX_BELOW_TOUCHDOWN``), a state that is not
  finite (``NON_FINITE_STATE``).  Touchdown is armed by the apex: toe contact in the ascent
  (a scuff as the leg swings forward, the chatter of the unloading toe) starts no stance.

Time is an integer count of physics steps (``timestep``), so stamps are exact integers of
nanoseconds and runs are bit-identical.
"""
from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np

from mdslip_core.models.hopper import STANCE_HORIZON
from mdslip_core.state import cartesian_to_polar

from .mujoco_model import GROUND_GEOMS, HopperSpec, build_model

DESCENT, STANCE, ASCENT = "descent", "stance", "ascent"
TOUCHDOWN, LIFTOFF, APEX, FALL = "touchdown", "liftoff", "apex", "fall"


def whole_ns(seconds: float, what: str) -> int:
    """``seconds`` as integer nanoseconds; ValueError unless it is a whole number of them."""
    ns = round(seconds * 1e9)
    if ns <= 0 or abs(ns - seconds * 1e9) > 1e-6:
        raise ValueError(f"{what} must be a positive whole number of nanoseconds, got {seconds} s")
    return int(ns)


class MujocoHopper:
    """One MuJoCo hopper; :meth:`advance` steps to the next control tick or event."""

    def __init__(self, spec: HopperSpec, control_period: float, *, debounce: float = 0.0,
                 contact_threshold: float = 5.0, hip_bandwidth: float = 15.0,
                 hip_mode: str = "position_and_effort", event_stamp: str = "contact",
                 profile=None):
        self.spec = spec
        self.dt_ns = whole_ns(spec.timestep, "timestep")
        period_ns = whole_ns(control_period, "control period")
        if period_ns % self.dt_ns:
            raise ValueError(f"control period {control_period} s must be a whole number of "
                             f"timesteps ({spec.timestep} s)")
        self.per_tick = period_ns // self.dt_ns
        self.debounce_steps = int(round(debounce / spec.timestep))
        self.threshold, self.hip_mode, self.event_stamp = contact_threshold, hip_mode, event_stamp
        self.hip_w = 2.0 * math.pi * hip_bandwidth
        self.stance_steps = int(STANCE_HORIZON * math.sqrt(spec.rest_length / spec.gravity)
                                / spec.timestep)
        self.n = 0                      # physics steps since start (the time base)
        self.dr_ref = self.tau = 0.0    # held stream values
        self.theta_ref = 0.0
        self.failure = ""
        self._build(profile)
        self.reset(1.2 * spec.rest_length, 0.0, 0.0)

    # -- model --------------------------------------------------------------------------------
    def _build(self, profile):
        self.model = m = build_model(self.spec, profile)
        self.data = mujoco.MjData(m)
        self.profile = profile
        adr = {m.sensor(i).name: int(m.sensor_adr[i]) for i in range(m.nsensor)}
        self.sensor = adr
        self.dof = {n: int(m.jnt_dofadr[m.joint(n).id]) for n in ("leg", "hip")}
        self.qadr = {m.joint(i).name: int(m.jnt_qposadr[i]) for i in range(m.njnt)}
        self.toe_body = m.body("toe_link").id
        self.body_geom = m.geom("body").id
        self.ground = {m.geom(n).id for n in GROUND_GEOMS if _has_geom(m, n)}
        self.act = {n: m.actuator(n).id for n in ("leg_actuator", "hip")}

    def set_terrain(self, profile):
        """Rebuild on a new ground profile ((x, z) [m]), keeping the state."""
        old = self.data
        self._build(profile)
        d = self.data
        d.qpos[:], d.qvel[:], d.ctrl[:] = old.qpos, old.qvel, old.ctrl
        d.qacc_warmstart[:] = old.qacc_warmstart
        mujoco.mj_forward(self.model, d)

    def with_spec(self, **changes) -> HopperSpec:
        return replace(self.spec, **changes)

    def hip_inertia(self) -> float:
        """The leg's inertia about the hip at the current state [kg m^2] (mass matrix)."""
        M = np.zeros((self.model.nv, self.model.nv))
        try:
            mujoco.mj_fullM(self.model, self.data, M)        # mujoco 4
        except TypeError:
            mujoco.mj_fullM(self.model, M, self.data.qM)     # mujoco 3
        i = self.dof["hip"]
        return float(M[i, i])

    # -- state --------------------------------------------------------------------------------
    @property
    def t_ns(self) -> int:
        return self.n * self.dt_ns

    @property
    def tick_due(self) -> bool:
        return self.n % self.per_tick == 0

    def reset(self, z: float, xdot: float, theta: float, x: float = 0.0):
        """Body at rest height ``z`` [m], forward speed ``xdot`` [m/s], leg at ``theta``
        (rest length, actuator at 0): flight, descending from this apex."""
        m, d = self.model, self.data
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        q = self.qadr
        d.qpos[q["base_x"]], d.qpos[q["base_z"]] = x, z
        d.qpos[q["hip"]], d.qpos[q["leg"]] = theta, self.spec.rest_length
        d.qvel[m.jnt_dofadr[m.joint("base_x").id]] = xdot
        self.dr_ref, self.tau, self.theta_ref = 0.0, 0.0, theta
        mujoco.mj_forward(m, d)
        self.I_hip = self.hip_inertia()
        self.phase, self.contact, self.raw = DESCENT, False, False
        self.raw_since, self.raw_state = self.n, None
        self.stance_start = self.n
        self.failure = ""
        self.event = None  # (stamp ns, state tuple) of the last touchdown / liftoff
        self.apex = (x, z, xdot)
        self.event_toe = None

    def body(self):
        """(x, z, xdot, zdot) of the body [m, m/s] (the base slides: odometry)."""
        d, s = self.data.sensordata, self.sensor
        return (d[s["base_x_pos"]], d[s["base_z_pos"]], d[s["base_x_vel"]], d[s["base_z_vel"]])

    def joints(self):
        """Encoder sample (r, theta, rdot, thetadot, F, tau, dr_act, dr_act_dot, servo force):
        MuJoCo sensors; F = MuJoCo's passive force on the leg (spring + damper)."""
        d, s = self.data.sensordata, self.sensor
        return (d[s["leg_pos"]], d[s["hip_pos"]], d[s["leg_vel"]], d[s["hip_vel"]],
                self.data.qfrc_passive[self.dof["leg"]], d[s["hip_torque"]],
                d[s["leg_actuator_pos"]], d[s["leg_actuator_vel"]],
                self.data.actuator_force[self.act["leg_actuator"]])

    def toe(self):
        """(x, z) of the toe point [m]."""
        p = self.data.xpos[self.toe_body]
        return float(p[0]), float(p[2])

    def polar_from_body(self):
        """(r, theta, rdot, thetadot, F, tau) with the polar state of the body about the toe
        point, from the body's motion (the toe at rest), and the encoder's forces."""
        x, z, xd, zd = self.body()
        tx, tz = self.toe()
        r, th, rd, thd = cartesian_to_polar(x - tx, z - tz, xd, zd)
        j = self.joints()
        return (float(r), float(th), float(rd), float(thd), j[4], j[5])

    def leg_force_formula(self) -> float:
        """The paper's F = k (r0 + dr_act - r) - c rdot from the encoders [N] (eq 33)."""
        r, _, rd, _, _, _, dr, _, _ = self.joints()
        s = self.spec
        return s.stiffness * (s.rest_length + dr - r) - s.damping * rd

    # -- stepping -----------------------------------------------------------------------------
    def _hip_torque(self) -> float:
        effort = self.hip_mode == "effort" or (self.hip_mode == "position_and_effort"
                                               and self.contact)
        if effort:
            return self.tau
        d, q = self.data, self.qadr["hip"]
        w, inertia = self.hip_w, self.I_hip
        return (inertia * w * w * (self.theta_ref - d.qpos[q])
                - 2.0 * inertia * w * d.qvel[self.dof["hip"]])

    def _substep(self):
        d = self.data
        d.ctrl[self.act["leg_actuator"]] = self.dr_ref
        d.ctrl[self.act["hip"]] = self._hip_torque()
        before = self.body() if self.phase == ASCENT else None  # for the apex
        mujoco.mj_step(self.model, d)
        self.n += 1
        return before

    def advance(self):
        """Step until the next control tick (returns None) or an event: TOUCHDOWN, LIFTOFF,
        APEX or FALL (``failure`` names it); ``event`` / ``apex`` hold its data."""
        while True:
            before = self._substep()
            event = self._check(before)
            if event is not None or self.tick_due:
                return event

    def _raw_contact(self) -> bool:
        return self.data.sensordata[self.sensor["toe_touch"]] > self.threshold

    def _check(self, before):
        if self.tick_due and not math.isfinite(float(self.data.qpos.sum() + self.data.qvel.sum())):
            return self._fall("NON_FINITE_STATE")  # checked once a tick (a sum: any NaN/inf)
        if self._body_on_ground():
            return self._fall("BODY_HIT_GROUND")
        raw = self._raw_contact()
        if raw != self.raw:
            self.raw, self.raw_since = raw, self.n
            self.raw_state = (self.t_ns, self.polar_from_body(), self.toe())
        if (raw != self.contact and self.n - self.raw_since >= self.debounce_steps
                and self.phase != ASCENT):  # touchdown is armed by the apex
            return self._touch_down() if raw else self._lift_off()
        if self.phase == STANCE:
            if self.tick_due and self.body()[1] <= self.toe()[1]:  # checked once a tick
                return self._fall("LEG_HORIZONTAL")
            if self.n - self.stance_start > self.stance_steps:
                return self._fall("NO_LIFTOFF")
        elif self.phase == ASCENT and before[3] > 0.0 >= self.body()[3]:
            return self._at_apex(before)
        return None

    def _body_on_ground(self) -> bool:
        d = self.data
        for i in range(d.ncon):  # no contact at all in flight: no loop
            c = d.contact[i]
            if self.body_geom in (c.geom1, c.geom2):
                return True
        return False

    def _event_state(self):
        """(stamp ns, state, toe) of the change just detected (see ``event_stamp``)."""
        if self.event_stamp == "contact":
            return self.raw_state
        return (self.t_ns, self.polar_from_body(), self.toe())

    def _touch_down(self):
        self.contact = True
        self.phase, self.stance_start = STANCE, self.n
        ns, state, toe = self._event_state()
        self.event, self.event_toe = (ns, state), toe
        return TOUCHDOWN

    def _lift_off(self):
        self.contact = False
        self.phase = ASCENT
        ns, state, toe = self._event_state()
        self.event, self.event_toe = (ns, state), toe
        _, _, xd, zd = self.body()
        if xd < 0.0:
            return self._fall("FORWARD_REVERSAL")
        if zd <= 0.0:
            return self._fall("NO_FLIGHT")
        return LIFTOFF

    def _at_apex(self, before):
        x, z, xd, zd = before
        g = self.spec.gravity
        self.apex = (x + xd * zd / g, z + zd * zd / (2.0 * g), xd)
        self.phase = DESCENT
        if self.raw:
            return self._fall("APEX_BELOW_TOUCHDOWN")
        if xd < 0.0:  # moving backwards (no apex of a forward hop: the planner refuses it)
            return self._fall("FORWARD_REVERSAL")
        return APEX

    def _fall(self, name: str):
        self.failure = name
        return FALL


def _has_geom(m, name: str) -> bool:
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name) >= 0
