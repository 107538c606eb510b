"""The apex-map inverse (analysis/inverse.py, engine/inverse.py): the multi-unknown solve
runs in one compiled call (no Python per residual), its plain-Python binding solves the
same problems alike, and plans are deterministic."""
import math

import numpy as np
import pytest

from mdslip_core import MDSLIP, TDSLIP, Apex, Terrain
from mdslip_core.analysis import inverse
from mdslip_core.analysis.deadbeat import DeadbeatPlanner
from mdslip_core.analysis.inverse import ApexError, solve_inverse

MD = MDSLIP(36.0, 0.96)
TD = TDSLIP(36.0, 0.96)
TARGET = Apex(1.3, 2.2)
START = Apex(1.2, 2.0)


class Bumps(Terrain):
    """A terrain class the engine cannot encode (the Python binding solves)."""

    zmin, zmax, resolution = -0.02, 0.02, 0.1

    def height(self, y):
        return 0.02 * np.sin(np.asarray(y, float))


@pytest.fixture
def python_strides(monkeypatch):
    """Counts the strides the inverse evaluates from Python (``apex_error``)."""
    calls = [0]
    raw = inverse.next_apex

    def counted(*args, **kwargs):
        calls[0] += 1
        return raw(*args, **kwargs)

    monkeypatch.setattr(inverse, "next_apex", counted)
    return calls


@pytest.mark.parametrize("model, spare, target, checks", [
    (MD, "min-change", TARGET, 3),                # all three unknowns
    (MD, "symmetric", Apex(500.0, 0.5), 3 + 25),  # unreachable: the all-unknowns fallbacks
    (TD, "symmetric", TARGET, 3),                 # (theta_td, alpha)
])
def test_gauss_newton_evaluates_no_residual_in_python(python_strides, model, spare, target,
                                                      checks):
    plan = DeadbeatPlanner(model, target, spare=spare).plan(START)
    assert plan.ok == (target is TARGET) and math.isfinite(plan.theta_td)
    # the planner's own checks only (warm start / feasibility; for an unreachable target
    # also the 25-angle scan that restarts the fallback), not ~20-80 solver residuals
    assert python_strides[0] <= checks


@pytest.mark.parametrize("model, free", [(MD, ("theta_td", "C0", "C1")), (MD, ("C0", "C1")),
                                         (TD, ("theta_td", "alpha"))])
def test_compiled_and_python_bindings_solve_alike(model, free):
    err = ApexError(model, START, TARGET)
    start = {"theta_td": 0.35, **{n: 0.0 for n in model.controls}}
    compiled = solve_inverse(err, start, free, {})
    python = solve_inverse(lambda v: err(v), start, free, {})  # a plain callable
    assert compiled[1] < 1e-12 and python[1] < 1e-12
    for n in free:
        assert compiled[0][n] == pytest.approx(python[0][n], abs=1e-9)


def test_python_binding_plans_on_a_terrain_the_engine_cannot_encode(python_strides):
    ground = Bumps()
    plan = DeadbeatPlanner(MD, TARGET, terrain=ground, mode="terrain",
                           spare="min-change").plan(START)
    assert plan.ok and python_strides[0] > 3  # residuals through model.apex_map
    res = MD.apex_map_reference(START, plan.theta_td, terrain=ground, **plan.controls)
    assert math.hypot(res.apex.z / TARGET.z - 1, res.apex.ydot / TARGET.ydot - 1) < 1e-9


@pytest.mark.parametrize("model", [MD, TD])
def test_plans_are_bit_identical_on_rerun(model):
    apexes = [Apex(1.2 + 0.01 * i, 2.0 + 0.02 * i) for i in range(4)] + [Apex(1.05, 0.1)]

    def plans():
        planner = DeadbeatPlanner(model, TARGET)
        return [planner.plan(a) for a in apexes]

    for a, b in zip(plans(), plans(), strict=True):
        assert (a.theta_td, a.controls, a.predicted, a.residual, a.ok) == \
            (b.theta_td, b.controls, b.predicted, b.residual, b.ok)
