"""Deadbeat planner (numeric inverse of the apex map, Sect. 5.2): exactness, terrain modes,
unreachable targets, bad input and the tracking metrics of eqs 44-46."""
import math

import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, TDSLIP, Apex, Flat
from mdslip_core.analysis.deadbeat import (
    SPARE_RULES,
    DeadbeatPlanner,
    run_closed_loop,
    tracking_errors,
)

MD = MDSLIP(36.0, 0.96)
TARGET = Apex(1.3, 2.2)
START = Apex(1.2, 2.0)


def _rel_error(apex, target):
    return math.hypot((apex.z - target.z) / target.z, (apex.ydot - target.ydot) / target.ydot)


@pytest.mark.parametrize("spare", SPARE_RULES)
def test_mdslip_reaches_target_in_one_stride(spare):
    planner = DeadbeatPlanner(MD, TARGET, spare=spare)
    plan = planner.plan(START)
    assert plan.ok and plan.residual < 1e-9
    res = MD.apex_map_reference(START, plan.theta_td, **plan.controls)  # the true stride
    assert res.ok and _rel_error(res.apex, TARGET) < 1e-9
    if spare == "C1=0":  # ill-conditioned rule: either honoured or the fallback is reported
        assert plan.controls["C1"] == 0.0 or "fallback" in plan.message
    if spare == "symmetric":
        assert plan.theta_td == pytest.approx(MD.symmetric_theta_td(START), abs=1e-9)


def test_symmetric_rule_returns_the_periodic_gait_at_the_target():
    plan = DeadbeatPlanner(MD, TARGET).plan(TARGET)
    assert plan.ok
    assert abs(plan.controls["C0"]) < 1e-9 and abs(plan.controls["C1"]) < 1e-9


def test_closed_loop_holds_target_on_flat_ground():
    run = run_closed_loop(MD, DeadbeatPlanner(MD, TARGET), START, 5, Flat())
    assert run.ok and len(run.apexes) == 6
    assert run.P_a < 1e-7
    assert run.as_array().shape == (6, 3)


def test_terrain_aware_is_exact_and_blind_is_off_by_the_height_shift():
    h = 0.05
    ground = Flat(h)
    aware = DeadbeatPlanner(MD, TARGET, terrain=ground, mode="terrain").plan(START)
    true = MD.apex_map_reference(START, aware.theta_td, terrain=ground, **aware.controls)
    assert aware.ok and _rel_error(true.apex, TARGET) < 1e-9

    blind = DeadbeatPlanner(MD, TARGET, terrain=ground, mode="blind").plan(START)
    assert blind.ok and _rel_error(blind.predicted, TARGET) < 1e-9
    true = MD.apex_map_reference(START, blind.theta_td, terrain=ground, **blind.controls)
    # a stride on Flat(h) is the stride on Flat(0) from an apex h lower, lifted by h
    shifted = MD.apex_map_reference(Apex(START.z - h, START.ydot), blind.theta_td, **blind.controls)
    assert true.apex.z == pytest.approx(shifted.apex.z + h, abs=1e-9)
    assert true.apex.ydot == pytest.approx(shifted.apex.ydot, abs=1e-9)
    assert _rel_error(true.apex, TARGET) > 1e-3  # the blind planner misses


def test_tdslip_reaches_target():
    model = TDSLIP(36.0, 0.96)
    plan = DeadbeatPlanner(model, TARGET).plan(START)
    assert plan.ok and set(plan.controls) == {"alpha"}
    res = model.apex_map_reference(START, plan.theta_td, **plan.controls)
    assert _rel_error(res.apex, TARGET) < 1e-9


def test_conservative_slip_gives_least_squares_plan():
    model = SLIP(36.0, 0.0)
    planner = DeadbeatPlanner(model, TARGET)  # higher energy than START: unreachable
    plan = planner.plan(START)
    assert not plan.ok and plan.controls == {} and "not reachable" in plan.message
    assert plan.predicted.energy == pytest.approx(START.energy, abs=1e-8)  # c = 0
    for d in (-1e-3, 1e-3):  # the plan minimises the residual over theta_td
        e = planner.error(START, {"theta_td": plan.theta_td + d})
        assert np.linalg.norm(e) >= plan.residual - 1e-12


def test_unreachable_target_gives_best_plan_not_exception():
    plan = DeadbeatPlanner(MD, Apex(500.0, 0.5)).plan(START)
    assert not plan.ok and math.isfinite(plan.theta_td) and plan.residual > 0.1
    assert plan.message


def test_bad_arguments_raise_valueerror():
    with pytest.raises(ValueError, match="target.z"):
        DeadbeatPlanner(MD, Apex(float("nan"), 2.0))
    with pytest.raises(ValueError, match="target.ydot"):
        DeadbeatPlanner(MD, Apex(1.2, 0.0))
    with pytest.raises(ValueError, match="mode.*blind"):
        DeadbeatPlanner(MD, TARGET, mode="psychic")
    with pytest.raises(ValueError, match="spare"):
        DeadbeatPlanner(MD, TARGET, spare="whatever")
    with pytest.raises(ValueError, match="bounds"):
        DeadbeatPlanner(MD, TARGET, bounds={"alpha": (0, 1)})
    with pytest.raises(ValueError, match="apex.z"):
        DeadbeatPlanner(MD, TARGET).plan(Apex(float("inf"), 2.0))
    with pytest.raises(ValueError, match="n_strides"):
        run_closed_loop(MD, DeadbeatPlanner(MD, TARGET), START, -1)


def test_tracking_errors_eqs_44_to_46():
    target = Apex(1.0, 2.0)
    err = tracking_errors([Apex(1.1, 2.0), Apex(0.9, 2.4)], target)
    assert err["P_z"] == pytest.approx(10.0)
    assert err["P_ydot"] == pytest.approx(100 * math.sqrt(0.02))
    assert err["P_a"] == pytest.approx(math.hypot(err["P_z"], err["P_ydot"]))


def test_terrain_planner_for_a_model_off_the_engine_predicts_on_the_terrain_object():
    """ActiveSLIP is not on the compiled engine: its terrain-aware planner predicts with
    the Python map on the terrain itself (it raised AttributeError on the engine's
    encoded pair), and its plan is exact on the true map."""
    from mdslip_core import ActiveSLIP, paper_terrain
    model, ground = ActiveSLIP(36.0, 0.96), paper_terrain(3)
    start, target = Apex(1.3, 1.5, 0.5), Apex(1.3, 1.5)
    plan = DeadbeatPlanner(model, target, terrain=ground, mode="terrain").plan(start)
    assert plan.ok
    true = model.apex_map(start, plan.theta_td, terrain=ground, **plan.controls)
    assert true.ok and true.apex.z == pytest.approx(target.z, rel=1e-8)
    assert true.apex.ydot == pytest.approx(target.ydot, rel=1e-8)


@pytest.mark.parametrize("mode", ["blind", "terrain"])
def test_a_cold_plan_computes_the_spare_angle_once(mode):
    """The initial guess and the unknowns both need the symmetric angle (eqs 34-36; in
    terrain mode a secant over the toe's ground): one evaluation per plan, and the
    next plan from another apex evaluates it afresh."""
    from mdslip_core.terrain import paper_terrain
    target = Apex(1.3, 1.1)
    planner = DeadbeatPlanner(MDSLIP(36.0, 0.96), target, terrain=paper_terrain(3), mode=mode)
    calls = []
    spare = planner.spare_angle
    planner.spare_angle = lambda a: calls.append(a) or spare(a)
    first = planner.plan(Apex(1.31, 1.08, 0.2))
    assert first.ok and len(calls) == 1
    planner.reset()
    second = planner.plan(Apex(1.29, 1.12, 0.5))
    assert second.ok and len(calls) == 2 and calls[1] == Apex(1.29, 1.12, 0.5)
