"""``apex_planner``: on each apex event, the next stride's controls.

``planner_mode``: ``blind`` / ``terrain`` run
:class:`mdslip_core.analysis.deadbeat.DeadbeatPlanner` (the numeric inverse of the apex
return map) toward the target apex; ``fixed`` publishes the ``fixed_*``
controls (open loop).  The plan is stamped with the apex it answers; the
predicted next apex goes to ``PREDICTED_APEX``.  A new target (parameters or
``TARGET_APEX``) is accepted only if the model has a periodic gait there (the
planner reaches the target from the target itself); otherwise it is rejected
with a diagnostic and the old target is kept.

Managed node (:mod:`mdslip_ros.managed`): configure checks the target and builds the
planner, activate starts answering apexes, deactivate stops (the controller keeps the
last plan).
"""
from __future__ import annotations

import math

from rcl_interfaces.msg import SetParametersResult

from mdslip_core.analysis.apex_correction import ApexCorrection
from mdslip_core.analysis.contact import required_friction
from mdslip_core.analysis.deadbeat import DeadbeatPlanner
from mdslip_core.state import Apex

from . import conversions as cv
from . import topics
from .diagnostics import ERROR, OK, WARN
from .entry import run
from .managed import ManagedNode
from .params import make_model, robot_params
from .specs import APEX_PLANNER as SPECS


class ApexPlanner(ManagedNode):
    """The planner node; ``plans`` holds (apex, Plan) pairs of the run (dimensionless)."""

    SPECS = SPECS

    def __init__(self, name: str = "apex_planner", **kwargs):
        self.planner = None
        super().__init__(name, **kwargs)
        self.add_on_set_parameters_callback(self._on_set)

    def configure(self):
        self.p = robot_params(self.cfg)
        self.model_name, self.model = self.cfg["model"], make_model(self.cfg["model"], self.p)
        self.terrain = None
        self.deferred = None  # (apex, ns) waiting for a terrain profile (terrain mode)
        self.last_ns = -1
        self.plans = []
        target = Apex(cv.core(self.cfg["target_z"], "length", self.p),
                      cv.core(self.cfg["target_xdot"], "velocity", self.p))
        error = self.check_target(target)
        if error:
            raise ValueError(f"target apex (target_z, target_xdot) refused: {error}")
        self.planner = self._make_planner(target)
        self.pub = self.publisher(topics.PLAN)
        self.pred = self.publisher(topics.PREDICTED_APEX)
        for name, cb in ((topics.APEX, self._on_apex), (topics.TARGET_APEX, self._on_target),
                         (topics.TERRAIN_PROFILE, self._on_terrain)):
            self.subscription(name, cb)

    def health(self) -> dict:
        if self.planner is None:
            return {}
        t = self.planner.target
        return {"mode": self.cfg["planner_mode"], "plans": len(self.plans),
                "target_z_m": cv.si(t.z, "length", self.p),
                "target_xdot_mps": cv.si(t.ydot, "velocity", self.p),
                "terrain": self.terrain is not None}

    @property
    def target(self) -> Apex:
        return self.planner.target

    def _make_planner(self, target: Apex) -> DeadbeatPlanner:
        mode = "terrain" if self.cfg["planner_mode"] == "terrain" else "blind"
        planner = DeadbeatPlanner(self.model, target, terrain=self.terrain, mode=mode,
                                  spare=self.cfg["spare"], mu=self.cfg["friction"] or None)
        gain = self.cfg["apex_correction"]
        return ApexCorrection(planner, gain) if gain else planner

    def check_target(self, target: Apex) -> str:
        """'' if ``target`` is a reachable periodic apex of the model, else the reason.

        Reachable: the planner returns to the target from the target itself, exactly for
        models with two or more controls (MD-SLIP, TD-SLIP), with a feasible stride for
        SLIP (one control: least squares only).  Not checked in fixed mode."""
        if not (math.isfinite(target.z) and math.isfinite(target.ydot)) or target.ydot <= 0.0:
            return f"needs finite z and forward speed > 0, got {target}"
        if self.cfg["planner_mode"] == "fixed":
            return ""
        try:
            plan = DeadbeatPlanner(self.model, target).plan(target)
        except ValueError as e:  # the core refuses the target (outside its range)
            return str(e)
        exact = len(self.model.controls) >= 1
        where = (f"{self.model_name} at z = {cv.si(target.z, 'length', self.p):.4g} m, xdot = "
                 f"{cv.si(target.ydot, 'velocity', self.p):.4g} m/s")
        if plan.predicted is None or (exact and not plan.ok):
            return f"no periodic gait of {where} ({plan.message})"
        mu = self.cfg["friction"]
        if mu and exact and not DeadbeatPlanner(self.model, target, mu=mu).plan(target).ok:
            need = required_friction(self.model, target, mu_max=1e3)
            needs = (f"needs friction mu >= {need:.3g}" if need is not None else
                     "needs a ground that pulls the toe (N < 0)")
            return (f"the periodic gait of {where} {needs}; parameter friction is {mu:g} "
                    "(the ground would let the toe slip)")
        return ""

    def set_target(self, target: Apex, source: str) -> bool:
        error = self.check_target(target)
        if error:
            self.diag.bad_input(source, ValueError(error), "previous target kept")
            return False
        self.planner = self._make_planner(target)
        self.diag.report("target", OK, f"new target apex z = {target.z:.6g}, ydot = "
                         f"{target.ydot:.6g} (dimensionless)")
        return True

    # -- callbacks ---------------------------------------------------------------------------
    def _on_set(self, params):
        new = {p.name: p.value for p in params}
        if self.planner is None:  # not configured: configure checks the values
            return SetParametersResult(successful=True)
        if "planner_mode" in new:
            self.cfg["planner_mode"] = new["planner_mode"]
            self.planner = self._make_planner(self.target)
        if {"target_z", "target_xdot"} & set(new):
            z = new.get("target_z", self.cfg["target_z"])
            xd = new.get("target_xdot", self.cfg["target_xdot"])
            target = Apex(cv.core(z, "length", self.p), cv.core(xd, "velocity", self.p))
            if not self.set_target(target, "parameters target_z/target_xdot"):
                return SetParametersResult(successful=False,
                                           reason=self.check_target(target))
        self.cfg.update({k: v for k, v in new.items() if k in self.cfg})
        return SetParametersResult(successful=True)

    def _on_target(self, msg):
        if not self.active:
            return
        try:
            target = cv.apex_from_msg(msg, self.p, "target apex")
        except ValueError as e:
            self.diag.bad_input(topics.TARGET_APEX, e, "previous target kept")
            return
        self.set_target(Apex(target.z, target.ydot), topics.TARGET_APEX)

    def _on_terrain(self, msg):
        """A new ground profile; the warm start is kept (blind plans do not depend on when
        the profile arrives).  An apex deferred for want of terrain is answered now."""
        try:
            self.terrain = cv.terrain_from_profile(msg, self.p)
        except ValueError as e:
            self.diag.bad_input(topics.TERRAIN_PROFILE, e, "terrain unchanged")
            return
        self.planner.set_terrain(self.terrain)
        if self.deferred is not None:
            apex, ns = self.deferred
            self.deferred = None
            self._answer(apex, ns)

    def _on_apex(self, msg):
        if not self.active:
            return
        try:
            ns = cv.from_stamp(msg.header.stamp)
            if ns <= self.last_ns:
                raise ValueError(f"stamp {ns} ns is not newer than {self.last_ns} ns")
            apex = cv.apex_from_msg(msg, self.p)
        except ValueError as e:
            self.diag.bad_input(topics.APEX, e, "apex ignored, no plan")
            return
        self.last_ns = ns
        if self.cfg["planner_mode"] == "terrain" and self.terrain is None:
            self.deferred = (apex, ns)
            self.diag.report("plan", WARN, "terrain mode: apex deferred until "
                             f"{topics.TERRAIN_PROFILE} arrives", stamp_ns=ns)
            return
        self._answer(apex, ns)

    def _answer(self, apex: Apex, ns: int):
        try:
            theta, controls = self.plan(apex, ns)
        except ValueError as e:  # the core refuses the apex (outside its range)
            self.diag.bad_input(topics.APEX, e, "apex ignored, no plan")
            return
        self.pub.publish(cv.plan_msg(self.model_name, theta, controls, ns, self.p))

    def plan(self, apex: Apex, ns: int = 0):
        """(theta_td, controls) for the stride from ``apex`` (stamp ``ns``); reports misses."""
        if self.cfg["planner_mode"] == "fixed":
            values = {n: cv.core(self.cfg[f"fixed_{n}"], q, self.p)
                      for n, q in (("C0", "velocity"), ("C1", "angle"), ("alpha", "power"))
                      if n in self.model.controls}
            self.plans.append((apex, None))
            return self.cfg["fixed_theta_td"], values
        plan = self.planner.plan(apex)
        self.plans.append((apex, plan))
        if not math.isfinite(plan.theta_td):
            self.diag.report("plan", ERROR, f"no feasible stride from the apex ({plan.message});"
                             " previous plan repeated")
            prev = next((q for _, q in reversed(self.plans[:-1])
                         if q is not None and math.isfinite(q.theta_td)), None)
            if prev is None:
                return float(self.cfg["fixed_theta_td"]), {n: 0.0 for n in self.model.controls}
            return prev.theta_td, prev.controls
        if plan.predicted is not None:
            self.pred.publish(cv.apex_msg(plan.predicted, ns, self.p))
        if not plan.ok:
            self.diag.report("plan", WARN, plan.message, residual=plan.residual, log=False)
        return plan.theta_td, plan.controls


def main(args=None) -> int:
    return run(ApexPlanner, args)


if __name__ == "__main__":
    raise SystemExit(main())
