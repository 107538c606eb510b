"""Issue 12 regressions, terrains: one test per root cause the core fuzz found
(``benchmarks/fuzz.py``).  Each asserts the documented contract, and failed before the fix."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from mdslip_core import SLIP, Apex, Flat
from mdslip_core.terrain import (
    CsvTerrain,
    Mounds,
    MultiSine,
    PiecewiseLinear,
    RandomTerrain,
    TerrainFileError,
    paper_terrain,
)

TERRAINS = {
    "flat": lambda: Flat(0.2),
    "multisine": lambda: MultiSine(6.9, [5], [0.25]),
    "paper2": lambda: paper_terrain(2),
    "paper3": lambda: paper_terrain(3),
    "paper4": lambda: paper_terrain(4),
    "paper6": lambda: paper_terrain(6),
    "mounds": lambda: Mounds(8.0, [1.0, 5.0], [0.5, 0.5], [0.3, -0.3]),
    "piecewise": lambda: PiecewiseLinear([0.0, 151.6], [1e-300, 1e-300]),
    "csv_hold": lambda: CsvTerrain([0.0, 6.4], [0.0, 594.4]),
    "csv_periodic": lambda: CsvTerrain([0.0, 0.5, 1.0], [0.0, 0.1, 0.0], outside="periodic"),
    "random": lambda: RandomTerrain(seed=7, spectrum="bandpass"),
}


@pytest.mark.parametrize("kind", sorted(TERRAINS))
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e308, -1e308, 1.0000001e9])
def test_height_refuses_nonfinite_or_far_y(kind, bad):
    """Was: NaN heights (MultiSine sin(w y) overflow, np.interp of NaN) and an IndexError
    (RandomTerrain, NaN cast to intp).  Contract: y finite in [-1e9, 1e9], else ValueError
    naming y and the range; inside, every height is finite."""
    t = TERRAINS[kind]()
    with pytest.raises(ValueError, match=r"^y must be in \[-1000000000.0, 1000000000.0\]"):
        t.height(np.array([0.0, bad, 1.0]))
    with pytest.raises(ValueError, match=r"^y must"):
        t.height(bad)
    y = np.array([-1e9, -1e6, -5e-324, -0.0, 0.0, 5e-324, 1e-300, 3.3, 1e6, 1e9])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.all(np.isfinite(t.height(y)))


def test_flat_height_range_refused_not_overflowing():
    """Was: Flat(-1e308) accepted, then apex_map's descent speed overflowed inside scipy
    (accidental ValueError).  Contract: h in [-1e3, 1e3], ValueError naming h."""
    for h in (-1e308, 1e308, -1000.5, math.nan):
        with pytest.raises(ValueError, match=r"^flat terrain height h must be finite and "
                                             r"in \[-1000.0, 1000.0\]"):
            Flat(h)
    for h in (-1e3, 1e3, -5e-324):
        res = SLIP(k=36.0, c=0.0).apex_map(Apex(z=1.01, ydot=1.0), theta_td=0.2,
                                           terrain=Flat(h))
        assert int(res.failure) != 0 if not res.ok else math.isfinite(res.apex.z)
    assert not res.ok or math.isfinite(res.t_stance)


def test_knots_closer_than_min_spacing_refused():
    """Was: a subnormal knot step gave an infinite slope, so height() returned inf."""
    with pytest.raises(ValueError, match="knots_y must increase"):
        PiecewiseLinear([0.0, 1.58e-312, 5.38], [-0.29, 0.29, -0.29])
    with pytest.raises(ValueError, match="y must increase"):
        CsvTerrain([0.0, 5e-324, 1.0], [0.0, 1.0, 0.0])


@pytest.mark.parametrize("kw", [dict(order=1000), dict(order=50, corner_wavelength=0.5),
                                dict(variance=0.008, bandwidth=1e-300, spectrum="bandpass")])
def test_random_terrain_extreme_spectrum_no_warning(kw):
    """Was: RuntimeWarning (overflow in power / square) from the PSD far from the corner;
    the limit S = 0 there is exact.  Result: a terrain or a ValueError, no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            t = RandomTerrain(seed=0, **kw)
        except ValueError as exc:
            assert "spectrum is zero" in str(exc)
            return
    assert np.all(np.isfinite(t.height(np.linspace(0.0, 64.0, 101))))


CSV_DEFECTS = [  # (content, line named in the error)
    (b"0,0\n# page\x0cbreak\n1,0\n2,nan\n", 4),      # form feed is not a line break
    ("0,0\n# a\x85b\n1,0\n2,nan\n".encode(), 4),     # nor NEL
    ("0,0\n# a\u2028b\n1,0\n0.5,0\n".encode(), 4),   # nor LINE SEPARATOR
    (b"0;0\n1;0.5\n", 1),                            # one field, not a header
    (b'0,"0\n1,0\n', 1),                             # unclosed quote
    (b"0,0\n" + b"1" * 10**6 + b",0\n", 2),           # a 1e6-digit number is inf
    (b"0,1e308\n1,-1e308\n", 1),                     # z outside [-1e3, 1e3]
    (b"0,0\n5e-324,1\n1e-323,0\n", 2),               # y step below 1e-9
    (b"y,z\n0,0\n1,0 # \xe9\n", 3),                  # not UTF-8
    (b"\x00\x01 garbage \x7f\n\x00,\x00\n", 1),      # binary
    (b"0,0\n1,0\x00\n", 2),
]


@pytest.mark.parametrize("content, line", CSV_DEFECTS)
def test_csv_defect_names_file_and_line(tmp_path, content, line):
    """Was: wrong line numbers (str.splitlines splits on \\x0c, \\x85, \\u2028), an
    unclosed quote accepted, a csv-module error (field limit) escaping."""
    p = tmp_path / "t.csv"
    p.write_bytes(content)
    with pytest.raises(TerrainFileError, match=f"^{p}:{line}: "):
        CsvTerrain.from_file(p)


@pytest.mark.parametrize("content", [
    b'"0","0"\n"1","0.5"\n', b"\xef\xbb\xbfy,z\r\n0,0\r\n1,0.5\r\n", b"0 0\n1\t0.5\n",
    b"0,0\n1." + b"0" * 10**5 + b",0.5\n"])
def test_csv_valid_variants_load(tmp_path, content):
    p = tmp_path / "t.csv"
    p.write_bytes(content)
    t = CsvTerrain.from_file(p)
    assert t.y.tolist() == [0.0, 1.0] and t.z.tolist() == [0.0, 0.5]


def test_csv_million_lines(tmp_path):
    """A 1e6-line valid file loads (numpy parser; the per-line Python parse and a Python
    loop in pl_resolution took > 5 s under load), and a NaN on its last line is named."""
    p = tmp_path / "big.csv"
    body = b"".join(b"%d,%r\n" % (i, 0.001 * (i % 7)) for i in range(10**6))
    p.write_bytes(b"y,z\n" + body)
    t = CsvTerrain.from_file(p)
    assert t.y.size == 10**6 and t.z[-1] == pytest.approx(0.001 * (999999 % 7))
    p.write_bytes(body + b"1000000,nan\n")
    with pytest.raises(TerrainFileError, match=f"^{p}:1000001: NaN"):
        CsvTerrain.from_file(p)
