"""SLIP against published analytic results."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from mdslip_core import SLIP, Apex
from mdslip_core.models.slip import integrate_stance
from mdslip_core.state import PolarState


@pytest.mark.parametrize("k,z", [(20.0, 1.1), (36.0, 1.5), (80.0, 2.0)])
def test_vertical_bouncing_contact_time(k, z):
    """Blickhan (1989), J. Biomech. 22:1217, vertical spring-mass bouncing.

    Contact time of a linear spring-mass touching down at speed v:
    t_c = (2/w)(pi - atan(v w / g)), w = sqrt(k/m); dimensionless g = 1.
    The apex returns to itself (conservative)."""
    res = SLIP(k, 0.0).apex_map(Apex(z, 0.0), 0.0)
    v, w = math.sqrt(2 * (z - 1)), math.sqrt(k)
    assert res.ok
    assert res.t_stance == pytest.approx(2 / w * (math.pi - math.atan(v * w)), abs=1e-9)
    assert res.apex.z == pytest.approx(z, abs=1e-9)
    assert res.apex.ydot == 0.0


@pytest.mark.parametrize("theta,rdot,thetadot", [(0.3, -1.0, -1.2), (0.5, -0.6, -2.0)])
def test_gravity_free_sweep_angle(theta, rdot, thetadot):
    """Ghigliazza, Altendorfer, Holmes & Koditschek (2003), SIAM J. Appl. Dyn. Syst. 2:187.

    Without gravity the stance is a central-force problem: angular momentum p = r^2 th'
    and H = r'^2/2 + p^2/(2 r^2) + k (1 - r)^2/2 are conserved, and the leg sweeps
    dth = 2 int_{r_b}^{1} p / (r^2 sqrt(2 H - p^2/r^2 - k (1 - r)^2)) dr."""
    k = 36.0
    out = integrate_stance(k, 0.0, PolarState(1.0, theta, rdot, thetadot), gravity=0.0)
    p = thetadot
    h = 0.5 * rdot**2 + 0.5 * p**2

    # r^2 (2H - p^2/r^2 - k (1 - r)^2) is a quartic P(r); factor out its root r_b
    poly = np.polysub(np.polymul([2 * h], [1, 0, 0]), [p**2])
    poly = np.polysub(poly, np.polymul([k], np.polymul([1, -1, 0], [1, -1, 0])))
    roots = np.roots(poly)
    r_b = max(x.real for x in roots if abs(x.imag) < 1e-12 and x.real < 1)
    q, _ = np.polydiv(poly, [1, -r_b])
    # with r = r_b + (1 - r_b) s^2 the integrand is smooth on [0, 1]
    def f(s):
        r = r_b + (1 - r_b) * s * s
        return 2 * (1 - r_b) * p / (r * math.sqrt((1 - r_b) * np.polyval(q, r)))

    sweep = 2 * quad(f, 0, 1, epsabs=1e-13, epsrel=1e-13)[0]
    assert out.liftoff.theta - theta == pytest.approx(sweep, abs=1e-6)
    assert out.liftoff.r == pytest.approx(1.0, abs=1e-10)
    assert out.liftoff.rdot == pytest.approx(-rdot, abs=1e-9)
