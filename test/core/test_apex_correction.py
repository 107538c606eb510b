"""Apex-to-apex correction of the planner's aim (mdslip_core.analysis.apex_correction):
integral action removes the steady apex error on a plant the planner's model does not
describe (here the blind planner's flat ground at height 0 while the hopper hops on flat
ground 0.1 r0 higher), and changes nothing measurable where the model's prediction comes
true."""
import math

import pytest

from mdslip_core import MDSLIP, Apex
from mdslip_core.analysis.apex_correction import ApexCorrection
from mdslip_core.analysis.deadbeat import DeadbeatPlanner
from mdslip_core.terrain import FLAT, Flat

MODEL = MDSLIP(36.0, 0.96)
RAISED = Flat(0.1)  # the ground the hopper meets; the blind planner assumes height 0
TARGET = Apex(1.3, 1.5)


def _loop(planner, ground, n):
    apex, apexes = TARGET, []
    for _ in range(n):
        p = planner.plan(apex)
        res = MODEL.apex_map(apex, p.theta_td, terrain=ground, **p.controls)
        assert res.ok
        apex = Apex(res.apex.z, res.apex.ydot)
        apexes.append(apex)
    return apexes


def _error(apex):
    return math.hypot(apex.z / TARGET.z - 1.0, apex.ydot / TARGET.ydot - 1.0)


def test_integral_action_removes_the_steady_error_of_a_mismatched_plant():
    plain = _loop(DeadbeatPlanner(MODEL, TARGET), RAISED, 25)
    corrected = _loop(ApexCorrection(DeadbeatPlanner(MODEL, TARGET), 0.5), RAISED, 25)
    assert _error(plain[-1]) > 1e-3  # the mismatch leaves a steady miss
    assert _error(plain[-1]) == pytest.approx(_error(plain[-2]), rel=1e-3)
    assert _error(corrected[-1]) < 1e-8
    # b - d shrinks by (1 - g) per stride: the error halves from stride to stride
    ratios = [_error(b) / _error(a) for a, b in zip(corrected[5:10], corrected[6:11],
                                                     strict=True)]
    assert all(0.3 < r < 0.7 for r in ratios)


def test_on_the_models_own_plant_the_correction_stays_at_rounding():
    planner = ApexCorrection(DeadbeatPlanner(MODEL, TARGET), 0.5)
    apexes = _loop(planner, FLAT, 5)
    assert max(abs(b) for b in planner.bias) < 1e-9
    assert max(_error(a) for a in apexes) < 1e-9


@pytest.mark.parametrize("bad", [-0.1, 1.5, math.nan])
def test_gain_outside_its_range_is_refused(bad):
    with pytest.raises(ValueError, match=r"gain.*\[0\.0, 1\.0\]"):
        ApexCorrection(DeadbeatPlanner(MODEL, TARGET), bad)
