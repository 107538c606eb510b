"""Terrains: Table 3 statistics, scaling, periodicity, spectra, CSV and random terrains."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from mdslip_core import MDSLIP, Apex, Flat
from mdslip_core.terrain import (
    PAPER_PERIOD,
    CsvTerrain,
    Mounds,
    MultiSine,
    PiecewiseLinear,
    RandomTerrain,
    ScaledTerrain,
    TerrainFileError,
    paper_terrain,
    terrain_stats,
)

# Table 3 of the paper ("Properties of the Terrains"), typed in by hand:
#            mean      variance  average power
TABLE3 = {
    1: (0.00000, 0.00000, 0.00000),
    2: (-0.01719, 0.00552, 0.00581),
    3: (-0.03438, 0.02207, 0.02322),
    4: (0.06568, 0.00228, 0.00659),
    5: (0.13136, 0.00911, 0.02636),
    6: (-0.07099, 0.00112, 0.00616),
    7: (-0.14199, 0.00449, 0.02465),
}
ALL = range(1, 8)
ROUGH = range(2, 8)


def _r5(x):
    return round(x + 0.0, 5) + 0.0  # + 0.0 folds -0.0 into 0.0


# ----------------------------------------------------------------- Table 3
@pytest.mark.parametrize("n", ALL)
def test_mean_and_power_match_table3_to_5_decimals(n):
    s = terrain_stats(paper_terrain(n))
    assert _r5(s.mean) == TABLE3[n][0]
    assert _r5(s.power) == TABLE3[n][2]


@pytest.mark.parametrize("n", ALL)
def test_variance_matches_table3_with_bessel_correction_n800(n):
    s = terrain_stats(paper_terrain(n))  # samples = 800: one 8 r0 period at 0.01 r0
    assert s.samples == 800
    assert _r5(s.sample_variance) == TABLE3[n][1]
    assert s.sample_variance == pytest.approx(s.variance * 800 / 799, rel=1e-15)


@pytest.mark.parametrize("n", [1, 4, 6, 7])
def test_population_variance_also_matches_where_admissible(n):
    assert _r5(terrain_stats(paper_terrain(n)).variance) == TABLE3[n][1]


def test_row3_is_infeasible_for_exact_population_statistics():
    """Why the variance column cannot be the population variance (docs/terrains.md).

    For any function, power = variance + mean**2.  The smallest |mean| and variance that
    still round to row 3 give a power that no longer rounds to the printed 0.02322.
    """
    m, v, p = TABLE3[3]
    smallest_power = (v - 5e-6) + (abs(m) - 5e-6) ** 2
    assert smallest_power > p + 5e-6
    s = terrain_stats(paper_terrain(3))
    assert s.power == pytest.approx(s.variance + s.mean**2, rel=1e-14)


@pytest.mark.parametrize("n", ROUGH)
def test_exact_stats_agree_with_fine_quadrature(n):
    """Independent check of the closed-form moments: midpoint rule on 2e6 points."""
    t = paper_terrain(n)
    N = 2_000_000
    y = (np.arange(N) + 0.5) * (t.period / N)
    z = t.height(y)
    s = terrain_stats(t)
    assert z.mean() == pytest.approx(s.mean, abs=1e-9)
    assert np.mean(z**2) == pytest.approx(s.power, abs=1e-9)


# ----------------------------------------------------------------- structure
@pytest.mark.parametrize("base", [2, 4, 6])
def test_terrains_3_5_7_are_exactly_twice_2_4_6(base):
    b, s = paper_terrain(base), paper_terrain(base + 1)
    assert isinstance(s, ScaledTerrain) and s.base is b and s.factor == 2.0
    y = np.random.default_rng(base).uniform(-50, 50, 10_000)
    np.testing.assert_array_equal(s.height(y), 2.0 * b.height(y))
    sb, ss = terrain_stats(b), terrain_stats(s)
    assert ss.mean == 2 * sb.mean
    assert ss.variance == pytest.approx(4 * sb.variance, rel=1e-14)
    assert ss.power == pytest.approx(4 * sb.power, rel=1e-14)


@pytest.mark.parametrize("n", ALL)
def test_periodic_pure_function_of_absolute_y(n):
    t = paper_terrain(n)
    y = np.linspace(-20.0, 20.0, 4001)
    z = t.height(y)
    assert z.shape == y.shape and np.all(np.isfinite(z))
    if n > 1:
        assert t.period == PAPER_PERIOD
        np.testing.assert_allclose(t.height(y + 3 * t.period), z, atol=1e-12)
        np.testing.assert_allclose(t.height(y - t.period), z, atol=1e-12)
    # same answer elementwise, in any shape, and for scalars
    np.testing.assert_array_equal(t.height(y.reshape(1, -1, 1)).ravel(), z)
    assert float(t.height(1.234)) == float(t.height(np.array([1.234]))[0])
    np.testing.assert_array_equal(t.height(y), z)  # no hidden state


@pytest.mark.parametrize("n", ALL)
def test_bounds_and_resolution(n):
    t = paper_terrain(n)
    y = np.linspace(0.0, 8.0, 800_001)
    z = t.height(y)
    assert t.zmin <= z.min() + 1e-15 and z.max() <= t.zmax + 1e-15
    assert t.zmax - t.zmin <= (z.max() - z.min()) + 1e-6
    if n > 1:
        # resolution never exceeds the spacing of consecutive extrema (crest/trough widths)
        d = np.diff(z)
        turn = np.flatnonzero(np.sign(d[1:]) * np.sign(d[:-1]) < 0)
        if turn.size > 1:
            assert t.resolution <= np.min(np.diff(y[turn])) + 1e-6
        assert 0.05 <= t.resolution < 1.0


def test_paper_terrain_rejects_bad_numbers():
    for bad in (0, 8, -1, 2.5, "3", None, True):
        with pytest.raises(ValueError, match="1..7"):
            paper_terrain(bad)
    assert paper_terrain(np.int64(4)) is paper_terrain(4)


def test_shapes_validate_their_parameters():
    with pytest.raises(ValueError):
        MultiSine(8.0, [2, 2], [1.0, 1.0])
    with pytest.raises(ValueError):
        Mounds(8.0, [1.0, 1.5], [0.5, 0.5], [1.0, 1.0])  # overlap
    with pytest.raises(ValueError):
        PiecewiseLinear([0.0, 1.0, 2.0], [0.0, 1.0, 0.5])  # seam discontinuous
    with pytest.raises(ValueError):
        terrain_stats(paper_terrain(2), samples=1)


# ----------------------------------------------------------------- spectra (Fig 12)
def _welch(t, n_periods=64, fs=100.0, seg_periods=4):
    y = np.arange(int(n_periods * t.period * fs)) / fs
    return welch(t.height(y), fs=fs, nperseg=int(seg_periods * t.period * fs),
                 detrend="constant")


def _fourier_power(t, n_max=60, N=65536):
    """|c_n|^2 of the Fourier series from an FFT of one period (independent of Welch)."""
    y = np.arange(N) * (t.period / N)
    c = np.fft.rfft(t.height(y)) / N
    return np.abs(c[1:n_max + 1]) ** 2


@pytest.mark.parametrize("n", ROUGH)
def test_welch_psd_peaks_at_designed_wavelengths(n):
    t = paper_terrain(n)
    f, S = _welch(t)
    assert t.design_wavelengths
    for lam in t.design_wavelengths:
        i = int(np.argmin(np.abs(f - 1.0 / lam)))
        assert abs(f[i] - 1.0 / lam) < 1e-9  # the design frequency is a Welch bin
        lo, hi = max(i - 3, 1), i + 4
        assert S[i] == S[lo:hi].max(), f"no local PSD peak at wavelength {lam}"
        assert S[i] > 100 * np.median(S[1:]), "peak must stand well above the floor"
    # the strongest PSD bin is the strongest designed component
    strongest = f[np.argmax(S[1:]) + 1]
    assert min(abs(strongest - 1.0 / lam) for lam in t.design_wavelengths) < 1e-9


def test_terrain_spectra_differ():
    """The three families have different dominant wavelengths (Fig 12 is not one curve)."""
    dominant = {}
    for n in (2, 4, 6):
        P = _fourier_power(paper_terrain(n))
        dominant[n] = PAPER_PERIOD / (np.argmax(P) + 1)
    assert dominant == {2: 4.0, 4: 2.0, 6: 8.0}


def test_multisine_welch_total_power_matches_variance():
    t = paper_terrain(2)
    f, S = _welch(t)
    assert np.sum(S) * (f[1] - f[0]) == pytest.approx(terrain_stats(t).variance, rel=2e-2)


# ----------------------------------------------------------------- CSV terrains
def test_csv_round_trip_and_interpolation(tmp_path):
    y = np.array([-1.0, 0.0, 0.5, 2.0, 3.0])
    z = np.array([0.1, 0.0, -0.2, 0.3, 0.1])
    t = CsvTerrain(y, z)
    p = tmp_path / "t.csv"
    t.to_file(p)
    u = CsvTerrain.from_file(p)
    np.testing.assert_array_equal(u.y, y)
    np.testing.assert_array_equal(u.z, z)
    q = np.linspace(-3, 5, 1001)
    np.testing.assert_array_equal(u.height(q), t.height(q))
    assert float(u.height(0.25)) == pytest.approx(-0.1)
    # hold: end values continue outside the sampled range
    assert float(u.height(-10.0)) == 0.1 and float(u.height(99.0)) == 0.1
    # headerless, whitespace-separated, with comments, gives the same terrain
    p2 = tmp_path / "t.txt"
    rows = [f"{a} {b}  # c" for a, b in zip(y, z, strict=True)]
    p2.write_text("# my terrain\n" + "\n".join(rows) + "\n")
    np.testing.assert_array_equal(CsvTerrain.from_file(p2).height(q), t.height(q))
    # round trip of a paper terrain sampled on a grid
    g = np.linspace(0, 8, 801)
    w = CsvTerrain(g, paper_terrain(6).height(g), outside="periodic")
    w.to_file(tmp_path / "p6.csv", header=False)
    w2 = CsvTerrain.from_file(tmp_path / "p6.csv", outside="periodic")
    np.testing.assert_array_equal(w2.height(q + 40.0), w.height(q + 40.0))


def test_csv_periodic_mode(tmp_path):
    t = CsvTerrain([0.0, 1.0, 2.0], [0.0, 0.2, 0.0], outside="periodic")
    assert t.period == 2.0
    q = np.linspace(-7, 7, 301)
    np.testing.assert_allclose(t.height(q + 2.0), t.height(q), atol=1e-15)
    s = terrain_stats(t)
    assert s.mean == pytest.approx(0.1) and s.power == pytest.approx(0.04 / 3)
    # a period longer than the span closes the profile with a straight segment
    u = CsvTerrain([0.0, 1.0], [0.0, 0.2], outside="periodic", period=2.0)
    np.testing.assert_allclose(u.height(q), t.height(q), atol=1e-15)
    with pytest.raises(ValueError, match="last z"):
        CsvTerrain([0.0, 1.0], [0.0, 0.2], outside="periodic")
    with pytest.raises(ValueError, match="hold"):
        CsvTerrain([0.0, 1.0], [0.0, 0.2], outside="wrap")


@pytest.mark.parametrize("content, match", [
    ("y,z\n0,0\n1,abc\n", r"bad\.csv:3: non-numeric value 'abc'"),
    ("0,0\n1,0\nfoo,bar\n", r"bad\.csv:3: non-numeric"),
    ("y,z\n0,0\n", r"bad\.csv: a terrain needs at least 2 data points, found 1"),
    ("", r"bad\.csv: a terrain needs at least 2 data points, found 0"),
    ("y,z\n0,0\n1,0.1\n1,0.2\n", r"bad\.csv:4: y must increase strictly"),
    ("y,z\n0,0\n2,0.1\n1,0.2\n", r"bad\.csv:4: y must increase strictly"),
    ("y,z\n0,0\n1,nan\n", r"bad\.csv:3: NaN or infinite"),
    ("y,z\n0,0\ninf,1\n", r"bad\.csv:3: NaN or infinite"),
    ("y,z\n0,0,1\n1,0\n", r"bad\.csv:2: expected 2 columns"),
    ("y,z\n0\n1,0\n", r"bad\.csv:2: expected 2 columns"),
    ("0,abc\n1,0\n2,0\n", r"bad\.csv:1: non-numeric value 'abc'"),  # not a header
    ("y,z\ny,z\n0,0\n1,0\n", r"bad\.csv:2: non-numeric value 'y'"),  # one header only
    ("y,z\n0,0\n1,\n", r"bad\.csv:3: non-numeric value ''"),
])
def test_csv_malformed_files_name_file_and_line(tmp_path, content, match):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    with pytest.raises(TerrainFileError, match=match):
        CsvTerrain.from_file(p)


def test_csv_missing_file(tmp_path):
    with pytest.raises(TerrainFileError, match="cannot read"):
        CsvTerrain.from_file(tmp_path / "nope.csv")
    assert issubclass(TerrainFileError, ValueError)


def test_csv_stats_exact_over_sampled_range():
    t = CsvTerrain([0.0, 1.0, 3.0], [0.0, 1.0, 1.0])
    s = terrain_stats(t)
    assert s.mean == pytest.approx((0.5 + 2.0) / 3.0)
    assert s.power == pytest.approx((1 / 3 + 2.0) / 3.0)


def test_raised_flat_csv_stride_matches_flat_h():
    """A stride on a level CsvTerrain at height h equals a stride on Flat(h)."""
    h = 0.137
    csv_flat = CsvTerrain([-1000.0, 1000.0], [h, h])
    assert csv_flat.resolution == math.inf and not isinstance(csv_flat, Flat)
    model = MDSLIP(36, 0.96)
    apex = Apex(1.4 + h, 2.0, y=3.3)
    th = model.symmetric_theta_td(Apex(1.4, 2.0))
    for controls in ({}, {"C0": 0.05, "C1": -0.02}):
        a = model.apex_map(apex, th, terrain=Flat(h), **controls)
        b = model.apex_map(apex, th, terrain=csv_flat, **controls)
        assert a.ok and b.ok
        assert b.apex.z == pytest.approx(a.apex.z, abs=1e-9)
        assert b.apex.ydot == pytest.approx(a.apex.ydot, abs=1e-9)
        assert b.apex.y == pytest.approx(a.apex.y, abs=1e-9)
        assert b.toe[1] == pytest.approx(h, abs=1e-12)
    # the symmetric gait stays periodic relative to the raised ground
    a = model.apex_map(apex, th, terrain=csv_flat)
    assert a.apex.z - h == pytest.approx(1.4, abs=1e-6)


# ----------------------------------------------------------------- random terrains
def test_random_terrain_reproducible_and_exact():
    kw = dict(mean=-0.03, variance=0.004, corner_wavelength=1.5, period=48.0)
    a, b = RandomTerrain(seed=7, **kw), RandomTerrain(seed=7, **kw)
    c = RandomTerrain(seed=8, **kw)
    y = np.linspace(-100, 100, 20001)
    np.testing.assert_array_equal(a.height(y), b.height(y))
    assert not np.allclose(a.height(y), c.height(y))
    for t in (a, c):
        s = terrain_stats(t)
        assert s.mean == pytest.approx(-0.03, abs=1e-15)
        assert s.variance == pytest.approx(0.004, rel=1e-12)
        np.testing.assert_allclose(t.height(y + t.period), t.height(y), atol=1e-14)
    # independent quadrature of the exact stats
    N = 1_000_000
    z = a.height((np.arange(N) + 0.5) * a.period / N)
    assert z.mean() == pytest.approx(-0.03, abs=1e-6)
    assert z.var() == pytest.approx(0.004, rel=1e-4)


def test_random_terrain_spectrum_shape():
    lp = RandomTerrain(0.0, 0.01, corner_wavelength=2.0, seed=1, period=256.0)
    f, S = welch(lp.height(np.arange(256 * 200) / 50.0), fs=50.0, nperseg=2048)
    below = S[(f > 0.05) & (f < 0.3)].mean()
    above = S[(f > 2.0) & (f < 3.0)].mean()   # 4-6 x the corner: S ~ (f/fc)^-4 ~ 1/500
    assert 1e-4 * below < above < 1e-2 * below
    bp = RandomTerrain(0.0, 0.01, corner_wavelength=2.0, seed=1, period=256.0,
                       spectrum="bandpass", bandwidth=0.1)
    f, S = welch(bp.height(np.arange(256 * 200) / 50.0), fs=50.0, nperseg=4096)
    assert f[np.argmax(S)] == pytest.approx(0.5, abs=0.03)


def test_random_terrain_rejects_bad_arguments():
    with pytest.raises(ValueError, match="variance"):
        RandomTerrain(variance=-1.0)
    with pytest.raises(ValueError, match="seed"):
        RandomTerrain(seed=-3)
    with pytest.raises(ValueError, match="spectrum"):
        RandomTerrain(spectrum="pink")
    with pytest.raises(ValueError, match="corner_wavelength"):
        RandomTerrain(corner_wavelength=0.0)
    with pytest.raises(ValueError, match="period"):
        RandomTerrain(corner_wavelength=10.0, period=5.0)
    flat = RandomTerrain(mean=0.2, variance=0.0)
    assert terrain_stats(flat).variance == 0.0 and float(flat.height(3.0)) == 0.2


# ----------------------------------------------------------------- CLI
def test_cli_prints_table3_beside_paper(capsys):
    from mdslip_core.cli import main

    assert main(["terrains"]) == 0
    out = capsys.readouterr().out
    assert "7/7 rows match Table 3" in out
    assert "-0.03438  -0.03438" in out and "0.02207  0.02207" in out


def test_cli_quick_plot_writes_figures(tmp_path, capsys):
    from mdslip_core.cli import main

    assert main(["terrains", "--quick", "--plot", str(tmp_path / "figs")]) == 0
    for name in ("fig11_terrains.png", "fig12_psd.png"):
        p = tmp_path / "figs" / name
        assert p.stat().st_size > 10_000 and p.read_bytes()[:4] == b"\x89PNG"


def test_cli_user_csv_and_errors(tmp_path, capsys):
    from mdslip_core.cli import main

    good = tmp_path / "g.csv"
    good.write_text("y,z\n0,0\n1,0.2\n2,0\n")
    assert main(["terrains", "--terrain", "2", "--csv", str(good), "--outside", "periodic"]) == 0
    assert "mean 0.10000" in capsys.readouterr().out
    bad = tmp_path / "b.csv"
    bad.write_text("y,z\n0,0\n1,x\n")
    assert main(["terrains", "--csv", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "mdslip terrains: error:" in err and "b.csv:3: non-numeric" in err
    afile = tmp_path / "f"
    afile.write_text("")
    assert main(["terrains", "--plot", str(afile)]) == 2
    assert main(["terrains", "--outside", "periodic"]) == 2
    for argv in (["terrains", "--terrain", "8"], ["terrains", "--samples", "1"],
                 ["terrains", "--bogus"]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["terrains", "--help"])
    assert e.value.code == 0
    assert "Bessel" in capsys.readouterr().out


def test_terrains_pickle_for_process_pools():
    import pickle

    y = np.linspace(-9, 9, 777)
    for t in [paper_terrain(n) for n in ALL] + [RandomTerrain(seed=3),
                                                 CsvTerrain([0.0, 1.0], [0.0, 0.1])]:
        u = pickle.loads(pickle.dumps(t))
        np.testing.assert_array_equal(u.height(y), t.height(y))
        assert (u.zmin, u.zmax, u.resolution) == (t.zmin, t.zmax, t.resolution)
