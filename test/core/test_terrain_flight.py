"""Flight maps and terrain contact: geometry and translation invariance."""
import math

import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, Apex, Flat, Terrain
from mdslip_core.models.flight import apex_to_touchdown


class Ramp(Terrain):
    """Sloped ground z = slope * y (a non-Flat terrain, located by root search)."""

    zmin, resolution = -10.0, 0.05

    def __init__(self, slope):
        self.slope = slope

    def height(self, y):
        return self.slope * np.asarray(y, float)


class Level(Terrain):
    """Constant height through the generic (non-Flat) root search path."""

    resolution = 0.05

    def __init__(self, h):
        self.h = h
        self.zmin = self.zmax = h

    def height(self, y):
        return np.full_like(np.asarray(y, float), self.h)


@pytest.mark.parametrize("h", [-0.15, 0.0, 0.1])
def test_raised_or_lowered_ground_shifts_touchdown(h):
    apex, th = Apex(1.4, 1.2), 0.3
    t, y, z, *_ , fail = apex_to_touchdown(apex, th, Flat(h))
    assert fail == 0
    assert t == pytest.approx(math.sqrt(2 * (apex.z - math.cos(th) - h)), rel=1e-15)
    assert z == pytest.approx(h + math.cos(th), abs=1e-15)
    assert y == pytest.approx(apex.ydot * t, rel=1e-15)


@pytest.mark.parametrize("h", [-0.1, 0.07])
def test_stride_is_invariant_under_vertical_translation(h):
    m = MDSLIP(36.0, 0.96)
    a = m.apex_map(Apex(1.3, 1.7), 0.36, C0=0.05)
    b = m.apex_map(Apex(1.3 + h, 1.7), 0.36, terrain=Flat(h), C0=0.05)
    c = m.apex_map(Apex(1.3 + h, 1.7), 0.36, terrain=Level(h), C0=0.05)
    for other in (b, c):
        assert other.apex.z - h == pytest.approx(a.apex.z, abs=1e-12)
        assert other.apex.ydot == pytest.approx(a.apex.ydot, abs=1e-12)
        assert other.apex.y == pytest.approx(a.apex.y, abs=1e-12)


def test_ramp_touchdown_satisfies_contact_condition():
    apex, th = Apex(1.5, 1.0), 0.3
    t, y, z, yd, zd, y_toe, z_toe, fail = apex_to_touchdown(apex, th, Ramp(0.1))
    assert fail == 0
    assert z_toe == pytest.approx(0.1 * y_toe, abs=1e-13)   # toe on the ground
    assert y_toe - y == pytest.approx(math.sin(th), abs=1e-15)
    # uphill contact happens earlier than on flat ground at z = 0
    assert t < math.sqrt(2 * (apex.z - math.cos(th)))


def test_trajectory_is_continuous_and_on_the_ground_in_stance():
    res = SLIP(36.0, 0.0).apex_map(Apex(1.2, 1.5), 0.35, trajectory=True)
    tr = res.trajectory
    assert np.all(np.diff(tr["t"]) >= 0)
    step = np.hypot(np.diff(tr["y"]), np.diff(tr["z"]))
    assert step.max() < 0.1  # no jumps between phases
    st = tr["phase"] == 1
    leg = np.hypot(tr["y"][st] - res.toe[0], tr["z"][st] - res.toe[1])
    assert leg.max() <= 1.0 + 1e-9  # the leg never stretches beyond rest length (c = 0)
    assert tr["z"][-1] == pytest.approx(res.apex.z, abs=1e-12)
