"""Energy bookkeeping: E_next - E = leg + hip - damping - unload for every model."""
import pytest

from mdslip_core import MDSLIP, SLIP, TDSLIP, ActiveSLIP, Apex

APEX = Apex(1.2, 1.5)


@pytest.fixture(params=["apex_map", "apex_map_reference"])
def stride(request):
    """Both paths of the scalar map: the engine (``apex_map``) and the Python reference."""
    return lambda model, *args, **kw: getattr(model, request.param)(*args, **kw)


def _balance(res, apex=APEX):
    w = res.work
    return res.apex.energy - apex.energy - (w["leg"] + w["hip"] - w["damping"] - w["unload"])


@pytest.mark.parametrize("theta", [0.25, 0.35, 0.45])
def test_conservative_slip_conserves_energy(theta, stride):
    res = stride(SLIP(36.0, 0.0), APEX, theta)
    assert res.ok
    assert abs(res.apex.energy - APEX.energy) <= 1e-9


def test_dissipative_slip_loses_exactly_the_damping_work(stride):
    res = stride(SLIP(36.0, 0.96), APEX, 0.35)
    assert res.ok and res.work["damping"] > 0.1
    # unload: spring energy (c rdot_lo)^2/(2k) still stored when F = 0 at liftoff
    assert res.work["unload"] == pytest.approx((0.96 * res.liftoff.rdot) ** 2 / 72, rel=1e-12)
    assert abs(_balance(res)) <= 1e-9


def test_tdslip_energy_and_torque_zero_at_liftoff(stride):
    m = TDSLIP(36.0, 0.96)
    res = stride(m, APEX, 0.35, alpha=0.5)
    assert res.ok and res.work["hip"] > 0  # alpha > 0 injects energy (tau theta_dot > 0)
    assert abs(_balance(res)) <= 1e-9
    law = m.stance_law(res.touchdown, alpha=0.5)
    assert law.t_f == pytest.approx(law.t_liftoff, abs=1e-11)  # self-consistent t_f
    assert abs(law.torque(law.t_liftoff)) <= 1e-10
    assert law.torque(0.0) == pytest.approx(0.5 / res.touchdown.thetadot, rel=1e-14)  # eq 10


@pytest.mark.parametrize("c0,c1", [(0.0, 0.0), (0.2, 0.1), (-0.1, -0.05)])
def test_mdslip_energy_balance(c0, c1, stride):
    res = stride(MDSLIP(36.0, 0.96), APEX, 0.36, C0=c0, C1=c1)
    assert res.ok
    assert abs(_balance(res)) <= 1e-10


def test_active_slip_is_symmetric_and_balances():
    res = ActiveSLIP(36.0, 0.96).apex_map(APEX, 0.35)  # the Python path (no engine)
    assert res.ok
    assert res.apex.z == pytest.approx(APEX.z, abs=1e-10)
    assert res.apex.ydot == pytest.approx(APEX.ydot, abs=1e-10)
    assert abs(_balance(res)) <= 1e-5  # work terms from second-order quadrature
