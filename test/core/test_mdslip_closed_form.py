"""Closed-form MD-SLIP stance (eqs 13-27) against direct integration of eqs 11-12."""
import math

import numpy as np
import pytest

from mdslip_core import MDSLIP, Apex
from mdslip_core.models.mdslip import coefficients, touchdown_state

from .reference import integrate_law

K, C = 36.0, 0.96
# (apex z, ydot, theta_td, C0, C1): B2 real (B0^2 > B1^2) and imaginary (B0^2 < B1^2) cases
CASES = [
    (1.2, 1.5, 0.35, 0.0, 0.0),
    (1.5, 2.5, 0.40, 0.0, 0.1),
    (1.3, 2.0, 0.33, 0.15, -0.05),
    (1.05, 0.3, 0.10, 0.1, -0.3),
    (1.2, 0.3, 0.20, 0.1, -0.3),
    (1.05, 0.3, 0.20, 0.1, 0.3),
]


def _law(case):
    z, yd, th, c0, c1 = case
    td = touchdown_state(Apex(z, yd), th)
    return td, MDSLIP(K, C).stance_law(td, C0=c0, C1=c1)


def test_cases_cover_real_and_imaginary_b2():
    signs = {np.sign(law.B0**2 - law.B1**2) for _, law in map(_law, CASES)}
    assert signs == {1.0, -1.0}


@pytest.mark.parametrize("case", CASES)
def test_closed_form_matches_integration(case):
    td, law = _law(case)
    assert law.failure == 0
    sol = integrate_law(K, C, td, law, 2 * law.t_liftoff)
    t_lo_num = sol.t_events[0][0]
    assert abs(t_lo_num - law.t_liftoff) <= 1e-9
    t = np.linspace(0, law.t_liftoff, 50)
    num = sol.sol(t)
    pred = law.predict(t)
    for i in range(4):
        assert np.max(np.abs(num[i] - pred[i])) <= 1e-9
    assert np.max(np.abs(sol.y_events[0][0] - np.array(law.predict(law.t_liftoff)))) <= 1e-9


@pytest.mark.parametrize("case", CASES)
def test_boundary_conditions_at_touchdown(case):
    td, law = _law(case)
    dr_act, tau = law(0.0, td.as_array())
    assert abs(tau) <= 1e-12                       # tau(0) = 0 fixes B0 (eq 22)
    assert dr_act == pytest.approx(C * td.rdot / K, abs=1e-12)  # preload c rdot_td / k (eq 14)
    assert abs(float(law.leg_force(0.0))) <= 1e-12  # leg force zero at touchdown
    assert np.allclose(law.predict(0.0), td.as_array(), atol=1e-14)


def test_paper_eq27_theta_agrees_with_our_flow():
    """Eq 27 (C1-free tanh/acot form) equals the Moebius flow whenever B2 is real."""
    for z, yd, th, c0, c1 in CASES[:3]:
        td, law = _law((z, yd, th, c0, c1))
        b2 = math.sqrt(law.B0**2 - law.B1**2)
        t = np.linspace(0.01, law.t_liftoff, 20)
        x = (b2 * td.thetadot / np.tanh(b2 * t / 2) + 2 * td.rdot * td.thetadot
             - math.sin(th)) / td.thetadot**2
        eq27 = th + 2 * np.arctan(1 / x)
        assert np.max(np.abs(eq27 - law.predict(t)[1])) <= 1e-12


def test_eq35_theta_zero_time_matches_root_of_flow():
    td, law = _law(CASES[0])
    th, thd, rd = td.theta, td.thetadot, td.rdot
    b2 = math.sqrt(law.B0**2 - law.B1**2)
    arg = (math.sin(th) - thd**2 / math.tan(th / 2) - 2 * rd * thd) / (b2 * thd)
    t_theta0 = 2 / b2 * math.atanh(1 / arg)  # acoth(x) = atanh(1/x)
    assert abs(float(law.predict(t_theta0)[1])) <= 1e-12


def test_vectorised_coefficients_match_scalar_law():
    tds = [_law(c)[0] for c in CASES]
    c0 = np.array([c[3] for c in CASES])
    c1 = np.array([c[4] for c in CASES])
    arr = coefficients(np.array([t.rdot for t in tds]), np.array([t.theta for t in tds]),
                       np.array([t.thetadot for t in tds]), K, c0, c1)
    for i, case in enumerate(CASES):
        law = _law(case)[1]
        assert np.allclose([a[i] for a in arr], [law.A0, law.A1, law.B0, law.B1], rtol=0,
                           atol=1e-15)


def test_stance_law_rejects_singular_touchdown():
    td = touchdown_state(Apex(1.2, 1.0), 0.3)
    with pytest.raises(ValueError, match="sin\\(theta_td \\+ C1\\)"):
        MDSLIP(K, C).stance_law(td, C1=-0.3)
