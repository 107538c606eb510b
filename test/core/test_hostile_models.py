"""Issue 12 regressions, models and analysis: one test per root cause the core fuzz found
(``benchmarks/fuzz.py``; the reproducers are its minimised ones).  Each asserts the
documented contract (a finite result, a failure code, or a ValueError naming the field),
and failed before its fix."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, TDSLIP, ActiveSLIP, Apex, Failure, Flat, PolarState
from mdslip_core.analysis.deadbeat import DeadbeatPlanner
from mdslip_core.analysis.stability import spectral_measure
from mdslip_core.batch import batch_apex_map
from mdslip_core.validate import all_finite


@pytest.fixture(autouse=True)
def _no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


@pytest.mark.parametrize("eig, neutral, match", [
    ([], False, ">= 1 values"), ([-0.0], True, ">= 2 values"),
    ([0.5, math.nan], False, "real parts"), ([complex(0.1, math.inf)], False, "imaginary"),
    ([1e308, 0.0], True, "real parts"), (np.zeros((2, 2)), False, "1-D"),
])
def test_spectral_measure_refuses_empty_or_nonfinite(eig, neutral, match):
    """Was: NaN (empty after dropping the neutral eigenvalue, or a NaN eigenvalue)."""
    with pytest.raises(ValueError, match=f"^eigenvalues.*{match}"):
        spectral_measure(np.asarray(eig), neutral)
    assert spectral_measure(np.array([1.0, 0.3 + 0.4j]), True) == pytest.approx(0.5)


@pytest.mark.parametrize("theta", [5e-324, 1e-300, 1e-20, -5e-324])
def test_active_slip_near_vertical_touchdown(theta):
    """Was: A = 2 rdot / sin(theta) overflowed, NaN reached brentq (accidental
    ValueError 'function value is NaN')."""
    res = ActiveSLIP(k=92.2, c=1.99).apex_map(Apex(z=1.036, ydot=0.195), theta_td=theta,
                                              terrain=Flat())
    assert res.failure != Failure.NONE


def test_tdslip_huge_torque_is_invalid_control():
    """Was: tau0 = alpha / thetadot_td with thetadot_td ~ 0 made the state overflow and
    math.cos(inf) raise 'math domain error'; now |tau0| > TAU0_MAX = 1e4 is
    INVALID_CONTROL, in the scalar model and in the compiled engine alike."""
    m = TDSLIP(k=64.7, c=1.85)
    res = m.apex_map(Apex(z=1.555, ydot=-0.0), theta_td=5e-324, terrain=Flat(-0.157),
                     alpha=-0.436)
    assert res.failure == Failure.INVALID_CONTROL
    law = m.stance_law(PolarState(1.0, 0.3, -1.0, -1e-5), alpha=0.5)
    assert law.failure == Failure.INVALID_CONTROL
    b = batch_apex_map(m, np.array([1.555, 1.3]), np.array([0.0, 1.0]),
                       np.array([1e-300, 0.3]), alpha=np.array([1.0, 0.1]))
    assert b.failure[0] == Failure.INVALID_CONTROL
    assert b.failure[1] == m.apex_map(Apex(1.3, 1.0), 0.3, alpha=0.1).failure


def test_tdslip_secant_never_tries_nonpositive_tf():
    """Was: the secant's first iterate t_f <= 0 reached the ramp tau0 (1 - t/t_f):
    ZeroDivisionError."""
    law = TDSLIP(k=31.7, c=0.317).stance_law(
        PolarState(0.873, -0.4733, -1e-300, 0.5), alpha=-2.0)
    assert law.failure != Failure.NONE or math.isfinite(law.t_liftoff)
    if law.failure == Failure.NONE:
        assert all_finite(law.predict(np.array([0.0, law.t_liftoff])))


@pytest.mark.parametrize("r", [5e-324, 1e-300, 9.9e-7])
def test_touchdown_leg_length_below_range_refused(r):
    """Was: r = 5e-324 hung the stance integrator (> 5 s: 1/r overflows); r must be in
    [1e-6, 10]."""
    with pytest.raises(ValueError, match=r"^touchdown\.r must be finite and in \[1e-06, 10"):
        SLIP(k=38.9, c=0.0).stance_law(PolarState(r, 5e-324, -5e-324, -1.48))
    law = SLIP(k=38.9, c=0.0).stance_law(PolarState(1e-6, 5e-324, -5e-324, -1.48))
    assert int(law.failure) >= 0


def test_deadbeat_singular_jacobian_is_a_failed_plan():
    """Was: numpy LinAlgError (SVD did not converge) from the Gauss-Newton step on a
    non-finite Jacobian; now the plan reports failure."""
    plan = DeadbeatPlanner(MDSLIP(k=16.56, c=0.1723), Apex(z=5e-324, ydot=3.038, y=-8.0),
                           terrain=None, mode="blind").plan(Apex(z=1.389, ydot=2.136, y=1.86))
    assert not plan.ok and all_finite(plan.predicted)


@pytest.mark.parametrize("kw, field", [
    (dict(z=1e308), "z"), (dict(y=-1e308), "y"), (dict(k=9.3e21), "k"), (dict(ydot=101.0), "ydot"),
    (dict(C1=1.5707963267948966), "C1"), (dict(c=1e4), "c"),
])
def test_engine_wrappers_take_the_model_ranges(kw, field):
    """Was: batch_mdslip(z=1e308, y=-1e308, k=9e21, ...) never returned (a compiled loop,
    beyond the reach of any alarm); the engine accepted any finite value.  Now its
    wrappers refuse what the scalar models refuse, naming the field."""
    from mdslip_core.engine import batch_mdslip, mdslip_stride, run_strides

    args = dict(z=1.2, ydot=1.0, theta_td=0.3, k=36.0, c=0.1, C0=0.0, C1=0.0, y=0.0) | kw
    for fn in (mdslip_stride, batch_mdslip):
        with pytest.raises(ValueError, match=f"^{field} must be"):
            fn(**args)
    with pytest.raises(ValueError, match=f"^{field} must be"):
        run_strides(n_strides=2, **args)


@pytest.mark.parametrize("zs, ydots, field", [
    ([], [math.nan, 1.4], "ydot_values"), ([1e308], [1.0], "z_values"),
    ([1.2], [[1.0]], "ydot_values"), ([math.inf], [], "z_values"),
])
def test_stability_map_refuses_bad_grids(zs, ydots, field):
    """Was: the grid was echoed unvalidated (a returned map with ydot = nan)."""
    from mdslip_core.analysis.stability import stability_map

    with pytest.raises(ValueError, match=f"^{field} must be"):
        stability_map("MD-SLIP", zs, ydots, workers=1)


def test_law_with_zero_stance_is_no_flight():
    """Was: a SLIP law with failure NONE and t_liftoff = 0 (the leg extends at once: no
    compression); apex_map calls that stride NO_FLIGHT, and so does the law now."""
    m = SLIP(k=43.08, c=0.0)
    td = PolarState(1.0, -0.8480653119331892, -0.01147478696345472, -1.875723478904454)
    assert m.stance(td).t_lo == 0.0
    assert m.stance_law(td).failure == Failure.NO_FLIGHT
