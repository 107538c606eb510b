"""Symmetric MD-SLIP gaits (C0 = C1 = 0, t_b = t_theta0, eqs 34-36) are fixed points."""
import math

import numpy as np
import pytest

from mdslip_core import MDSLIP, Apex
from mdslip_core.models.mdslip import touchdown_state


@pytest.mark.parametrize("z,yd", [(1.2, 1.5), (1.05, 0.6), (1.8, 3.0), (1.5, 2.3)])
def test_symmetric_theta_td_returns_the_apex(z, yd):
    m = MDSLIP(36.0, 0.96)
    apex = Apex(z, yd)
    th = m.symmetric_theta_td(apex)
    assert 0 < th < math.pi / 2
    res = m.apex_map(apex, th)
    assert res.ok
    assert abs(res.apex.z - z) <= 1e-8 and abs(res.apex.ydot - yd) <= 1e-8
    # symmetric stance: theta odd, r even about the bottom (eq 36: t_s = 2 t_b)
    td, lo = res.touchdown, res.liftoff
    assert lo.theta == pytest.approx(-td.theta, abs=1e-9)
    assert lo.rdot == pytest.approx(-td.rdot, abs=1e-9)
    assert lo.thetadot == pytest.approx(td.thetadot, abs=1e-9)
    assert res.t_stance == pytest.approx(2 * m.bottom_time(td), abs=1e-9)


def test_theta_td_grows_with_speed_like_fig5():
    """Fig 5: the symmetric touchdown angle increases with apex speed."""
    m = MDSLIP(36.0, 0.96)
    ths = [m.symmetric_theta_td(Apex(1.5, v)) for v in (0.5, 1.0, 2.0, 3.0)]
    assert np.all(np.diff(ths) > 0)


def test_damping_is_cancelled_by_the_law():
    """The closed-form stance does not depend on c (only dr_act does)."""
    apex = Apex(1.3, 1.8)
    th = MDSLIP(36.0, 0.0).symmetric_theta_td(apex)
    a = MDSLIP(36.0, 0.0).apex_map(apex, th, C0=0.1, C1=0.05)
    b = MDSLIP(36.0, 2.0).apex_map(apex, th, C0=0.1, C1=0.05)
    assert a.apex.z == pytest.approx(b.apex.z, abs=1e-12)
    td = touchdown_state(apex, th)
    la, lb = MDSLIP(36.0, 0.0).stance_law(td), MDSLIP(36.0, 2.0).stance_law(td)
    assert lb(0.1, la.predict(0.1))[0] - la(0.1, la.predict(0.1))[0] == pytest.approx(
        2.0 * float(la.predict(0.1)[2]) / 36.0, abs=1e-12)
