"""``model.apex_map`` runs the compiled engine (issue 8, item 1).

Where the engine can run a stride, ``model.apex_map`` has exactly the bits of
``batch_apex_map`` (every field of the StrideResult), and it agrees with the Python
reference ``model.apex_map_reference`` (scipy / closed form) to the documented
tolerances with identical failure codes.  Elsewhere (a trajectory, ActiveSLIP, model
subclasses, terrains the engine cannot encode) ``model.apex_map`` is the reference.
"""
import math

import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, TDSLIP, ActiveSLIP, Apex, Terrain, paper_terrain
from mdslip_core.batch import batch_apex_map
from mdslip_core.models.torque_off import MDSLIPTorqueOff
from mdslip_core.terrain import FLAT

N = 300  #: random strides per model and terrain
MODELS = {"SLIP": SLIP(36.0, 0.0), "dSLIP": SLIP(36.0, 0.96), "TD-SLIP": TDSLIP(36.0, 0.96),
          "MD-SLIP": MDSLIP(36.0, 0.96)}
TERRAINS = {"flat": FLAT, "paper3": paper_terrain(3), "paper6": paper_terrain(6)}
#: engine vs reference, relative (absolute below 1): the engine's documented agreement
TOL = {"SLIP": 1e-12, "dSLIP": 1e-12, "TD-SLIP": 1e-8, "MD-SLIP": 1e-12}
WORK = ("leg", "hip", "damping", "unload", "positive")


@pytest.fixture(scope="module")
def box():
    """Inputs in the paper's box: z in [1.01, 2], ydot in [0.032, 3.2], theta_td the
    MD-SLIP symmetric angle +- 0.2 (U(0.1, 0.7) where it does not exist), C0, C1 in
    +-0.3, alpha in [-0.3, 0.8], apex y in [0, 8)."""
    rng = np.random.default_rng(8)
    z, yd = rng.uniform(1.01, 2.0, N), rng.uniform(0.032, 3.2, N)
    sym = np.array([MDSLIP(36.0, 0.96).symmetric_theta_td(Apex(z[i], yd[i]), 100)
                    for i in range(N)])
    centre = np.where(np.isfinite(sym), sym, rng.uniform(0.1, 0.7, N))
    return {"z": z, "ydot": yd, "theta_td": centre + rng.uniform(-0.2, 0.2, N),
            "y": rng.uniform(0.0, 8.0, N), "C0": rng.uniform(-0.3, 0.3, N),
            "C1": rng.uniform(-0.3, 0.3, N), "alpha": rng.uniform(-0.3, 0.8, N)}


def _row(r):
    """Every number of a StrideResult, nan where a field is absent."""
    nan = math.nan
    apex = (r.apex.z, r.apex.ydot, r.apex.y) if r.apex is not None else (nan,) * 3
    td = (r.touchdown.r, r.touchdown.theta, r.touchdown.rdot, r.touchdown.thetadot) \
        if r.touchdown is not None else (nan,) * 4
    lo = tuple(r.liftoff.as_array()) if r.liftoff is not None else (nan,) * 4
    toe = r.toe if r.toe is not None else (nan, nan)
    work = tuple(r.work[k] for k in WORK) if r.work else (nan,) * 5
    return (*apex, r.t_flight_down, r.t_stance, r.t_flight_up, *td, *lo, *toe, *work)


def _batch_row(b, i):
    def g(a):
        return float(a[i])

    work = tuple(g(b.work[k]) for k in WORK) if np.isfinite(b.t_stance[i]) else \
        (math.nan,) * 5
    # a batch keeps the input theta_td as touchdown theta even without a touchdown
    theta = g(b.touchdown["theta"]) if np.isfinite(b.touchdown["r"][i]) else math.nan
    return (g(b.z), g(b.ydot), g(b.y), g(b.t_flight_down), g(b.t_stance), g(b.t_flight_up),
            g(b.touchdown["r"]), theta, g(b.touchdown["rdot"]), g(b.touchdown["thetadot"]),
            *(g(b.liftoff[k]) for k in ("r", "theta", "rdot", "thetadot")),
            g(b.toe[0]), g(b.toe[1]), *work)


def _strides(model, box, terrain, method):
    return [getattr(model, method)(Apex(box["z"][i], box["ydot"][i], box["y"][i]),
                                   box["theta_td"][i], terrain,
                                   **{k: box[k][i] for k in model.controls})
            for i in range(N)]


@pytest.mark.parametrize("terrain", sorted(TERRAINS))
@pytest.mark.parametrize("name", sorted(MODELS))
def test_apex_map_has_the_bits_of_batch_apex_map(box, name, terrain):
    model, ground = MODELS[name], TERRAINS[terrain]
    b = batch_apex_map(model, box["z"], box["ydot"], box["theta_td"], ground, box["y"],
                       work=True, **{k: box[k] for k in model.controls})
    codes = set()
    for i, r in enumerate(_strides(model, box, ground, "apex_map")):
        codes.add(int(r.failure))
        assert int(r.failure) == b.failure[i] and r.ok == (r.failure == 0), i
        assert [v.hex() for v in _row(r)] == [v.hex() for v in _batch_row(b, i)], i
    assert 0 in codes and len(codes) >= 2  # successes and failures both compared


@pytest.mark.parametrize("terrain", sorted(TERRAINS))
@pytest.mark.parametrize("name", sorted(MODELS))
def test_apex_map_agrees_with_the_python_reference(box, name, terrain):
    """Identical failure codes and absent fields; numbers to ``TOL`` (relative, absolute
    for magnitudes below 1); touchdown times and states bit for bit."""
    model, ground = MODELS[name], TERRAINS[terrain]
    eng = _strides(model, box, ground, "apex_map")
    ref = _strides(model, box, ground, "apex_map_reference")
    for i, (e, r) in enumerate(zip(eng, ref, strict=True)):
        assert e.failure == r.failure, (i, e.failure, r.failure)
        got, want = np.array(_row(e)), np.array(_row(r))
        np.testing.assert_array_equal(np.isnan(got), np.isnan(want), err_msg=str(i))
        fin = ~np.isnan(want)
        assert np.all(np.abs(got[fin] - want[fin]) <= TOL[name] * np.maximum(
            1.0, np.abs(want[fin]))), (i, np.max(np.abs(got[fin] - want[fin])))
        assert [v.hex() for v in got[3:4].tolist() + got[6:10].tolist()] == \
            [v.hex() for v in want[3:4].tolist() + want[6:10].tolist()], i
    assert sum(r.ok for r in ref) >= N // 3


class Bumpy(Terrain):
    """A terrain class of the user's: the engine cannot encode it."""

    zmin, zmax, resolution = 0.0, 0.02, 0.01

    def height(self, y):
        return 0.01 + 0.01 * np.sin(np.asarray(y, float))


@pytest.mark.parametrize("model, terrain, kw", [
    (MDSLIP(36.0, 0.96), FLAT, {"trajectory": True}),
    (ActiveSLIP(36.0, 0.96), FLAT, {}),
    (MDSLIPTorqueOff(36.0, 0.96), FLAT, {}),
    (TDSLIP(36.0, 0.96), Bumpy(), {"alpha": 0.2}),
], ids=["trajectory", "ActiveSLIP", "torque-off", "own-terrain"])
def test_apex_map_is_the_reference_where_the_engine_cannot_run(model, terrain, kw):
    a = model.apex_map(Apex(1.3, 1.5), 0.33, terrain, **kw)
    b = model.apex_map_reference(Apex(1.3, 1.5), 0.33, terrain, **kw)
    assert a.ok and [v.hex() for v in _row(a)] == [v.hex() for v in _row(b)]
    assert (a.trajectory is not None) == kw.get("trajectory", False)


def test_apex_map_does_not_run_the_python_stance(monkeypatch):
    def python_path(*args, **kwargs):
        raise AssertionError("the Python path ran")

    for model in MODELS.values():
        monkeypatch.setattr(model, "_apex_map", python_path)
        assert model.apex_map(Apex(1.3, 1.5), 0.33, paper_terrain(3)).ok
        with pytest.raises(AssertionError, match="Python path"):
            model.apex_map_reference(Apex(1.3, 1.5), 0.33)
