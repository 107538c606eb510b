"""Investigation (issue 8): why TD-SLIP's Table 6 acceptance is 15-18 % in the paper.

Two experiments, both on flat ground (terrain 1, where the paper's TD-SLIP survives in
64.7 % of the ICs but returns to its IC in only 17.8 %):

* ``variants N``: the stable share of TD-SLIP gaits on an N x N grid of the IC box for three
  choices of the ramp end t_f of eq 10: self-consistent t_f = T_lo (ours, as the paper
  says), the passive stance's liftoff time (fixed before touchdown), and pi / omega;
* ``perturb N STRIDES``: each model's fixed-point controls perturbed by a relative delta
  (as if the gait had been solved to that accuracy), then STRIDES flat strides: the shares
  that survive and that are accepted (||w_f - w_i|| < 1e-4, Table 6).

Run: ``./dev python benchmarks/td_slip_gap.py variants 8`` and
``./dev python benchmarks/td_slip_gap.py perturb 20 2000``.  Results: docs/reproduction.md,
"TD-SLIP in Table 6".
"""
import math
import sys
import time

import numpy as np

from mdslip_core.analysis.fixed_points import tdslip_fixed_point
from mdslip_core.analysis.stability import gait_stability
from mdslip_core.campaigns.common import GAIT_TOL, YDOT_RANGE, Z_RANGE, simulate
from mdslip_core.campaigns.gaits import gait_controls
from mdslip_core.models import paper_model
from mdslip_core.models.slip import TDSLIP, integrate_stance
from mdslip_core.state import Apex
from mdslip_core.terrain import FLAT

DELTAS = (0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2)


class PassiveTf(TDSLIP):
    """t_f = liftoff time of the passive (tau = 0) stance, known before touchdown."""

    def _consistent_tf(self, td, tau0):
        t_lo = integrate_stance(self.k, self.c, td, horizon=self.stance_horizon).t_lo
        return t_lo if math.isfinite(t_lo) and t_lo > 0 else None


class HalfPeriodTf(TDSLIP):
    """t_f = pi / omega, the undamped spring's half period."""

    def _consistent_tf(self, td, tau0):
        return math.pi / self.omega


def _grid(n):
    z, yd = np.meshgrid(np.linspace(*Z_RANGE, n), np.linspace(*YDOT_RANGE, n), indexing="ij")
    return z.ravel(), yd.ravel()


def variants(n):
    for name, cls in (("self-consistent", TDSLIP), ("passive t_lo", PassiveTf),
                      ("pi / omega", HalfPeriodTf)):
        model, t0, rho = cls(36.0, 0.96), time.time(), []
        for z, yd in zip(*_grid(n), strict=True):
            fp = tdslip_fixed_point(model, Apex(float(z), float(yd)))
            rho.append(np.max(np.abs(gait_stability(model, fp).eigenvalues)) if fp.ok
                       else math.nan)
        rho = np.array(rho)
        print(f"t_f = {name:15s}: {np.isfinite(rho).sum()} gaits, {(rho < 1).sum()} stable "
              f"of {rho.size} ({time.time() - t0:.0f} s)", flush=True)


def perturb(n, strides):
    z, yd = _grid(n)
    for name in ("TD-SLIP", "SLIP", "MD-SLIP"):
        g, model = gait_controls(name, z, yd), paper_model(name)
        has = np.isfinite(g["theta_td"])
        print(f"{name}: {has.sum()} gaits of {z.size}", flush=True)
        for which in ("theta_td",) + tuple(model.controls):
            for delta in DELTAS:
                th = g["theta_td"][has] * (1 + delta * (which == "theta_td"))
                ctrl = {c: g[c][has] * (1 + delta * (which == c)) for c in model.controls}
                zf, ydf, _, fail, _ = simulate(model, FLAT, z[has], yd[has], 0 * z[has], th,
                                               ctrl, strides)
                ok = fail == 0
                acc = ok & (np.hypot(zf - z[has], ydf - yd[has]) < GAIT_TOL)
                print(f"  {which:8s} delta {delta:7.0e}: survive {100 * ok.sum() / z.size:5.1f} %"
                      f"  accepted {100 * acc.sum() / z.size:5.1f} %", flush=True)


if __name__ == "__main__":
    if sys.argv[1:2] == ["variants"]:
        variants(int(sys.argv[2]))
    else:
        perturb(int(sys.argv[2]), int(sys.argv[3]))
