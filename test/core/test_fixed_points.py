"""Fixed points of the flat-ground apex map (eq 37) for SLIP, TD-SLIP and MD-SLIP."""
import pytest

from mdslip_core import MDSLIP, SLIP, TDSLIP, Apex
from mdslip_core.analysis.fixed_points import (
    fixed_point,
    mdslip_fixed_point,
    mdslip_symmetric_fixed_point,
    slip_fixed_point,
    tdslip_fixed_point,
)

MD = MDSLIP(36.0, 0.96)


def _energy_change(model, fp):
    res = model.apex_map_reference(fp.apex, fp.theta_td, **fp.controls)
    w = res.work
    return res, w.get("leg", 0.0) + w["hip"] - w["damping"] - w["unload"]


@pytest.mark.parametrize("apex", [Apex(1.2, 2.0), Apex(1.05, 0.6), Apex(1.8, 3.0)])
def test_conservative_slip_fixed_point(apex):
    fp = slip_fixed_point(SLIP(36.0, 0.0), apex)
    assert fp.ok and fp.residual <= 1e-9 and fp.neutral
    assert 0.0 < fp.theta_td < 1.2


def test_slip_fixed_point_needs_c_zero():
    with pytest.raises(ValueError, match="c = 0"):
        slip_fixed_point(SLIP(36.0, 0.5), Apex(1.2, 2.0))


def test_symmetric_mdslip_gait_is_periodic_and_symmetric():
    fp = mdslip_symmetric_fixed_point(MD, Apex(1.3, 1.8))
    assert fp.ok and fp.controls == {"C0": 0.0, "C1": 0.0}
    res = MD.apex_map_reference(fp.apex, fp.theta_td)
    assert res.liftoff.theta == pytest.approx(-fp.theta_td, abs=1e-9)  # odd theta(t)
    assert res.liftoff.r == pytest.approx(1.0, abs=1e-9)                # even r(t)


def test_asymmetric_mdslip_family_member_given_theta():
    apex = Apex(1.2, 2.0)
    sym = mdslip_symmetric_fixed_point(MD, apex)
    fp = mdslip_fixed_point(MD, apex, theta_td=sym.theta_td + 0.05)
    assert fp.ok and fp.theta_td == sym.theta_td + 0.05
    assert abs(fp.controls["C0"]) > 1e-3
    res, d_e = _energy_change(MD, fp)
    assert abs(d_e) < 1e-8  # actuator work balances damping on a periodic gait
    assert res.liftoff.theta != pytest.approx(-fp.theta_td, abs=1e-3)  # asymmetric stance


def test_asymmetric_mdslip_family_member_given_c1():
    fp = mdslip_fixed_point(MD, Apex(1.2, 2.0), C1=0.01)
    assert fp.ok and fp.controls["C1"] == 0.01


def test_mdslip_fixed_point_needs_one_parameter():
    with pytest.raises(ValueError, match="exactly one"):
        mdslip_fixed_point(MD, Apex(1.2, 2.0), theta_td=0.4, C1=0.0)
    with pytest.raises(ValueError, match="theta_td"):
        mdslip_fixed_point(MD, Apex(1.2, 2.0), theta_td=float("nan"))


def test_tdslip_fixed_point_balances_damping_with_hip_work():
    model = TDSLIP(36.0, 0.96)
    fp = tdslip_fixed_point(model, Apex(1.2, 2.0))
    assert fp.ok and not fp.neutral
    res, d_e = _energy_change(model, fp)
    assert fp.controls["alpha"] > 0.0 and res.work["hip"] > 0.0
    assert abs(d_e) < 1e-8


def test_dispatch_rejects_unknown_models():
    with pytest.raises(ValueError, match="model must be"):
        fixed_point(object(), Apex(1.2, 2.0))


def test_tdslip_has_an_unstable_fixed_point_at_low_speed():
    """Issue 8 D4: at apex (1.2, 0.141) TD-SLIP does have a fixed point, on a branch with
    theta_dot_td > 0 and alpha < 0 (unstable).  Found by the campaign's batched
    Gauss-Newton and confirmed on the independent scalar (ODE) map."""
    import math

    from mdslip_core.analysis.stability import gait_stability
    from mdslip_core.models import paper_model
    from mdslip_core.state import Apex
    m = paper_model("TD-SLIP")
    z0, y0 = 1.2, 0.141
    fp = fixed_point(m, Apex(z0, y0), guess={"theta_td": 0.7, "alpha": -2.5})
    th, alpha = fp.theta_td, fp.controls["alpha"]
    assert fp.ok
    r = m.apex_map_reference(Apex(z0, y0), th, alpha=alpha)
    assert r.ok and math.hypot(r.apex.z / z0 - 1, r.apex.ydot / y0 - 1) <= 1e-9
    zd = -math.sqrt(2 * (z0 - math.cos(th)))
    assert -y0 * math.cos(th) - zd * math.sin(th) > 0.4   # theta_dot at touchdown > 0
    assert alpha < -2.0
    assert gait_stability(m, fp).rho > 1.5  # unstable


@pytest.mark.parametrize("name, apex", [
    ("SLIP", (1.6, 0.032)),          # root at theta 0.0085, FORWARD_REVERSAL from 0.02 on
    ("TD-SLIP", (1.3226315789473684, 0.3654736842105263)),  # Broyden crawled here
    ("TD-SLIP", (1.5831578947368420, 0.5322105263157895)),
])
def test_hard_campaign_gaits_are_found_and_hold_on_the_reference_map(name, apex):
    """ICs of the paper's grid where an earlier solver missed the fixed point: the SLIP
    bracket stepped over a root next to a failing range; the TD-SLIP Gauss-Newton's
    Broyden updates from damped steps crawled along a curved valley (now a damped step
    refreshes the Jacobian).  Each gait is checked on the independent ODE map."""
    from mdslip_core.models import paper_model
    from mdslip_core.state import Apex
    m = paper_model(name)
    fp = fixed_point(m, Apex(*apex))
    assert fp.ok
    r = m.apex_map_reference(Apex(*apex), fp.theta_td, **fp.controls)
    assert r.ok and max(abs(r.apex.z - apex[0]), abs(r.apex.ydot - apex[1])) <= 1e-9
