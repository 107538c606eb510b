"""One compiled stride engine for every paper model (mdslip_core.engine.hopper).

References: the scalar maps ``model.apex_map_reference`` (scipy ``solve_ivp`` for SLIP / TD-SLIP,
the closed form for MD-SLIP); failure codes must be identical, values agree to 1e-9.
Scalar and batch kernels must give the same bits; a multi-stride run the bits of
iterated single strides; the flat-ground cycle shortcut the bits of the full run.
"""
import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, TDSLIP, Apex, Failure, Flat, paper_terrain
from mdslip_core.batch import batch_apex_map
from mdslip_core.campaigns import tasks as cp
from mdslip_core.engine import hopper as H
from mdslip_core.engine.terrain import encode
from mdslip_core.models.bridge import model_batch, model_run, model_stride


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def _inputs(model, n, seed, rough=False):
    rng = np.random.default_rng(seed)
    s = {"z": rng.uniform(0.9, 2.0, n), "ydot": rng.uniform(0.0, 3.2, n),
         "theta_td": rng.uniform(-0.1, 1.1, n), "y": rng.uniform(0.0, 8.0, n)}
    if isinstance(model, TDSLIP):
        s["alpha"] = rng.uniform(-0.3, 0.8, n)
    if isinstance(model, MDSLIP):
        s["C0"] = rng.uniform(-0.3, 0.3, n)
        s["C1"] = rng.uniform(-0.3, 0.3, n)
    return s


MODELS = {"SLIP": SLIP(36.0, 0.0), "dSLIP": SLIP(20.0, 0.7), "TD-SLIP": TDSLIP(36.0, 0.96)}


@pytest.mark.parametrize("terrain", [Flat(), paper_terrain(3), paper_terrain(6)],
                         ids=["flat", "paper3", "paper6"])
@pytest.mark.parametrize("name", sorted(MODELS))
def test_integrated_strides_equal_the_scalar_map(name, terrain):
    """Every failure code and the next apex, stance time, liftoff state and work terms."""
    model = MODELS[name]
    n = 40 if isinstance(model, TDSLIP) else 80
    s = _inputs(model, n, seed=len(name) + int(terrain.zmax * 100))
    ctrl = {k: s[k] for k in model.controls}
    b = batch_apex_map(model, s["z"], s["ydot"], s["theta_td"], terrain=terrain, y=s["y"],
                       work=True, **ctrl)
    codes = set()
    for i in range(n):
        r = model.apex_map_reference(Apex(s["z"][i], s["ydot"][i], s["y"][i]), s["theta_td"][i],
                                     terrain=terrain, **{k: v[i] for k, v in ctrl.items()})
        codes.add(int(r.failure))
        assert b.failure[i] == int(r.failure), (i, Failure(b.failure[i]), r.failure)
        if r.ok:
            got = (b.z[i], b.ydot[i], b.y[i], b.t_stance[i], b.t_flight_down[i],
                   b.t_flight_up[i], b.liftoff["r"][i], b.liftoff["theta"][i],
                   b.liftoff["rdot"][i], b.liftoff["thetadot"][i])
            ref = (r.apex.z, r.apex.ydot, r.apex.y, r.t_stance, r.t_flight_down,
                   r.t_flight_up, *r.liftoff.as_array())
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9, err_msg=f"hopper {i}")
            for key in ("leg", "hip", "damping", "unload", "positive"):
                assert abs(b.work[key][i] - r.work[key]) <= 1e-9, (i, key)
        else:
            assert np.isnan(b.z[i])
    assert 0 in codes and len(codes) >= 2


def test_body_clearance_of_integrated_stances_on_rough_ground():
    """Slow hops over a tall multi-sine: the body-clearance check on the dense output fires
    for the same hoppers as the scalar map's check on solve_ivp's dense output."""
    from mdslip_core.terrain.shapes import MultiSine

    terrain = MultiSine(0.8, [1], [0.35])
    rng = np.random.default_rng(3)
    n = 60
    for model in (SLIP(36.0, 0.0), TDSLIP(36.0, 0.96)):
        s = {"z": rng.uniform(1.0, 1.6, n), "ydot": rng.uniform(0.2, 1.5, n),
             "theta_td": rng.uniform(0.3, 0.6, n), "y": rng.uniform(0.0, 2.0, n),
             "alpha": np.full(n, 0.2)}
        ctrl = {k: s[k] for k in model.controls}
        b = batch_apex_map(model, s["z"], s["ydot"], s["theta_td"], terrain=terrain,
                           y=s["y"], **ctrl)
        ref = np.array([int(model.apex_map_reference(Apex(s["z"][i], s["ydot"][i], s["y"][i]),
                                                     s["theta_td"][i], terrain=terrain,
                                                     **{k: v[i] for k, v in ctrl.items()}).failure)
                        for i in range(n)])
        np.testing.assert_array_equal(b.failure, ref)
        assert np.any(ref == Failure.BODY_HIT_GROUND) and np.any(ref == 0)


@pytest.mark.parametrize("model", [MDSLIP(36.0, 0.96), SLIP(36.0, 0.0), TDSLIP(36.0, 0.96)],
                         ids=lambda m: m.name)
def test_scalar_and_batch_kernels_give_the_same_bits(model):
    s = _inputs(model, 30, seed=9)
    ctrl = {k: s[k] for k in model.controls}
    terrain = encode(paper_terrain(4))
    rec, fail = model_batch(model, s["z"], s["ydot"], s["theta_td"], terrain, s["y"], True,
                            **ctrl)
    for i in range(30):
        row, f = model_stride(model, s["z"][i], s["ydot"][i], s["theta_td"][i], terrain,
                              s["y"][i], True, **{k: v[i] for k, v in ctrl.items()})
        assert f == fail[i]
        assert np.array_equal(bits(row), bits(rec[i]))
    again, fail2 = model_batch(model, s["z"], s["ydot"], s["theta_td"], terrain, s["y"], True,
                               **ctrl)
    assert np.array_equal(bits(again), bits(rec)) and np.array_equal(fail, fail2)


@pytest.mark.parametrize("model", [MDSLIP(36.0, 0.96), SLIP(36.0, 0.0), TDSLIP(36.0, 0.96)],
                         ids=lambda m: m.name)
def test_multi_stride_run_equals_iterated_strides(model):
    """run_batch (no shortcut) reproduces stride-by-stride iteration bit for bit."""
    z0, yd0 = np.array([1.3, 1.6, 1.2]), np.array([1.0, 2.0, 0.6])
    g = cp.gait_controls(model.name, z0, yd0)
    keep = np.isfinite(g["theta_td"])
    assert keep.any()
    z0, yd0 = z0[keep], yd0[keep]
    th = g["theta_td"][keep]
    ctrl = {k: g[k][keep] for k in model.controls}
    terrain = encode(paper_terrain(2))
    n = 12
    run = model_run(model, z0, yd0, th, n, terrain, 0.0, shortcut=False, **ctrl)
    for i in range(z0.size):
        z, yd, y = z0[i], yd0[i], 0.0
        fail, at = 0, -1
        for j in range(n):
            row, fail = model_stride(model, z, yd, th[i], terrain, y,
                                     **{k: v[i] for k, v in ctrl.items()})
            if fail:
                at = j
                break
            z, yd, y = row[H.F_Z], row[H.F_YD], row[H.F_Y]
        assert run.failure[i] == fail
        assert run.failed_stride[i] == at
        assert bits(run.z[i]) == bits(z) and bits(run.ydot[i]) == bits(yd)
        assert bits(run.y[i]) == bits(y)


def test_flat_ground_shortcut_finds_cycles_and_keeps_the_bits():
    """A stable gait reaches a bit-exact cycle of the map: the shortcut skips the rest and
    returns the full run's z, ydot and failure codes bit for bit (an unstable gait of the
    grid falls in both runs at the same stride)."""
    model = MDSLIP(36.0, 0.96)
    z0, yd0 = cp.ic_grid(3, 3)
    g = cp.gait_controls("MD-SLIP", z0, yd0)
    keep = np.isfinite(g["theta_td"])
    args = (model, z0[keep] * 1.01, yd0[keep], g["theta_td"][keep], 600, Flat(), 0.0)
    ctrl = {k: g[k][keep] for k in model.controls}
    full = model_run(*args, shortcut=False, **ctrl)
    cut = model_run(*args, shortcut=True, **ctrl)
    assert np.array_equal(full.failure, cut.failure)
    assert np.array_equal(full.failed_stride, cut.failed_stride)
    assert np.array_equal(bits(full.z), bits(cut.z)) and np.array_equal(bits(full.ydot),
                                                                        bits(cut.ydot))
    np.testing.assert_allclose(cut.y, full.y, rtol=1e-12)
    ran = np.where(full.failure == 0, 600, full.failed_stride + 1)  # a fall ends the run
    assert np.array_equal(full.computed, ran) and np.any(cut.computed[full.failure == 0] < 600)
    # never on rough ground
    rough = model_run(model, *args[1:4], 50, paper_terrain(3), 0.0, shortcut=True, **ctrl)
    assert np.all((rough.computed == 50) | (rough.failure != 0))


@pytest.mark.parametrize("model_index", [0, 1, 2], ids=lambda i: cp.MODELS[i])
def test_open_loop_tables_with_the_shortcut_equal_the_full_run(monkeypatch, model_index):
    """Tables 4-6 from the shortcut campaign equal those of the full run, entry by entry
    (and every per-row output, bit for bit)."""
    from mdslip_core.campaigns import common, open_loop

    name = cp.MODELS[model_index]
    z, yd = cp.ic_grid(4, 4)
    g = cp.gait_controls(name, z, yd)
    rows = {"model": np.full(z.size, model_index), "terrain": np.full(z.size, 3), "z0": z,
            "ydot0": yd, **{k: g[k] for k in cp.CONTROL_NAMES}}
    flat_rows = {**rows, "terrain": np.full(z.size, 1)}
    table = {k: np.concatenate([rows[k], flat_rows[k]]) for k in rows}
    n_flat = 300 if model_index == 2 else 120
    cut = open_loop.open_loop_task(table, n_rough=20, n_flat=n_flat)
    real = common.simulate

    def full_run(*a, **kw):
        kw["shortcut"] = False
        return real(*a, **kw)

    monkeypatch.setattr(open_loop, "simulate", full_run)
    full = open_loop.open_loop_task(table, n_rough=20, n_flat=n_flat)
    for key in full:
        assert np.array_equal(bits(np.asarray(full[key], float)),
                              bits(np.asarray(cut[key], float))), key
    assert cp.open_loop_tables(table, full) == cp.open_loop_tables(table, cut)


def test_batch_wrappers_from_a_second_thread_keep_the_bits():
    """numba's workqueue layer aborts the process if a second Python thread launches a
    prange kernel: every batch wrapper must fall back to its serial twin there (one
    decision, ``engine.api.launch``) and give the main thread's bits."""
    import threading

    from mdslip_core.engine import api, batch_mdslip, run_strides
    from mdslip_core.engine.ode import batch_stance

    rng = np.random.default_rng(3)
    n = 64
    z, yd, th = rng.uniform(1.1, 1.8, n), rng.uniform(0.5, 2.5, n), rng.uniform(0.1, 0.5, n)
    k, c, C0 = rng.uniform(20.0, 80.0, n), rng.uniform(0.0, 1.0, n), rng.uniform(-0.05, 0.05, n)
    rd, thd = -yd * np.sin(th) - np.cos(th), -yd * np.cos(th) + np.sin(th)
    calls = {
        "batch_mdslip": lambda: batch_mdslip(z, yd, th, k, c, C0, terrain=paper_terrain(2),
                                             threads=2),
        "run_strides": lambda: run_strides(z, yd, th, 6, k, c, C0, record=True, threads=2),
        "batch_stance": lambda: batch_stance(th, rd, thd, k, c, 0.3 * C0, threads=2),
        "model_batch": lambda: model_batch(TDSLIP(36.0, 0.5), z, yd, th, alpha=C0)[0],
        "model_run": lambda: model_run(MDSLIP(36.0, 0.5), z, yd, th, 5, C0=C0).z,
    }

    def fields(res):
        if isinstance(res, np.ndarray):
            return [res]
        return [np.asarray(v) for v in vars(res).values() if isinstance(v, np.ndarray)]

    main = {name: fields(call()) for name, call in calls.items()}
    assert api.parallel_ok() or api.SERIAL
    got, errors = {}, []

    def worker():
        try:
            assert not api.parallel_ok()  # the serial twins run here
            for name, call in calls.items():
                got[name] = fields(call())
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    t = threading.Thread(target=worker)
    t.start()
    t.join()
    assert not errors
    for name in calls:
        assert len(got[name]) == len(main[name]) > 0
        for a, b in zip(main[name], got[name], strict=True):
            assert a.dtype == b.dtype and a.shape == b.shape, name
            if a.dtype.kind == "f":
                assert np.array_equal(bits(a), bits(b)), name
            else:
                assert np.array_equal(a, b), name
