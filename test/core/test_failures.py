"""Each documented failure reason produced by a constructed case."""
import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, Apex, Failure, Terrain
from mdslip_core.terrain import Flat


class Pit(Terrain):
    """Ground far below: the toe never meets it within the flight horizon."""

    resolution = 1.0

    def height(self, y):
        return np.full_like(np.asarray(y, float), -1e6)


class Wall(Terrain):
    """Level ground with a tall block the body runs into during stance."""

    zmin, zmax, resolution = 0.0, 2.0, 0.01

    def height(self, y):
        y = np.asarray(y, float)
        return np.where((y > 0.45) & (y < 0.8), 2.0, 0.0)


def test_apex_below_touchdown():
    assert SLIP(36).apex_map(Apex(0.9, 1.0), 0.2).failure == Failure.APEX_BELOW_TOUCHDOWN


def test_body_hits_ground_when_leg_collapses():
    # a very soft leg cannot stop a high drop: r reaches 0
    assert SLIP(0.5).apex_map(Apex(3.0, 0.0), 0.0).failure == Failure.BODY_HIT_GROUND


def test_body_hits_raised_terrain():
    # stride from y = 0: the toe lands before the block, the body passes over y in (0.45, 0.8)
    res = MDSLIP(36.0, 0.96).apex_map(Apex(1.1, 1.0), 0.3, terrain=Wall())
    assert res.failure == Failure.BODY_HIT_GROUND


def test_leg_passes_horizontal():
    # slow forward speed, steep touchdown angle: the body falls back over the toe
    assert SLIP(36).apex_map(Apex(1.2, 0.05), 1.2).failure == Failure.LEG_HORIZONTAL


def test_forward_reversal():
    res = SLIP(36).apex_map(Apex(1.2, 0.3), 0.6)
    assert res.failure == Failure.FORWARD_REVERSAL
    assert res.liftoff is not None


def test_no_liftoff_within_horizon():
    m = MDSLIP(36.0, 0.96)
    m.stance_horizon = 0.05
    assert m.apex_map(Apex(1.2, 1.5), 0.35).failure == Failure.NO_LIFTOFF
    s = SLIP(36.0)
    s.stance_horizon = 0.05
    assert s.apex_map(Apex(1.2, 1.5), 0.35).failure == Failure.NO_LIFTOFF


def test_no_flight_when_the_leg_cannot_compress():
    # toe placed behind the body at high speed: rdot_td > 0, the spring never loads
    assert SLIP(36).apex_map(Apex(1.0, 3.0), -0.3).failure == Failure.NO_FLIGHT


def test_invalid_control_singular_b0():
    res = MDSLIP(36.0, 0.96).apex_map(Apex(1.2, 1.5), 0.3, C1=-0.3)
    assert res.failure == Failure.INVALID_CONTROL


def test_no_touchdown_over_a_pit():
    assert SLIP(36).apex_map(Apex(1.2, 1.0), 0.3, terrain=Pit()).failure == Failure.NO_TOUCHDOWN


@pytest.mark.parametrize("field,kwargs,match", [
    ("theta_td", dict(theta_td=2.0), "theta_td"),
    ("apex.z", dict(apex=Apex(float("nan"), 1.0)), "apex.z"),
    ("apex.ydot", dict(apex=Apex(1.2, -1.0)), "apex.ydot"),
    ("C0", dict(C0=float("inf")), "C0"),
])
def test_bad_input_names_the_field(field, kwargs, match):
    args = dict(apex=Apex(1.2, 1.5), theta_td=0.3) | kwargs
    with pytest.raises(ValueError, match=match):
        MDSLIP(36.0, 0.96).apex_map(**args)


def test_unknown_control_is_rejected():
    with pytest.raises(ValueError, match="alpha"):
        MDSLIP(36.0).apex_map(Apex(1.2, 1.5), 0.3, alpha=1.0)
    with pytest.raises(ValueError, match="k must be"):
        SLIP(-1.0)
    with pytest.raises(ValueError, match="flat terrain height"):
        Flat(float("nan"))
