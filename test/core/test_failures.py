"""Each documented failure reason produced by a constructed case."""
import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, Apex, Failure, Terrain
from mdslip_core.terrain import Flat


@pytest.fixture(params=["apex_map", "apex_map_reference"])
def stride(request):
    """Both paths of the scalar map: the engine (``apex_map``) and the Python reference."""
    return lambda model, *args, **kw: getattr(model, request.param)(*args, **kw)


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


def test_apex_below_touchdown(stride):
    assert stride(SLIP(36), Apex(0.9, 1.0), 0.2).failure == Failure.APEX_BELOW_TOUCHDOWN


def test_body_hits_ground_when_leg_collapses(stride):
    # a very soft leg cannot stop a high drop: r reaches 0
    assert stride(SLIP(0.5), Apex(3.0, 0.0), 0.0).failure == Failure.BODY_HIT_GROUND


def test_body_hits_raised_terrain(stride):
    # stride from y = 0: the toe lands before the block, the body passes over y in (0.45, 0.8)
    res = stride(MDSLIP(36.0, 0.96), Apex(1.1, 1.0), 0.3, terrain=Wall())
    assert res.failure == Failure.BODY_HIT_GROUND


def test_leg_passes_horizontal(stride):
    # slow forward speed, steep touchdown angle: the body falls back over the toe
    assert stride(SLIP(36), Apex(1.2, 0.05), 1.2).failure == Failure.LEG_HORIZONTAL


def test_forward_reversal(stride):
    res = stride(SLIP(36), Apex(1.2, 0.3), 0.6)
    assert res.failure == Failure.FORWARD_REVERSAL
    assert res.liftoff is not None


def test_no_liftoff_within_horizon(stride):
    m = MDSLIP(36.0, 0.96)
    m.stance_horizon = 0.05
    assert stride(m, Apex(1.2, 1.5), 0.35).failure == Failure.NO_LIFTOFF
    s = SLIP(36.0)
    s.stance_horizon = 0.05
    assert stride(s, Apex(1.2, 1.5), 0.35).failure == Failure.NO_LIFTOFF


def test_no_flight_when_the_leg_cannot_compress(stride):
    # toe placed behind the body at high speed: rdot_td > 0, the spring never loads
    assert stride(SLIP(36), Apex(1.0, 3.0), -0.3).failure == Failure.NO_FLIGHT


def test_invalid_control_singular_b0(stride):
    res = stride(MDSLIP(36.0, 0.96), Apex(1.2, 1.5), 0.3, C1=-0.3)
    assert res.failure == Failure.INVALID_CONTROL


def test_no_touchdown_over_a_pit(stride):
    assert stride(SLIP(36), Apex(1.2, 1.0), 0.3, terrain=Pit()).failure == Failure.NO_TOUCHDOWN


@pytest.mark.parametrize("field,kwargs,match", [
    ("theta_td", dict(theta_td=2.0), "theta_td"),
    ("apex.z", dict(apex=Apex(float("nan"), 1.0)), "apex.z"),
    ("apex.ydot", dict(apex=Apex(1.2, -1.0)), "apex.ydot"),
    ("C0", dict(C0=float("inf")), "C0"),
])
def test_bad_input_names_the_field(field, kwargs, match, stride):
    args = dict(apex=Apex(1.2, 1.5), theta_td=0.3) | kwargs
    with pytest.raises(ValueError, match=match):
        stride(MDSLIP(36.0, 0.96), **args)


def test_unknown_control_is_rejected(stride):
    with pytest.raises(ValueError, match="alpha"):
        stride(MDSLIP(36.0), Apex(1.2, 1.5), 0.3, alpha=1.0)
    with pytest.raises(ValueError, match="k must be"):
        SLIP(-1.0)
    with pytest.raises(ValueError, match="flat terrain height"):
        Flat(float("nan"))
