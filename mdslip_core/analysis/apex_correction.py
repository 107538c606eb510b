"""Apex-to-apex correction of a deadbeat planner's aim (beyond the paper).

The deadbeat planner inverts the model's apex map, so on a plant the model describes
exactly (the analytic simulator on the planner's ground) each apex is the one it predicted.
On a plant it does not describe (a leg with mass, soft contact: the MuJoCo robot) every
stride misses by a bias ``d`` that the inverse cannot see.  This is integral action on the
apex error: the planner aims past the target by the integrated errors,

    b_0 = 0,   b_{k+1} = b_k + g (w_k - w_d),   aim_k = w_d - b_k

with ``w = (z_a, ydot_a)`` dimensionless, ``w_k`` the apex observed after the k-th plan and
``g`` in [0, 1] the gain (0: off, the planner's own aim).  Where the planner reaches its
aim, ``w_{k+1} = aim_k + d``, so ``b - d`` shrinks by ``(1 - g)`` per stride and the apex
settles on the target.  It starts at zero and only an apex error moves it, so it changes
nothing where the model's prediction comes true on the target.
"""
from __future__ import annotations

from mdslip_core.state import Apex
from mdslip_core.validate import check_finite

GAIN_RANGE = (0.0, 1.0)  #: allowed correction gain


class ApexCorrection:
    """``planner`` (a DeadbeatPlanner) with its aim corrected by the integrated misses;
    ``plan(apex)`` as the planner's, other attributes are the planner's."""

    def __init__(self, planner, gain: float):
        gain = check_finite("gain", gain, *GAIN_RANGE)
        self.planner, self.gain = planner, gain
        self.target = planner.target
        self.bias = (0.0, 0.0)  # b = (z, ydot), dimensionless
        self.planned = False     # a plan was made: the apex now observed follows one

    def __getattr__(self, name):
        return getattr(self.planner, name)

    def plan(self, apex: Apex):
        if self.planned:
            bz, byd = self.bias
            self.bias = (bz + self.gain * (apex.z - self.target.z),
                         byd + self.gain * (apex.ydot - self.target.ydot))
        aim = Apex(self.target.z - self.bias[0], self.target.ydot - self.bias[1])
        self.planner.target = aim if aim.z > 0.0 and aim.ydot > 0.0 else self.target
        try:
            plan = self.planner.plan(apex)
        finally:
            self.planner.target = self.target
        self.planned = True
        return plan
