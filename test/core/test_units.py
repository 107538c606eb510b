"""SI <-> dimensionless conversions (Table 1)."""
import math

import numpy as np
import pytest

from mdslip_core.units import RobotParams, to_dimensionless, to_si

QUANTITIES = ["time", "length", "velocity", "acceleration", "angle", "angular_velocity",
              "force", "energy", "torque"]


@pytest.mark.parametrize("q", QUANTITIES)
def test_round_trip(q):
    p = RobotParams(mass=7.3, rest_length=0.42, stiffness=2500.0, damping=12.0)
    x = np.array([-1.5, 0.0, 0.3, 2.0])
    assert np.allclose(to_dimensionless(to_si(x, q, p), q, p), x, rtol=1e-15, atol=0)


def test_table1_definitions():
    m, r0, g, kb, cb = 12.0, 0.8, 9.81, 4000.0, 30.0
    p = RobotParams(m, r0, kb, cb, g)
    assert p.k == pytest.approx(kb * r0 / (m * g), rel=1e-15)
    assert p.c == pytest.approx(cb * math.sqrt(r0 / g) / m, rel=1e-15)
    assert to_dimensionless(3.0, "torque", p) == pytest.approx(3.0 / (m * g * r0), rel=1e-15)
    assert to_dimensionless(2.0, "velocity", p) == pytest.approx(2.0 / math.sqrt(g * r0))
    assert to_dimensionless(2.0, "angular_velocity", p) == pytest.approx(2.0 * math.sqrt(r0 / g))


def test_from_dimensionless_realises_k_and_c():
    p = RobotParams.from_dimensionless(36.0, 0.96, mass=20.0, rest_length=0.9)
    assert p.k == pytest.approx(36.0, rel=1e-14) and p.c == pytest.approx(0.96, rel=1e-14)
    # damping ratio of the paper: zeta = c / (2 sqrt(k)) = 0.08
    assert p.c / (2 * math.sqrt(p.k)) == pytest.approx(0.08, rel=1e-12)


def test_energy_scale_is_consistent_with_mechanics():
    """A dimensionless apex energy z + ydot^2/2 converts to m g z + m v^2/2 in SI."""
    p = RobotParams(mass=5.0, rest_length=0.5)
    z, yd = 1.3, 1.7
    e_si = p.mass * p.gravity * to_si(z, "length", p) + 0.5 * p.mass * to_si(yd, "velocity", p) ** 2
    assert to_si(z + 0.5 * yd**2, "energy", p) == pytest.approx(e_si, rel=1e-14)


@pytest.mark.parametrize("field", ["mass", "rest_length", "stiffness", "gravity"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_parameters_are_rejected(field, bad):
    with pytest.raises(ValueError, match=rf"{field} must be finite and in \["):
        RobotParams(**{field: bad})


def test_negative_damping_and_unknown_quantity_rejected():
    with pytest.raises(ValueError, match=r"damping must be finite and in \[0(\.0)?, 1"):
        RobotParams(damping=-0.1)
    with pytest.raises(ValueError, match="quantity must be one of"):
        to_si(1.0, "furlongs", RobotParams())
