"""The compiled stride engine (mdslip_core.engine) against the scalar MD-SLIP map.

Only the stable top-level API of mdslip_core is used as the reference.
"""
import math

import numpy as np
import pytest

from mdslip_core import MDSLIP, Apex, CsvTerrain, Failure, Flat, RandomTerrain, paper_terrain
from mdslip_core.engine import batch_mdslip, encode, height, heights, mdslip_stride, run_strides
from mdslip_core.engine.terrain import FLAT, encode_or_none, flat_code
from mdslip_core.terrain.family import family_realization


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def _csv_terrains():
    rng = np.random.default_rng(7)
    y = np.cumsum(rng.uniform(0.01, 0.4, 60)) - 3.0
    z = rng.normal(0.0, 0.1, 60)
    zp = z.copy()
    zp[-1] = zp[0]
    return [CsvTerrain(y, z), CsvTerrain(y, zp, outside="periodic"),
            CsvTerrain(y, z, outside="periodic", period=30.0)]


TERRAINS = {f"paper{n}": (lambda n=n: paper_terrain(n)) for n in range(1, 8)}
SCALED = type(paper_terrain(3))  # ScaledTerrain, from the top-level API only
TERRAINS.update({"csv-hold": lambda: _csv_terrains()[0], "csv-periodic": lambda: _csv_terrains()[1],
                 "csv-closed": lambda: _csv_terrains()[2], "flat-0.3": lambda: Flat(0.3),
                 "random": lambda: RandomTerrain(variance=0.004, seed=5, period=16.0),
                 "scaled-csv": lambda: SCALED(_csv_terrains()[2], -1.7),
                 "scaled-scaled": lambda: SCALED(paper_terrain(5), 0.3),
                 "windowed": lambda: family_realization(2, 3),      # slot "windowed P=16"
                 "windowed-long": lambda: family_realization(4, 5),
                 "scaled-windowed": lambda: family_realization(5, 4)})


# --------------------------------------------------------------------------- terrains
@pytest.mark.parametrize("name", sorted(TERRAINS))
def test_height_bit_identical(name):
    terrain = TERRAINS[name]()
    rng = np.random.default_rng(3)
    y = np.concatenate([rng.uniform(-40.0, 40.0, 20000), np.arange(-17.0, 17.0, 0.01),
                        [0.0, -0.0, 8.0, -8.0, 16.0, 1e-300, -1e-300, 7.999999999999999]])
    if isinstance(terrain, CsvTerrain):  # the knots themselves, and just beside them
        y = np.concatenate([y, terrain.y, np.nextafter(terrain.y, np.inf),
                            np.nextafter(terrain.y, -np.inf)])
    kind, params = encode(terrain)
    assert np.array_equal(bits(heights(kind, params, y)), bits(terrain.height(y)))
    for v in y[:200]:  # the scalar kernel and a scalar Python call too
        assert bits(height(kind, params, v)) == bits(terrain.height(v))


@pytest.mark.parametrize("name", ["random", "scaled-windowed", "csv-closed"])
def test_encoding_is_built_once_per_terrain_object(name):
    """A terrain object's pair is kept on it: asking again returns the same arrays, with
    the bits a fresh encoding of an equal object gives (strides ask once each)."""
    terrain = TERRAINS[name]()
    first = encode(terrain)
    assert encode(terrain) is first
    fresh = encode(TERRAINS[name]())
    assert fresh is not first and fresh[0] == first[0]
    assert np.array_equal(bits(fresh[1]), bits(first[1]))


def test_unknown_terrain_class_is_refused():
    class Ramp(Flat):  # a subclass may override height: refused, not treated as Flat
        def height(self, y):
            return 0.1 * np.asarray(y, float)

    with pytest.raises(ValueError, match="Ramp"):
        encode(Ramp())
    with pytest.raises(ValueError, match="terrain class"):
        encode(object())


def test_flat_code_is_the_encoding_of_flat_ground():
    """The engine states flat ground at 0 as numbers (it imports no terrain class):
    they are the bits ``encode(Flat())`` builds from the object."""
    kind, params = flat_code()
    fresh = encode(Flat())
    assert kind == fresh[0] == FLAT and np.array_equal(bits(params), bits(fresh[1]))
    assert encode_or_none(None) is flat_code() and encode_or_none(Flat(0.2))[1][5] == 0.2


# --------------------------------------------------------------------------- vs scalar map
def _paper_box(n, seed):
    """Inputs in the paper's box, theta_td = symmetric angle +- 0.2."""
    rng = np.random.default_rng(seed)
    out = {"z": rng.uniform(1.01, 2.0, n), "ydot": rng.uniform(0.032, 3.2, n),
           "k": rng.uniform(15.0, 100.0, n), "c": rng.uniform(0.0, 2.0, n),
           "C0": rng.uniform(-0.3, 0.3, n), "C1": rng.uniform(-0.3, 0.3, n),
           "y": rng.uniform(0.0, 8.0, n)}
    sym = np.array([MDSLIP(k, c).symmetric_theta_td(Apex(z, yd), 100)
                    for z, yd, k, c in zip(out["z"], out["ydot"], out["k"], out["c"],
                                           strict=True)])
    sym = np.where(np.isfinite(sym), sym, rng.uniform(0.1, 0.7, n))
    out["theta_td"] = sym + rng.uniform(-0.2, 0.2, n)
    return out


def _scalar(inp, i, terrain, horizon=None):
    m = MDSLIP(inp["k"][i], inp["c"][i])
    if horizon is not None:
        m.stance_horizon = horizon
    return m.apex_map_reference(Apex(inp["z"][i], inp["ydot"][i], inp["y"][i]), inp["theta_td"][i],
                                terrain=terrain, C0=inp["C0"][i], C1=inp["C1"][i])


def _assert_agree(inp, terrain, horizon=20.0):
    b = batch_mdslip(inp["z"], inp["ydot"], inp["theta_td"], inp["k"], inp["c"], inp["C0"],
                     inp["C1"], inp["y"], terrain=terrain, horizon=horizon)
    codes = []
    for i in range(inp["z"].size):
        r = _scalar(inp, i, terrain, None if horizon == 20.0 else horizon)
        codes.append(int(r.failure))
        assert b.failure[i] == int(r.failure), (i, {k: v[i] for k, v in inp.items()})
        ref_t = r.t_stance
        assert np.isfinite(b.t_stance[i]) == math.isfinite(ref_t)
        if math.isfinite(ref_t):
            assert abs(b.t_stance[i] - ref_t) <= 1e-12 * ref_t
        if r.ok:
            for got, ref in ((b.z[i], r.apex.z), (b.ydot[i], r.apex.ydot), (b.y[i], r.apex.y)):
                assert abs(got - ref) <= 1e-12 * max(abs(ref), 1e-3), (i, got, ref)
        else:
            assert np.isnan(b.z[i]) and np.isnan(b.ydot[i]) and np.isnan(b.y[i])
    return codes


@pytest.mark.parametrize("number", [1, 2, 3, 4, 5, 6, 7])
def test_agrees_with_scalar_map_in_paper_box(number):
    inp = _paper_box(50, seed=100 + number)
    codes = _assert_agree(inp, paper_terrain(number))
    assert codes.count(0) >= 10  # the sample is not all failures


@pytest.mark.parametrize("number", [1, 4, 7])
def test_agrees_on_every_failure_kind(number):
    """Outside the paper box, pick up to 3 inputs per failure code the engine reports and
    check each against the scalar map (codes, values)."""
    rng = np.random.default_rng(number)
    n = 3000
    inp = {"z": rng.uniform(0.3, 3.0, n), "ydot": rng.uniform(0.0, 6.0, n),
           "k": rng.uniform(3.0, 120.0, n), "c": rng.uniform(0.0, 3.0, n),
           "theta_td": rng.uniform(-1.5, 1.5, n), "C0": rng.uniform(-2.0, 2.0, n),
           "C1": rng.uniform(-1.5, 1.5, n), "y": rng.uniform(0.0, 8.0, n)}
    inp["C1"][:20] = -inp["theta_td"][:20]  # sin(theta_td + C1) == 0: invalid control
    b = batch_mdslip(inp["z"], inp["ydot"], inp["theta_td"], inp["k"], inp["c"], inp["C0"],
                     inp["C1"], inp["y"], terrain=paper_terrain(number))
    pick = np.concatenate([np.flatnonzero(b.failure == code)[:3] for code in range(9)])
    sub = {k: v[pick] for k, v in inp.items()}
    codes = set(_assert_agree(sub, paper_terrain(number)))
    expected = {0, 1, 2, 3, 4, 6, 7}
    assert expected <= codes, sorted(codes)


def test_stance_horizon_no_liftoff_agrees():
    inp = _paper_box(30, seed=9)
    codes = _assert_agree(inp, paper_terrain(4), horizon=0.3)
    assert int(Failure.NO_LIFTOFF) in codes


@pytest.mark.parametrize("name", ["paper1", "paper3", "paper5", "paper7", "csv-hold",
                                  "random", "scaled-scaled"])
def test_touchdown_time_bit_identical(name):
    """The descent (grid, skipped samples, brentq port) lands on the scalar map's bits."""
    terrain = TERRAINS[name]()
    rng = np.random.default_rng(4)
    n = 120
    z, yd = rng.uniform(0.9, 2.0, n), rng.uniform(0.0, 3.2, n)
    th, y = rng.uniform(-0.3, 0.7, n), rng.uniform(-5.0, 12.0, n)
    b = batch_mdslip(z, yd, th, 36.0, 0.5, 0.0, 0.0, y, terrain=terrain)
    found = 0
    for i in range(n):
        r = MDSLIP(36.0, 0.5).apex_map_reference(Apex(z[i], yd[i], y[i]), th[i], terrain=terrain)
        if r.failure in (Failure.APEX_BELOW_TOUCHDOWN, Failure.NO_TOUCHDOWN):
            assert b.failure[i] == int(r.failure) and np.isnan(b.t_flight_down[i])
        else:
            found += 1
            assert bits(b.t_flight_down[i]) == bits(r.t_flight_down)
    assert found > n // 2


# --------------------------------------------------------------------------- bit identity
def test_scalar_and_batch_are_bit_identical():
    inp = _paper_box(200, seed=11)
    for terrain in (paper_terrain(1), paper_terrain(5), _csv_terrains()[1]):
        for threads in (1, 2):
            b = batch_mdslip(inp["z"], inp["ydot"], inp["theta_td"], inp["k"], inp["c"],
                             inp["C0"], inp["C1"], inp["y"], terrain=terrain, threads=threads)
            rows = np.array([tuple(mdslip_stride(inp["z"][i], inp["ydot"][i], inp["theta_td"][i],
                                                 inp["k"][i], inp["c"][i], inp["C0"][i],
                                                 inp["C1"][i], inp["y"][i], terrain=terrain))
                             for i in range(200)])
            assert np.array_equal(b.failure, rows[:, 3].astype(int))
            for j, v in enumerate((b.z, b.ydot, b.y)):
                assert np.array_equal(bits(v), bits(rows[:, j]))
            for j, v in ((4, b.t_stance), (5, b.t_flight_down), (6, b.t_flight_up)):
                assert np.array_equal(bits(v), bits(rows[:, j]))


def test_batch_broadcasts_and_keeps_shape():
    b = batch_mdslip(np.full((3, 4), 1.4), 1.0, np.linspace(0.15, 0.35, 4), k=40.0, c=0.2)
    assert b.z.shape == b.failure.shape == (3, 4)
    assert np.array_equal(bits(b.z[0]), bits(b.z[2]))


def test_run_strides_equals_iterated_single_stride():
    rng = np.random.default_rng(5)
    n, S = 40, 25
    z, yd = rng.uniform(1.1, 1.8, n), rng.uniform(0.5, 2.5, n)
    k, c = rng.uniform(20.0, 80.0, n), rng.uniform(0.0, 1.0, n)
    th = np.array([MDSLIP(k[i], c[i]).symmetric_theta_td(Apex(z[i], yd[i]), 100)
                   for i in range(n)])
    th = np.where(np.isfinite(th), th, 0.3) + rng.uniform(-0.05, 0.05, n)
    C0, C1 = rng.uniform(-0.05, 0.05, n), rng.uniform(-0.05, 0.05, n)
    terrain = paper_terrain(2)
    run = run_strides(z, yd, th, S, k, c, C0, C1, terrain=terrain, record=True, threads=2)
    n_fail = 0
    for i in range(n):
        a = (z[i], yd[i], 0.0)
        fail, at, t = 0, -1, 0.0
        path = [a]
        for j in range(S):
            r = mdslip_stride(*a[:2], th[i], k[i], c[i], C0[i], C1[i], a[2], terrain=terrain)
            if r.failure:
                fail, at = r.failure, j
                break
            a = (r.z, r.ydot, r.y)
            t += r.t_flight_down + r.t_stance + r.t_flight_up
            path.append(a)
        n_fail += fail != 0
        assert (run.failure[i], run.failed_stride[i]) == (fail, at)
        assert bits(run.z[i]) == bits(a[0]) and bits(run.ydot[i]) == bits(a[1])
        assert bits(run.y[i]) == bits(a[2]) and bits(run.time[i]) == bits(t)
        rec = run.apexes[i, :len(path)]
        assert np.array_equal(bits(rec), bits(np.array(path)))
        assert np.all(np.isnan(run.apexes[i, len(path):]))
        assert run.strides_done[i] == len(path) - 1
    assert 0 < n_fail < n  # both outcomes exercised


# --------------------------------------------------------------------------- physics
@pytest.mark.parametrize("z, ydot, k, c", [(1.3, 1.0, 36.0, 0.0), (1.8, 2.5, 80.0, 1.5),
                                           (1.05, 0.3, 20.0, 0.7), (1.5, 3.0, 100.0, 2.0)])
def test_symmetric_gait_is_a_fixed_point(z, ydot, k, c):
    th = MDSLIP(k, c).symmetric_theta_td(Apex(z, ydot))
    assert np.isfinite(th)
    r = mdslip_stride(z, ydot, th, k, c, 0.0, 0.0, y=0.0)
    assert r.failure == 0
    assert abs(r.z - z) < 1e-9 and abs(r.ydot - ydot) < 1e-9
    # symmetric stance: touchdown and liftoff flights take equal time
    assert abs(r.t_flight_down - r.t_flight_up) < 1e-9


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize("field, value", [("z", math.nan), ("ydot", -0.1), ("theta_td", 1.6),
                                          ("k", 0.0), ("k", -3.0), ("c", -0.01),
                                          ("C0", math.inf), ("C1", math.nan), ("y", math.inf)])
def test_invalid_inputs_name_the_field(field, value):
    args = {"z": 1.3, "ydot": 1.0, "theta_td": 0.25, "k": 36.0, "c": 0.5, "C0": 0.0,
            "C1": 0.0, "y": 0.0}
    args[field] = value
    with pytest.raises(ValueError, match=rf"^{field} must be"):
        mdslip_stride(**args)
    arr = {k: (v if k == field else np.full(2, v)) for k, v in args.items()}
    arr[field] = np.array([0.5 if field in ("ydot", "c", "k") else 0.1, value])
    with pytest.raises(ValueError, match=rf"^{field} must be"):
        batch_mdslip(**arr)


def test_other_argument_errors():
    with pytest.raises(ValueError, match="horizon"):
        mdslip_stride(1.3, 1.0, 0.25, horizon=0.0)
    with pytest.raises(ValueError, match="n_strides"):
        run_strides(1.3, 1.0, 0.25, -1)
    with pytest.raises(ValueError, match="broadcast"):
        batch_mdslip(np.ones(3), np.ones(2), 0.25)
    with pytest.raises(ValueError, match="threads"):
        batch_mdslip(1.3, 1.0, 0.25, threads=0)
    with pytest.raises(ValueError, match="scalars"):
        mdslip_stride(np.ones(2), 1.0, 0.25)


def test_kernel_cache_is_keyed_by_every_engine_source(tmp_path):
    """numba revalidates a cached kernel by its own file only; the cache folder is named by
    a hash of all engine sources, so editing any callee selects a fresh folder."""
    import pathlib

    import numba

    import mdslip_core.engine as engine
    from mdslip_core.engine import cache_key
    src = sorted(pathlib.Path(engine.__file__).parent.glob("*.py"))
    assert numba.config.CACHE_DIR.endswith("numba-" + cache_key(src))
    copies = []
    for f in src:
        copies.append(tmp_path / f.name)
        copies[-1].write_bytes(f.read_bytes())
    assert cache_key(copies) == cache_key(src)
    copies[-1].write_bytes(copies[-1].read_bytes() + b"\n# edited\n")
    assert cache_key(copies) != cache_key(src)
