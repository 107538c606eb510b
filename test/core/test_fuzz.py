"""Issue 12: every public core entry under hostile floats (hypothesis).

Property: a call returns a result whose numbers are all finite, or a result carrying a
failure code, or raises ValueError.  No other exception, no ``ok`` result with a
non-finite number, no RuntimeWarning from a call that returns normally.
(The long campaign is ``benchmarks/fuzz.py``.)
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from mdslip_core import MDSLIP, SLIP, TDSLIP, Apex, CsvTerrain, PolarState, RandomTerrain  # noqa: E402
from mdslip_core.analysis.deadbeat import DeadbeatPlanner  # noqa: E402
from mdslip_core.analysis.fixed_points import fixed_point  # noqa: E402
from mdslip_core.analysis.stability import jacobian, stability_at  # noqa: E402
from mdslip_core.batch import batch_apex_map  # noqa: E402
from mdslip_core.campaigns.runner import run_chunked  # noqa: E402
from mdslip_core.terrain.shapes import Mounds, MultiSine, PiecewiseLinear  # noqa: E402
from mdslip_core.units import RobotParams, to_dimensionless, to_si  # noqa: E402
from mdslip_core.validate import all_finite  # noqa: E402

SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 1e-310, 1e308, -1e308, math.nan, math.inf, -math.inf]
FAST = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck))
SLOW = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck))


def hostile(lo, hi):
    """Floats of the box [lo, hi] mixed with every special value and any float."""
    return st.one_of(st.floats(lo, hi), st.sampled_from(SPECIAL),
                     st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True))


def run(call):
    """Call; return the result or None after a ValueError; fail on anything else or on a
    RuntimeWarning escaping a normal return."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            out = call()
        except ValueError:
            return None
    leaked = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    assert not leaked, [str(w.message) for w in leaked]
    return out


def assert_stride(res):
    if res is None:
        return
    if res.ok:
        assert int(res.failure) == 0
        assert all_finite(res.apex, res.liftoff, res.touchdown, res.toe, res.t_flight_down,
                          res.t_stance, res.t_flight_up, res.work), res
    else:
        assert int(res.failure) != 0


MODELS = st.sampled_from(["SLIP", "TDSLIP", "MDSLIP"])


def model_of(name, k, c):
    return {"SLIP": SLIP, "TDSLIP": TDSLIP, "MDSLIP": MDSLIP}[name](k, c)


def controls_of(name, a, b):
    return {"SLIP": {}, "TDSLIP": {"alpha": a}, "MDSLIP": {"C0": a, "C1": b}}[name]


@FAST
@given(MODELS, st.floats(15, 100), st.floats(0, 2), hostile(1.01, 2.0), hostile(0.03, 3.2),
       hostile(-1.5, 1.5), hostile(-1.0, 1.0), hostile(-1.0, 1.0))
def test_apex_map(name, k, c, z, ydot, theta, a, b):
    model = model_of(name, k, c)
    assert_stride(run(lambda: model.apex_map(Apex(z, ydot), theta, **controls_of(name, a, b))))


@FAST
@given(hostile(1e-3, 1e5), hostile(0.0, 1e3))
def test_model_parameters(k, c):
    m = run(lambda: MDSLIP(k, c))
    if m is not None:
        assert math.isfinite(m.k) and math.isfinite(m.c)


@FAST
@given(MODELS, hostile(1.01, 2.0), hostile(0.03, 3.2), hostile(-1.5, 1.5), hostile(-1, 1))
def test_batch_apex_map(name, z, ydot, theta, a):
    model = model_of(name, 36.0, 0.5)
    res = run(lambda: batch_apex_map(model, np.array([z, 1.2]), np.array([ydot, 1.0]),
                                     np.array([theta, 0.3]), **controls_of(name, a, 0.01)))
    if res is not None:
        ok = res.ok
        assert np.all(np.isfinite(res.z[ok])) and np.all(np.isfinite(res.ydot[ok]))
        assert np.all(res.failure[~ok] != 0)


def _touchdown():
    return st.builds(PolarState, hostile(0.6, 1.1), hostile(-1.5, 1.5), hostile(-3.0, 0.5),
                     hostile(-4.0, 1.0))


@FAST
@given(MODELS, st.floats(15, 100), st.sampled_from([0.0, 0.5]), _touchdown(),
       hostile(-1, 1), hostile(-1, 1), hostile(0.0, 1.0), _touchdown())
def test_stance_law_call_predict(name, k, c, td, a, b, t, x):
    model = model_of(name, k, c)
    law = run(lambda: model.stance_law(td, **controls_of(name, a, b)))
    if law is None:
        return
    assert int(law.failure) != 0 or math.isfinite(law.t_liftoff) and law.t_liftoff > 0
    out = run(lambda: law(t, (x.r, x.theta, x.rdot, x.thetadot)))
    if out is not None:
        assert all_finite(out)
    pred = run(lambda: law.predict(t))
    if pred is not None and not law.failure and t <= law.t_liftoff:
        assert all_finite(pred)


def test_unknown_control_is_a_value_error():
    with pytest.raises(ValueError, match="controls"):
        SLIP(36.0).stance_law(PolarState(1.0, 0.3, -1.0, -1.0), bogus=1.0)


def test_tdslip_liftoff_at_touchdown_is_no_liftoff():
    """c = 0: the leg force is zero at touchdown; the passive leg 'lifts' at t = 0 and the
    t_f secant used to start at 0 (ZeroDivisionError).  Same code as the engine."""
    model = TDSLIP(k=41.4, c=0.0)
    res = model.apex_map(Apex(1.32, 2.2), theta_td=-0.369, alpha=-1.17)
    batch = batch_apex_map(model, np.array([1.32]), np.array([2.2]), np.array([-0.369]),
                           alpha=np.array([-1.17]))
    assert not res.ok and int(res.failure) == int(batch.failure[0]) == 5  # NO_LIFTOFF
    law = model.stance_law(res.touchdown, alpha=-1.17)
    assert int(law.failure) == 5
    with pytest.raises(ValueError, match="no stance trajectory"):
        law.predict(0.1)


@SLOW
@given(st.sampled_from(["SLIP", "MDSLIP"]), hostile(1.01, 2.0), hostile(0.03, 3.2),
       hostile(1e-12, 1e-6))
def test_deadbeat(name, z, ydot, tol):
    model = model_of(name, 36.0, 0.0 if name == "SLIP" else 0.96)
    planner = run(lambda: DeadbeatPlanner(model, Apex(1.2, 1.0), tol=tol))
    if planner is None:
        return
    plan = run(lambda: planner.plan(Apex(z, ydot)))
    if plan is not None and plan.ok:
        assert all_finite(plan.theta_td, plan.controls, plan.predicted, plan.residual)


@SLOW
@given(hostile(1.01, 2.0), hostile(0.03, 3.2))
def test_fixed_point_and_stability(z, ydot):
    model = MDSLIP(36.0, 0.96)
    fp = run(lambda: fixed_point(model, Apex(z, ydot)))
    if fp is not None and fp.ok:
        assert all_finite(fp.theta_td, fp.controls, fp.residual)
    gs = run(lambda: stability_at(model, Apex(z, ydot)))
    if gs is not None:
        assert np.all(np.isfinite(gs.jacobian))


@FAST
@given(hostile(1.01, 2.0), hostile(0.03, 3.2), hostile(-1.5, 1.5), hostile(1e-7, 1e-3))
def test_jacobian(z, ydot, theta, step):
    try:
        jac = run(lambda: jacobian(SLIP(36.0), Apex(z, ydot), theta, {}, step=step))
    except ArithmeticError:  # pragma: no cover - StrideFailedError is a ValueError
        raise
    if jac is not None:
        assert np.all(np.isfinite(jac))


def assert_terrain(t):
    if t is None:
        return
    assert all_finite(t.zmin, t.zmax)
    assert t.resolution > 0.0  # inf for a profile without features
    assert np.all(np.isfinite(t.height(np.array([0.0, 0.37, 5.0]))))


@FAST
@given(hostile(0.5, 16.0), st.lists(st.integers(-3, 20000), min_size=1, max_size=3),
       hostile(0.0, 0.3), hostile(-0.5, 0.5))
def test_multisine(period, harmonics, amp, offset):
    assert_terrain(run(lambda: MultiSine(period, harmonics, [amp] * len(harmonics),
                                         offset=offset)))


@FAST
@given(hostile(0.5, 16.0), hostile(0.0, 8.0), hostile(0.05, 0.8), hostile(-0.5, 0.5),
       hostile(-0.5, 0.5))
def test_mounds(period, centre, width, height, base):
    assert_terrain(run(lambda: Mounds(period, [centre], [width], [height], base)))


@FAST
@given(hostile(0.0, 8.0), hostile(-0.5, 0.5), hostile(-0.5, 0.5))
def test_piecewise_and_csv(y1, z0, z1):
    assert_terrain(run(lambda: PiecewiseLinear([0.0, y1, 2 * y1], [z0, z1, z0])))
    assert_terrain(run(lambda: CsvTerrain([0.0, y1], [z0, z1])))


@SLOW
@given(hostile(-0.2, 0.2), hostile(0.0, 0.01), hostile(0.5, 4.0), hostile(0.005, 0.05))
def test_random_terrain(mean, variance, corner, dy):
    assert_terrain(run(lambda: RandomTerrain(mean, variance, corner, seed=1, period=8.0,
                                             dy=dy)))


@FAST
@given(hostile(1.0, 50.0), hostile(0.3, 2.0), hostile(1e2, 1e5), hostile(0.0, 100.0),
       hostile(1.0, 20.0), hostile(-1e3, 1e3))
def test_units(mass, r0, stiffness, damping, g, value):
    p = run(lambda: RobotParams(mass, r0, stiffness, damping, g))
    if p is None:
        return
    assert all_finite(p.k, p.c, p.time, p.velocity, p.force, p.energy)
    for q in ("time", "force", "power", "angular_velocity"):
        for f in (to_si, to_dimensionless):
            out = run(lambda f=f, q=q: f(value, q, p))
            if out is not None:
                assert math.isfinite(out)


def _columns(table):
    return {k: np.asarray(v) for k, v in table.items()}


@FAST
@given(st.one_of(st.integers(-2, 5), st.sampled_from([1.5, math.nan, math.inf, True])),
       st.integers(0, 4), st.sampled_from([None, 1, 0, 2.5, math.nan]))
def test_run_chunked(chunk_size, rows, workers):
    table = {"a": np.arange(rows, dtype=float), "b": np.ones(rows)}
    if workers not in (None, 1):
        res = run(lambda: run_chunked(_columns, table, chunk_size=chunk_size, workers=workers))
        assert res is None  # refused (0, 2.5, nan) or ... 2 processes are not run here
        return
    res = run(lambda: run_chunked(_columns, table, chunk_size=chunk_size, workers=1))
    if res is not None:
        assert set(res) == {"a", "b"} and res["a"].size == rows


def test_run_chunked_refuses_ragged_and_2d():
    with pytest.raises(ValueError):
        run_chunked(_columns, {"a": np.zeros(3), "b": np.zeros(2)}, workers=1)
    with pytest.raises(ValueError):
        run_chunked(_columns, {"a": np.zeros((3, 2))}, workers=1)


CSV_CASES = {
    "empty": (b"", None),
    "header_only": (b"y,z\n", None),
    "binary": (b"\x00\x01\xff\xfe\x89PNG\r\n", None),
    "nan": (b"y,z\n0,0\n1,nan\n2,0\n", 3),
    "unsorted": (b"y,z\n0,0\n2,0.1\n1,0\n", 4),
    "duplicate_y": (b"y,z\n0,0\n1,0.1\n1,0.2\n", 4),
}


@pytest.mark.parametrize("case", sorted(CSV_CASES))
def test_malformed_csv_names_file_and_line(tmp_path, case):
    data, line = CSV_CASES[case]
    path = tmp_path / f"{case}.csv"
    path.write_bytes(data)
    with pytest.raises(ValueError) as err:
        CsvTerrain.from_file(path)
    msg = str(err.value)
    assert path.name in msg, msg
    if line is not None:
        assert f"{path.name}:{line}:" in msg or f"line {line}" in msg, msg


# --------------------------------------------------------------------------- every entry
# The campaign's generators (benchmarks/fuzz.py), bounded: every public entry of the
# issue (apex_map / batch_apex_map of every model incl. ActiveSLIP, stance_law and the
# law's call / predict, DeadbeatPlanner, fixed_point, jacobian, stability_at,
# gait_stability, spectral_measure / is_stable, stability_map, terrain constructors and
# height, CsvTerrain.from_file, units, run_chunked, the engine's wrappers), floats drawn
# from the box mixed with +-0, subnormals, +-1e308, NaN, +-inf and any float.
from benchmarks import fuzz  # noqa: E402

ENTRY_EXAMPLES = {"apex_map": 80, "batch_apex_map": 50, "stance_law": 40, "law_call": 50,
                  "law_predict": 50, "deadbeat": 15, "fixed_point": 10, "stability": 15,
                  "terrain": 100, "csv_file": 30, "units": 100, "campaign": 30, "engine": 50}


def test_every_entry_is_in_the_ci_subset():
    assert set(ENTRY_EXAMPLES) == set(fuzz.GENERATORS)


@pytest.mark.parametrize("entry", sorted(ENTRY_EXAMPLES))
def test_fuzz_entry(entry):
    """No crash (the harness's classification) and no RuntimeWarning from a normal return."""
    fuzz.hypothesis_test(entry, max_examples=ENTRY_EXAMPLES[entry], raise_on_crash=True,
                         derandomize=True)()
