"""Ablation variants (issue 19 item 5): off means bit-identical, and each switch does what
its name says (tiny grids, few strides)."""
import numpy as np
import pytest

from mdslip_core.campaigns import ablations as ab
from mdslip_core.campaigns.common import APEX_OUTSIDE_BOX, _box_cut, ic_grid, zero_mean
from mdslip_core.campaigns.gaits import gait_controls
from mdslip_core.campaigns.open_loop import open_loop_table, open_loop_task
from mdslip_core.models import paper_model
from mdslip_core.state import Apex
from mdslip_core.terrain import FLAT, paper_terrain

KEYS = ("fail1", "step1", "fail2", "step2", "z_f", "ydot_f", "dist")


@pytest.fixture(scope="module")
def rows():
    """Open-loop rows of 2 ICs of the paper grid, every model, terrains 1, 3, 6."""
    z, yd = ab.subgrid(50)
    z, yd = z[[1, 3]], yd[[1, 3]]
    ctrl = {m: {"z0": z, "ydot0": yd, **gait_controls(m, z, yd)} for m in ab.MODELS}
    return open_loop_table(ctrl, terrains=(1, 3, 6))


def run(table, **kw):
    return open_loop_task(table, n_rough=12, n_flat=8, **kw)


def same(a, b):
    for k in KEYS:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_subgrid_is_the_paper_grid():
    z, yd = ab.subgrid(5)
    zz, yy = (a.reshape(100, 100) for a in ic_grid())
    assert z.size == 400
    np.testing.assert_array_equal(z.reshape(20, 20), zz[::5, ::5])
    np.testing.assert_array_equal(yd.reshape(20, 20), yy[::5, ::5])
    with pytest.raises(ValueError, match="step"):
        ab.subgrid(0)


def test_zero_perturbation_and_zero_start_are_the_baseline(rows):
    base = run(rows)
    same(run(ab.perturb(rows, 0.0, 3, ab.IC_COLUMNS + ab.CONTROL_COLUMNS)), base)
    same(run({**rows, "y0": np.zeros(len(rows["z0"]))}), base)
    moved = run(ab.perturb(rows, 1e-3, 0, ab.IC_COLUMNS))
    assert not np.array_equal(moved["z_f"], base["z_f"], equal_nan=True)


def test_infinite_box_is_the_baseline(rows):
    """The box rule records every apex (no flat shortcut): with a box that nothing leaves,
    the codes, strides and final apexes are the baseline's bits."""
    inf = np.inf
    same(run(rows, box=(-inf, inf, -inf, inf, 0.0)), run(rows))


def test_apex_above_ground_on_flat_ground_is_the_baseline(rows):
    flat = {k: v[rows["terrain"] == 1] for k, v in rows.items()}
    same(run(flat, above_ground=True), run(flat))
    rough = {k: v[rows["terrain"] == 6] for k, v in rows.items()}
    assert paper_terrain(6).height(0.0) != 0.0  # so the variant really moves the start
    a, b = run(rough, above_ground=True), run(rough)
    assert not all(np.array_equal(a[k], b[k], equal_nan=True) for k in KEYS)


def test_box_rule_flags_exactly_the_apexes_outside():
    nan = np.nan
    # rows: inside; z 2.011 at stride 2; z 2.009 (inside the margin); ydot -0.02 at stride
    # 3 after an engine failure at stride 2; ydot 3.3 at stride 1 before a failure at 3
    z = np.array([[1.5, 1.5, 1.6, 1.7], [1.5, 1.9, 2.011, 1.2], [1.5, 2.009, 1.0, 0.991],
                  [1.5, 1.5, nan, nan], [1.5, 1.5, 1.5, nan]])
    yd = np.array([[1, 1, 1, 1], [1, 1, 1, 1], [1, 1, 0.0, 3.2], [1, 1, nan, nan],
                   [1, 3.3, 1, nan]], float)
    yd[3, 2] = -0.02  # after the failure: never looked at (the engine leaves nan there)
    apexes = np.stack([z, yd, np.zeros_like(z)], axis=-1)
    fail, step = np.array([0, 0, 0, 1, 4]), np.array([0, 0, 0, 2, 3])
    f, s = _box_cut(apexes, ab.BOX, fail, step)
    np.testing.assert_array_equal(f, [0, APEX_OUTSIDE_BOX, 0, 1, APEX_OUTSIDE_BOX])
    np.testing.assert_array_equal(s, [0, 2, 0, 2, 1])


@pytest.mark.parametrize("number", [2, 3, 4, 5, 6, 7])
def test_zero_mean_terrain_keeps_the_shape(number):
    t = paper_terrain(number)
    c = zero_mean(t)
    m = t.moments()[0]
    assert abs(m) > 0.01 and abs(c.moments()[0]) < 1e-15
    y = np.linspace(-3.0, 21.0, 2401)
    np.testing.assert_allclose(c.height(y) - t.height(y), -m, rtol=0, atol=1e-15)
    assert zero_mean(FLAT) is FLAT


def test_body_ground_is_a_start_at_minus_sin_theta(rows):
    table, kw = ab.variant("body_ground", rows)
    assert kw == {}
    np.testing.assert_array_equal(table["y0"], -np.sin(rows["theta_td"]))


def test_tdslip_theta_held_solves_alpha_only(rows):
    td = ab.tdslip_theta_rows(rows)
    slip = rows["model"] == ab.MODELS.index("SLIP")
    np.testing.assert_array_equal(td["theta_td"], rows["theta_td"][slip])
    first = td["terrain"] == 1
    held = ab.held_task({k: td[k][first] for k in ("z0", "ydot0", "theta_td")})
    assert np.all(np.isfinite(held["alpha"]))
    model = paper_model("TD-SLIP")
    for z, yd, th, a, r in zip(td["z0"][first], td["ydot0"][first], td["theta_td"][first],
                               held["alpha"], held["residual"], strict=True):
        nxt = model.apex_map(Apex(z, yd), th, alpha=a).apex  # an independent evaluation
        assert max(abs(nxt.z - z), abs(nxt.ydot - yd)) == pytest.approx(r, rel=1e-6, abs=1e-14)
    out = ab.tdslip_held_rows(rows, held)
    np.testing.assert_array_equal(out["alpha"], np.tile(held["alpha"], 3))


def test_report_gaps_agree_with_the_runs_own_summaries():
    """The report recomputes each run's mean offset from its saved tables; it must agree
    with the gap the run computed from its results (docs/ablations/*.json, committed)."""
    from pathlib import Path

    from mdslip_core.cli.ablations_report import _gaps, load, report

    runs = load(Path(__file__).resolve().parents[2] / "docs" / "ablations")
    assert "baseline" in runs and runs["baseline"]["size"]["reduced"] is True
    for name, r in runs.items():
        if "tables" in r and all(r["tables"]["4"].get(m) for m in ab.MODELS):
            assert _gaps(r) == pytest.approx(r["mean_gap_45"], abs=1e-9), name
    assert "| baseline |" in report(Path(__file__).resolve().parents[2] / "docs" / "ablations")


def test_literal_sampling_of_a_multisine_gives_its_exact_moments():
    """800 samples of one 8 r0 period of terrain 2 (harmonics 2, 5, 11 < 400) average every
    harmonic to zero, so the sample mean and mean square equal the closed-form moments."""
    t = paper_terrain(2)
    m, v, p = ab.literal_window_stats(t)
    em, ep = t.moments()
    assert m.shape == (1,)
    assert m[0] == pytest.approx(em, abs=1e-15) and p[0] == pytest.approx(ep, abs=1e-15)
    assert v[0] == pytest.approx((ep - em * em) * 800 / 799, rel=1e-12)
