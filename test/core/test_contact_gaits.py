"""Contact-feasible gaits and plans (issue 19, items 2-3): optimise_gait(..., mu), the
campaigns' SLIP / TD-SLIP gaits under mu, DeadbeatPlanner(..., mu).

Feasibility is checked by the independent unilateral-contact integration of
``reference.unilateral_stance`` (Cartesian body, scipy events), not by the library's
sampled check."""
import math

import numpy as np
import pytest

from mdslip_core import Apex, Failure, paper_terrain
from mdslip_core.analysis.contact import gait_friction, required_friction
from mdslip_core.analysis.deadbeat import DeadbeatPlanner, run_closed_loop
from mdslip_core.analysis.optimize import optimise_gait
from mdslip_core.campaigns.gaits import gait
from mdslip_core.models import paper_model
from mdslip_core.models.mdslip import touchdown_state

from .reference import unilateral_stance

MODEL = paper_model("MD-SLIP")
APEXES = [Apex(1.2, 1.5), Apex(1.5, 2.0), Apex(1.8, 0.8), Apex(1.4, 2.8), Apex(1.9, 2.2)]


def _holds(apex, theta, controls, mu):
    """The stance from ``apex`` keeps the cone in the independent integration (mu with a
    1e-6 relative allowance: a constrained optimum sits on the cone's edge)."""
    law = MODEL.stance_law(touchdown_state(apex, theta), **controls)
    first, _ = unilateral_stance(law, mu * (1.0 + 1e-6))
    return first == "liftoff"


@pytest.mark.parametrize("apex", APEXES)
def test_optimised_gait_is_feasible_periodic_and_exists_where_the_symmetric_gait_is(apex):
    """Every gait returned under mu keeps N >= 0, |T| <= mu N over its whole stance (the
    independent integration) and is periodic under the contact map; where the symmetric
    gait is feasible, a gait is returned and it is at least as stable."""
    sym = MODEL.symmetric_theta_td(apex)
    demand = gait_friction(MODEL, apex, sym).mu_max
    for mu in (0.6, 0.8, 1.0):
        g = optimise_gait(MODEL, apex, mu=mu)
        sym_ok = _holds(apex, sym, {}, mu) and demand <= mu
        if sym_ok:
            assert g is not None and g.rho <= 1.0 + 1e-9
        if g is None:
            continue
        fp = g.stability.fixed_point
        assert _holds(fp.apex, fp.theta_td, fp.controls, mu)
        res = MODEL.apex_map(fp.apex, fp.theta_td, mu=mu, **fp.controls)
        assert res.ok
        assert abs(res.apex.z - apex.z) < 1e-8 and abs(res.apex.ydot - apex.ydot) < 1e-8


def test_mu_none_gait_is_the_paper_gait_and_mu_only_removes_members():
    """mu=None returns the same gait as before (no mu keyword); with mu the gait is no
    more stable than the unconstrained optimum."""
    a = APEXES[1]
    free = optimise_gait(MODEL, a)
    same = optimise_gait(MODEL, a, mu=None)
    assert free.theta_td == same.theta_td and free.controls == same.controls
    g = optimise_gait(MODEL, a, mu=0.8)
    assert g is None or g.rho >= free.rho - 1e-12


@pytest.mark.parametrize("name", ["SLIP", "TD-SLIP"])
def test_campaign_gaits_of_slip_and_tdslip_are_excluded_where_infeasible(name):
    model = paper_model(name)
    for apex in APEXES[:3]:
        free = gait(model, apex)
        if not math.isfinite(free["theta_td"]):
            continue
        ctrl = {n: free[n] for n in model.controls}
        res = model.apex_map_reference(apex, free["theta_td"], mu=0.7, **ctrl)
        g = gait(model, apex, mu=0.7)
        assert math.isfinite(g["theta_td"]) == res.ok
        if res.ok:
            assert g["theta_td"] == free["theta_td"]


def test_planner_returns_only_feasible_plans_and_flags_the_closest():
    """Blind planner over terrain 3 with mu = 0.8: every plan's predicted stance keeps the
    cone (independent integration, flat ground as the planner assumes); a target the
    feasible plans cannot reach gives the closest feasible plan with ok False."""
    target = Apex(1.5, 2.0)
    planner = DeadbeatPlanner(MODEL, target, mu=0.8)
    run = run_closed_loop(MODEL, planner, Apex(1.45, 2.1), 6, terrain=paper_terrain(3), mu=0.8)
    assert run.plans
    for apex, p in zip(run.apexes, run.plans, strict=False):
        if not math.isfinite(p.theta_td):
            continue
        assert _holds(Apex(apex.z, apex.ydot), p.theta_td, p.controls, 0.8)
    low = DeadbeatPlanner(MODEL, target, mu=0.2)
    p = low.plan(Apex(1.45, 2.1))
    if math.isfinite(p.theta_td):
        assert not p.ok and "mu = 0.2" in p.message
        assert _holds(Apex(1.45, 2.1), p.theta_td, p.controls, 0.2)
    free = DeadbeatPlanner(MODEL, target).plan(Apex(1.45, 2.1))
    assert free.ok


@pytest.mark.parametrize("apex", [Apex(1.5, 2.2), Apex(1.3, 1.5)])
def test_required_friction_is_the_periodic_gaits_dense_demand(apex):
    """The bisection over the planner (the map's 65-sample check) finds the friction the
    target's periodic gait needs: the symmetric gait's max |T/N| of the dense 2000-sample
    demand (an independent evaluation), within the bisection's 1e-3; the planner reaches
    the target from itself just above it and not below."""
    need = required_friction(MODEL, apex)
    dense = gait_friction(MODEL, apex, MODEL.symmetric_theta_td(apex)).mu_max
    assert abs(need - dense) < 2e-3
    assert DeadbeatPlanner(MODEL, apex, mu=need).plan(apex).ok
    assert not DeadbeatPlanner(MODEL, apex, mu=dense - 5e-3).plan(apex).ok


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_planner_and_optimiser_refuse_bad_mu(bad):
    with pytest.raises(ValueError, match=r"mu.*\[0\.0, 1000\.0\]"):
        DeadbeatPlanner(MODEL, Apex(1.5, 2.0), mu=bad)
    with pytest.raises(ValueError, match=r"mu.*\[0\.0, 1000\.0\]"):
        optimise_gait(MODEL, Apex(1.5, 2.0), mu=bad)


def test_failure_code_is_appended():
    """TOE_SLIP comes after every existing code: their values are unchanged."""
    assert int(Failure.TOE_SLIP) == 9 and max(Failure) is Failure.TOE_SLIP
    assert int(Failure.NO_TOUCHDOWN) == 8
    assert np.all([int(f) == i for i, f in enumerate(Failure)])
