"""Campaign runner (chunks, resume, executors), Sect. 5 campaign pieces and the report."""
from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import numpy as np
import pytest

from mdslip_core.analysis.deadbeat import DeadbeatPlanner, tracking_errors
from mdslip_core.campaigns import tasks as cp
from mdslip_core.campaigns.runner import run_chunked, split
from mdslip_core.cli import main
from mdslip_core.cli.report import PAPER_OPEN_LOOP, write_report
from mdslip_core.state import Apex
from mdslip_core.terrain import FLAT


@pytest.fixture(scope="module")
def md_gaits():
    """Eq 43 MD-SLIP gaits on a 4 x 4 IC grid."""
    z, yd = cp.ic_grid(4, 4)
    return z, yd, cp.gait_controls("MD-SLIP", z, yd)


def _open_loop_rows(md_gaits, terrain=3):
    z, yd, g = md_gaits
    return {"model": np.full(z.size, 2), "terrain": np.full(z.size, terrain), "z0": z,
            "ydot0": yd, **{k: g[k] for k in cp.CONTROL_NAMES}}


TASK = partial(cp.open_loop_task, n_rough=15, n_flat=5)


# -- runner ---------------------------------------------------------------------
def test_split_rejects_ragged_tables_and_bad_chunk_size():
    with pytest.raises(ValueError, match="one length"):
        split({"a": np.zeros(3), "b": np.zeros(4)}, 2)
    with pytest.raises(ValueError, match="chunk_size"):
        split({"a": np.zeros(3)}, 0)
    assert [len(c["a"]) for c in split({"a": np.arange(5)}, 2)] == [2, 2, 1]


class _Interrupt(Exception):
    pass


def test_resume_from_saved_chunks_equals_an_uninterrupted_run(md_gaits, tmp_path):
    table = _open_loop_rows(md_gaits)
    whole = run_chunked(TASK, table, chunk_size=4, workers=1)
    calls = []

    def dying(chunk):
        if len(calls) == 2:
            raise _Interrupt
        calls.append(chunk["z0"][0])
        return TASK(chunk)

    with pytest.raises(_Interrupt):
        run_chunked(dying, table, chunk_size=4, out_dir=tmp_path, workers=1)
    assert len(list(tmp_path.glob("chunk_*.npz"))) == 2
    redo = []

    def counting(chunk):
        redo.append(chunk["z0"][0])
        return TASK(chunk)

    stats = {}
    resumed = run_chunked(counting, table, chunk_size=4, out_dir=tmp_path, workers=1,
                          stats=stats)
    assert len(redo) == 2 and not set(redo) & set(calls)  # only the missing chunks ran
    assert stats == {"loaded": 2, "computed": 2}
    assert resumed.keys() == whole.keys()
    for k in whole:
        np.testing.assert_array_equal(resumed[k], whole[k])


def test_resume_refuses_chunks_of_another_configuration(md_gaits, tmp_path):
    table = _open_loop_rows(md_gaits)
    run_chunked(TASK, table, chunk_size=8, out_dir=tmp_path, workers=1, config={"n": 15})
    with pytest.raises(ValueError, match="different campaign configuration"):
        run_chunked(TASK, table, chunk_size=8, out_dir=tmp_path, workers=1, config={"n": 16})


@pytest.fixture(scope="module")
def pool_result(md_gaits):
    return run_chunked(TASK, _open_loop_rows(md_gaits), chunk_size=5, workers=2)  # processes


def test_process_pool_and_thread_pool_give_identical_results(md_gaits, pool_result):
    with ThreadPoolExecutor(2) as ex:
        threads = run_chunked(TASK, _open_loop_rows(md_gaits), chunk_size=3, executor=ex)
    for k in pool_result:
        np.testing.assert_array_equal(threads[k], pool_result[k])
    ok = pool_result["fail1"] == 0
    assert ok.any() and np.all(np.isfinite(pool_result["z_f"][ok]))


def test_dask_executor_gives_the_process_pool_results(md_gaits, pool_result):
    distributed = pytest.importorskip("distributed")  # the optional ``dask`` extra
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dask = run_chunked(TASK, _open_loop_rows(md_gaits), chunk_size=3,
                           executor=client.get_executor())
    for k in pool_result:
        np.testing.assert_array_equal(dask[k], pool_result[k])


# -- gaits and eq 43 --------------------------------------------------------------
def test_campaign_gaits_are_fixed_points_of_the_scalar_map(md_gaits):
    z, yd, g = md_gaits
    model = cp.paper_model("MD-SLIP")
    ok = np.flatnonzero(np.isfinite(g["theta_td"]))
    assert ok.size >= 12
    for i in ok:
        res = model.apex_map_reference(Apex(z[i], yd[i]), g["theta_td"][i], C0=g["C0"][i],
                                       C1=g["C1"][i])
        assert res.ok
        assert abs(res.apex.z - z[i]) < 1e-8 and abs(res.apex.ydot - yd[i]) < 1e-8
    # eq 43 is never worse than the symmetric gait it starts from (a feasible point of
    # eq 43 with the neutral eigenvalue 1; at the slow corner (1.01, 0.032) its other
    # eigenvalue is 1.227 and no family member does better).
    from mdslip_core.analysis.stability import jacobian
    for i in ok:
        apex = Apex(z[i], yd[i])
        lam = np.abs(np.linalg.eigvals(jacobian(model, apex, model.symmetric_theta_td(apex),
                                                {"C0": 0.0, "C1": 0.0})))
        assert np.min(np.abs(lam - 1.0)) < 1e-5  # the neutral direction
        assert g["rho"][i] <= lam.max() + 1e-6


@pytest.mark.parametrize("apex", [(1.1, 0.1415), (1.19, 0.251), (1.01, 0.032)])
def test_slow_symmetric_gaits_are_exact_fixed_points(apex):
    """Issue 8 D1: a scan + least-squares solve alone stalled at |e| ~ 1e-4..1e-2 for
    these slow apexes (ydot <= 0.47); the exact symmetric root (eqs 34-36) is a fixed
    point of the independent scalar map, and the campaign's gait stage finds a gait."""
    model = cp.paper_model("MD-SLIP")
    th = model.symmetric_theta_td(Apex(*apex))
    out = model.apex_map_reference(Apex(*apex), th, C0=0.0, C1=0.0)
    assert out.ok
    assert math.hypot(out.apex.z / apex[0] - 1, out.apex.ydot / apex[1] - 1) <= 1e-12
    g = cp.gait_controls("MD-SLIP", [apex[0]], [apex[1]])
    assert np.isfinite(g["theta_td"][0]) and g["residual"][0] <= 1e-9


def test_campaign_eq43_gait_is_a_local_minimum_of_max_lambda():
    """The campaign's MD-SLIP gait is eq 43's optimum: no family member next to it
    (theta_td +- 1e-4, +- 1e-3) is more stable."""
    from mdslip_core.analysis.optimize import family_gait
    model = cp.paper_model("MD-SLIP")
    apex = Apex(1.02, 2.3)  # the paper's Fig 8 apex
    g = cp.gait_controls("MD-SLIP", [apex.z], [apex.ydot])
    assert g["rho"][0] < 1.0
    for d in (-1e-3, -1e-4, 1e-4, 1e-3):
        near = family_gait(model, apex, g["theta_td"][0] + d,
                           {"C0": g["C0"][0], "C1": g["C1"][0]})
        assert near is None or near.rho >= g["rho"][0] - 1e-9


def test_eq43_keeps_the_symmetric_gait_where_every_family_member_is_less_stable():
    """At (1.2184, 0.032) the family members next to theta_sym have max|lambda| >= 33: the
    eq 43 minimum over the feasible set is the symmetric gait itself (max|lambda| = 1)."""
    model = cp.paper_model("MD-SLIP")
    g = cp.gait_controls("MD-SLIP", [1.2184210526315788], [0.032])
    assert g["C0"][0] == 0.0 and g["C1"][0] == 0.0
    assert abs(g["rho"][0] - 1.0) < 1e-6
    assert g["theta_td"][0] == model.symmetric_theta_td(Apex(1.2184210526315788, 0.032))


# -- deadbeat -----------------------------------------------------------------------
def test_tracking_errors_match_a_hand_computed_case_and_the_scalar_formula():
    z, yd = np.array([[1.1, 0.9]]), np.array([[2.2, 2.0]])
    e = cp.tracking_errors_rows(z, yd, np.array([1.0]), np.array([2.0]))
    # ez = (+0.1, -0.1), ey = (0.1, 0): P_z = 10, P_ydot = 100 sqrt(0.005), P_a = 100 sqrt(0.015)
    assert e["P_z"][0] == pytest.approx(10.0, rel=1e-12)
    assert e["P_ydot"][0] == pytest.approx(100 * math.sqrt(0.005), rel=1e-12)
    assert e["P_a"][0] == pytest.approx(100 * math.sqrt(0.015), rel=1e-12)
    scalar = tracking_errors([Apex(1.1, 2.2), Apex(0.9, 2.0)], Apex(1.0, 2.0))
    for k in ("P_z", "P_ydot", "P_a"):
        assert e[k][0] == pytest.approx(scalar[k], rel=1e-12)


def test_campaign_loop_reaches_the_target_then_holds_the_symmetric_gait():
    """Table 7's loop is the documented planner: on flat ground the first plan puts the
    next apex on the target, and from then on MD-SLIP's plan is the target's symmetric
    periodic gait (C0 = C1 = 0, theta_td its symmetric angle); TD-SLIP stays on target."""
    start, target = Apex(1.4, 2.0), Apex(1.45, 2.1)
    one = np.array([1.0])
    for name in ("MD-SLIP", "TD-SLIP"):
        model = cp.paper_model(name)
        run = cp.closed_loop(model, FLAT, start.z * one, start.ydot * one,
                             (target.z * one, target.ydot * one), 3)
        assert run["failure"][0] == 0 and run["unconverged"][0] == 0
        assert run["plan_residual"][0] < 1e-8
        np.testing.assert_allclose(run["z"][0, 1:], target.z, rtol=1e-8)
        np.testing.assert_allclose(run["ydot"][0, 1:], target.ydot, rtol=1e-8)
        if name == "MD-SLIP":
            np.testing.assert_allclose(run["u_theta_td"][0, 1:],
                                       model.symmetric_theta_td(target), atol=1e-7)
            np.testing.assert_allclose(run["u_C0"][0, 1:], 0.0, atol=1e-6)
            np.testing.assert_allclose(run["u_C1"][0, 1:], 0.0, atol=1e-6)


def test_terrain_aware_md_slip_planner_tracks_exactly_where_blind_does_not():
    model = cp.paper_model("MD-SLIP")
    z, yd = np.array([1.5, 1.8]), np.array([2.0, 3.0])
    terr = cp.paper_terrain(3)
    runs = {m: cp.closed_loop(model, terr, z, yd, (z, yd), 4, m) for m in cp.PLANNER_MODES}
    err = {m: cp.tracking_errors_rows(r["z"][:, 1:], r["ydot"][:, 1:], z, yd)
           for m, r in runs.items()}
    assert np.all(runs["terrain"]["failure"] == 0) and np.all(runs["blind"]["failure"] == 0)
    assert np.all(err["terrain"]["P_a"] < 1e-6)  # exact inverse of the true map
    assert np.all(err["blind"]["P_a"] > 1e-3)    # flat-ground prediction misses the terrain


# -- the paper's qualitative claim on a reduced campaign -----------------------------
@pytest.mark.slow
def test_failure_ordering_md_td_slip_on_a_reduced_grid():
    z, yd = cp.ic_grid(5, 5)
    gaits = {m: {"z0": z, "ydot0": yd, **cp.gait_controls(m, z, yd)} for m in cp.MODELS}
    terrains = (3, 5)  # the two roughest terrains (Table 3 power)
    table = cp.open_loop_table(gaits, terrains)
    res = run_chunked(partial(cp.open_loop_task, n_rough=40, n_flat=0), table,
                      chunk_size=25, workers=2)
    tab = cp.open_loop_tables(table, res)["4"]
    for t in terrains:
        assert tab["MD-SLIP"][t] < tab["TD-SLIP"][t] < tab["SLIP"][t], (t, tab)


# -- report and CLI ------------------------------------------------------------------
def _summary(md_better: bool) -> dict:
    tabs = {}
    for key, paper in PAPER_OPEN_LOOP.items():
        tabs[key] = {m: {str(t): v for t, v in enumerate(paper[m], 1)} for m in cp.MODELS}
    if not md_better:
        tabs["4"]["MD-SLIP"]["3"] = 99.0
    s = {"quick": True, "grid": [2, 2], "strides": 3, "flat_strides": 2, "deadbeat_strides": 1}
    return {"tables": tabs, "settings": s, "seconds": 1.5, "workers": 2,
            "fixed_points": {m: {"found": 100.0, "stable": 50.0} for m in cp.MODELS},
            "failure_codes": {m: {"0": 3, "-1": 1} for m in cp.MODELS}}


@pytest.mark.parametrize("md_better", [True, False])
def test_report_places_our_numbers_beside_the_paper_and_checks_the_claims(tmp_path, md_better):
    (tmp_path / "open_loop.json").write_text(json.dumps(_summary(md_better)))
    doc = write_report(tmp_path, tmp_path / "doc" / "reproduction.md", tmp_path / "figs")
    text = doc.read_text()
    assert "QUICK MODE" in text
    assert "| 3 | 90.58 | 90.58 | +0.00 |" in text  # ours (= paper here) | paper | diff
    claim = text.split("fails less than TD-SLIP")[1].split("\n")[0]
    assert ("holds on every terrain" in claim) == md_better
    if not md_better:
        assert "terrain 3: MD-SLIP 99.00" in claim
    assert (tmp_path / "figs" / "fig13_deadbeat_loop.png").stat().st_size > 1000
    assert "Not run yet: `mdslip campaign --table 7`" in text


def test_report_table7_beside_the_paper_and_tracking_claim(tmp_path):
    from mdslip_core.cli.report import PAPER_TABLE7
    tab = {m: {str(t): {**{k: list(PAPER_TABLE7[m][k][j]) for k in ("P_z", "P_ydot", "P_a")},
                        "failed": 1.0, "n": 3}
               for j, t in enumerate(cp.DEADBEAT_TERRAINS)} for m in cp.MODELS}
    worse = json.loads(json.dumps(tab))
    worse["MD-SLIP"]["5"]["P_a"] = [9.0, 1.0]
    s = _summary(True)["settings"]
    codes = {m: {"0": 3, "7": 1} for m in cp.MODELS}  # 3 completed, 1 without any plan
    (tmp_path / "deadbeat.json").write_text(json.dumps(
        {"tables": {"blind": tab, "terrain": worse}, "settings": s, "seconds": 2.0,
         "workers": 1, "failure_codes": {"blind": codes}}))
    text = write_report(tmp_path, tmp_path / "r.md", tmp_path / "figs").read_text()
    assert "| MD-SLIP | P_a | 0.215 ± 0.122 | 0.215 ± 0.122 |" in text
    blind_part = text.split("terrain-aware planner")[0]
    assert "| model | survived | INVALID_CONTROL |" in blind_part
    assert "| TD-SLIP | 75.0 | 25.0 |" in blind_part
    blind = text.split("blind planner: **")[1].split("**")[0]
    aware = text.split("terrain planner: **")[1].split("**")[0]
    assert blind == "holds on every terrain" and aware == "does not hold"


def test_cli_rejects_bad_arguments(capsys, tmp_path):
    assert main(["report", "--out", str(tmp_path / "missing")]) == 2
    assert "no such results folder" in capsys.readouterr().err
    assert main(["campaign", "--table", "4", "--grid", "0", "5"]) == 2
    assert "--grid NZ must be in [1, 1000]" in capsys.readouterr().err
    assert main(["campaign", "--table", "7", "--workers", "0"]) == 2
    assert "--workers must be >= 1" in capsys.readouterr().err
    assert main(["doa", "--strides", "0"]) == 2
    assert "--strides must be in" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["campaign", "--table", "8"])


def test_energy_of_periodic_gaits_balances_and_the_passive_slip_does_no_work(md_gaits):
    z, yd, g = md_gaits
    slip = cp.gait_controls("SLIP", z[:4], yd[:4])
    rows = {"model": np.r_[np.full(z.size, 2), np.zeros(4, int)], "z0": np.r_[z, z[:4]],
            "ydot0": np.r_[yd, yd[:4]],
            **{k: np.r_[g[k], slip[k]] for k in cp.CONTROL_NAMES}}
    e = cp.energy_task(rows)
    md = np.isfinite(e["cot"][:z.size])
    assert md.sum() >= 12
    np.testing.assert_allclose(e["balance"][:z.size][md], 0.0, atol=1e-9)
    # the actuators replace the losses of a periodic gait: net work = damping + unload > 0
    assert np.all(e["leg"][:z.size][md] + e["hip"][:z.size][md] > 0)
    assert np.all(e["cot"][:z.size][md] > 0)
    sl = np.isfinite(e["stride"][z.size:])
    assert sl.any()
    np.testing.assert_array_equal(e["positive"][z.size:][sl], 0.0)


# -- issue 8 D2/D3: terrain-aware MD-SLIP spare rule, unconverged plans -------------
def test_terrain_spare_rule_uses_the_ground_at_the_toe():
    """The spare angle is the symmetric angle over the ground where the toe lands: a
    fixed point of toe position -> ground height -> angle, checked with the exact
    scalar root at that height."""
    from mdslip_core.terrain import paper_terrain
    model, T = cp.paper_model("MD-SLIP"), paper_terrain(5)
    planner = DeadbeatPlanner(model, Apex(1.5, 2.0), terrain=T, mode="terrain")
    for apex in (Apex(1.6, 2.0, 0.7), Apex(1.3, 1.0, 3.1)):
        th, h = planner.spare_angle(apex)
        # the toe of a ballistic fall onto ground h with angle theta lands where z_g = h
        t_fall = math.sqrt(2 * (apex.z - h - math.cos(th)))
        assert float(T.height(apex.y + apex.ydot * t_fall + math.sin(th))) == pytest.approx(
            h, abs=1e-9)
        assert h != pytest.approx(float(T.height(apex.y)), abs=1e-3)  # not the apex ground
        # theta is the symmetric gait over that ground: a flat-ground fixed point there
        rel = Apex(apex.z - h, apex.ydot)
        out = model.apex_map_reference(rel, th, C0=0.0, C1=0.0)
        assert math.hypot(out.apex.z / rel.z - 1, out.apex.ydot / rel.ydot - 1) <= 1e-8
        assert th == pytest.approx(model.symmetric_theta_td(rel), abs=1e-5)
    # an apex below the ground cannot have a symmetric angle: reported, not guessed
    assert all(math.isnan(v) for v in planner.spare_angle(Apex(0.2, 1.0, 0.0)))


def test_terrain_planner_now_tracks_a_case_that_failed_apex_below_touchdown():
    """Terrain 5, IC (1.1, 3.2) as its own target: the old spare rule (ground under the
    apex, no fallback) failed APEX_BELOW_TOUCHDOWN; now every plan converges and the
    hopper tracks the target exactly (terrain-aware prediction = true map)."""
    from mdslip_core.terrain import paper_terrain
    model = cp.paper_model("MD-SLIP")
    z, yd = np.array([1.1]), np.array([3.2])
    run = cp.closed_loop(model, paper_terrain(5), z, yd, (z, yd), 6, mode="terrain")
    assert run["failure"][0] == 0 and run["unconverged"][0] == 0
    assert run["plan_residual"][0] <= 1e-9
    e = cp.tracking_errors_rows(run["z"][:, 1:], run["ydot"][:, 1:], z, yd)
    assert e["P_a"][0] < 1e-6


def test_table7_counts_unconverged_plans_apart():
    """D3: runs that completed with an unconverged plan are counted, not averaged in."""
    table = {"model": np.zeros(4, int), "terrain": np.full(4, 2)}
    res = {"failure": np.array([0, 0, 0, 3]), "unconverged": np.array([0, 0, 2, 0]),
           "P_z": np.array([1.0, 3.0, 500.0, np.nan]), "P_ydot": np.array([1.0, 1.0, 9.0, 0]),
           "P_a": np.array([2.0, 4.0, 600.0, np.nan])}
    cell = cp.deadbeat_summary(table, res)["SLIP"][2]
    assert cell["failed"] == 25.0 and cell["unconverged"] == 25.0
    assert cell["n"] == 2 and cell["n_unconverged"] == 1
    assert cell["P_z"] == (2.0, 1.0) and cell["P_a"] == (3.0, 1.0)
    assert cell["P_z_unconverged"] == (500.0, 0.0)


# -- issue 9: Tables 4-7 over the terrain family -----------------------------------
def test_family_summary_bands_and_claims_by_hand():
    """Median / 10-90 % band over realizations, the fixed terrain apart, and the
    per-realization claims, on a hand-made result (3 models x terrain 2 x 3 realizations
    plus the fixed one)."""
    from mdslip_core.campaigns.family import family_open_loop_summary
    rows = [(m, r) for m in range(3) for r in (-1, 0, 1, 2)]
    table = {"model": np.repeat([m for m, _ in rows], 10),
             "terrain": np.full(10 * len(rows), 2),
             "realization": np.repeat([r for _, r in rows], 10)}
    # failures per (model, realization) out of 10 ICs: SLIP 9, TD 5 (r=1: 9), MD 1..3
    nfail = {(0, -1): 8, (0, 0): 9, (0, 1): 9, (0, 2): 9, (1, -1): 5, (1, 0): 5, (1, 1): 9,
             (1, 2): 5, (2, -1): 2, (2, 0): 1, (2, 1): 2, (2, 2): 3}
    fail1 = np.concatenate([np.r_[np.ones(nfail[k], int), np.zeros(10 - nfail[k], int)]
                            for k in rows])
    res = {"fail1": fail1, "fail2": np.zeros_like(fail1),
           "dist": np.where(fail1 == 0, 0.0, np.nan)}
    s = family_open_loop_summary(table, res, 3)
    md = s["entries"]["4"]["MD-SLIP"][2]
    assert md["fixed"] == 20.0 and md["median"] == 20.0
    assert md["p10"] == pytest.approx(12.0) and md["p90"] == pytest.approx(28.0)
    assert md["inside"] is True  # the paper's 21.20 lies in [12, 28]
    assert s["entries"]["4"]["SLIP"][2]["inside"] is False  # 83.35 outside [90, 90]
    # ordering MD < TD < SLIP fails only in realization 1 (TD = SLIP = 90 %)
    c = s["claims"]["ordering"]
    assert c["terrains"][2]["per_realization"] == [True, False, True]
    assert (c["holds"], c["cases"]) == (2, 3)
    assert s["claims"]["returns_most"]["share"] == 1.0


def test_family_tracking_claim_by_mean_and_by_median():
    """One MD-SLIP run with a huge P_a (a slow target: eq 45 divides by ydot_d) makes its
    mean the worst in realization 1, while its median stays the best: the mean claim fails
    there, the median claim holds in every realization."""
    from mdslip_core.campaigns.family import family_deadbeat_summary
    rows = [(m, r) for m in range(3) for r in (-1, 0, 1)]
    n = 5
    table = {"model": np.repeat([m for m, _ in rows], n), "terrain": np.full(n * len(rows), 3),
             "realization": np.repeat([r for _, r in rows], n)}
    pa = {0: [2.0] * n, 1: [4.0] * n, 2: [0.5] * n}
    p_a = np.concatenate([pa[m] if (m, r) != (2, 1) else [0.5] * (n - 1) + [2400.0]
                          for m, r in rows])
    res = {"P_z": p_a / 2, "P_ydot": p_a / 2, "P_a": p_a, "failure": np.zeros(p_a.size, int),
           "unconverged": np.zeros(p_a.size, int)}
    s = family_deadbeat_summary(table, res, 2)
    assert s["claims"]["tracks_best"]["terrains"][3]["per_realization"] == [True, False]
    assert s["claims"]["tracks_best_median"]["terrains"][3]["per_realization"] == [True, True]
    assert s["entries"]["MD-SLIP"][3]["P_a"]["fixed"] == 0.5


@pytest.mark.slow  # a (tiny) reduced campaign: gaits, 36 runs, figure; ~8-16 s here
def test_cli_family_campaign_is_resumable(tmp_path, capsys):
    args = ["campaign", "--table", "4", "--grid", "1", "1", "--strides", "2",
            "--flat-strides", "2", "--terrain-family", "1", "--seed", "0", "--workers", "1",
            "--out", str(tmp_path)]
    assert main(args) == 0
    first = json.loads((tmp_path / "family_K1_seed0_open_loop.json").read_text())
    assert first["chunks"]["family_K1_seed0_open_loop"]["computed"] >= 1
    assert set(first["entries"]) == {"4", "5", "6"}
    assert "claim ordering" in capsys.readouterr().out
    assert main(args) == 0  # resumed: every chunk loaded from disk, same tables
    again = json.loads((tmp_path / "family_K1_seed0_open_loop.json").read_text())
    assert again["chunks"]["family_K1_seed0_open_loop"]["computed"] == 0
    assert again["entries"] == first["entries"]
    # the report opens the family section with the authored reading beside the doc
    doc = tmp_path / "doc" / "reproduction.md"
    doc.parent.mkdir()
    (tmp_path / "doc" / "reproduction-family.md").write_text("**Answer.** It survives.\n")
    text = write_report(tmp_path, doc, tmp_path / "figs").read_text()
    section = text.split("(issue 9)")[1]
    assert section.index("REDUCED RUN") < section.index("**Answer.** It survives.") \
        < section.index("**Table 4**")
