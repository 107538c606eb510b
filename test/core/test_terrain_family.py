"""Issue 9 terrain family: every realization has Table 3's statistics (to all printed
digits, Bessel-corrected variance with N = 800 samples per 8 r0 window), terrains 3, 5, 7
are exactly 2x their base realization, and the family is reproducible from (K, seed)."""
from __future__ import annotations

import numpy as np
import pytest

from mdslip_core.terrain import ScaledTerrain, terrain_stats
from mdslip_core.terrain.family import (
    LONG_WINDOWS,
    WINDOW,
    WindowedTerrain,
    _base_realization,
    family_realization,
    grid_resolution,
    terrain_family,
    window_stats,
)
from mdslip_core.terrain.shapes import pl_resolution

# Table 3 of the paper, typed in by hand: (mean, variance, average power)
TABLE3 = {2: (-0.01719, 0.00552, 0.00581), 3: (-0.03438, 0.02207, 0.02322),
          4: (0.06568, 0.00228, 0.00659), 5: (0.13136, 0.00911, 0.02636),
          6: (-0.07099, 0.00112, 0.00616), 7: (-0.14199, 0.00449, 0.02465)}
K = 8


def _r5(x):
    return np.round(np.asarray(x, float) + 0.0, 5) + 0.0


@pytest.mark.parametrize("base", (2, 4, 6))
@pytest.mark.parametrize("i", range(K))
def test_every_realization_and_every_window_matches_table3(base, i):
    for n in (base, base + 1):
        t = family_realization(n, i, seed=0)
        pm, pv, pp = TABLE3[n]
        s = terrain_stats(t)  # whole period, exact; variance column with N = 800
        assert (_r5(s.mean), _r5(s.sample_variance), _r5(s.power)) == (pm, pv, pp), t.name
        m, p = window_stats(t)  # every 8 r0 window on its own (N = 800 samples in each)
        assert m.size == max(1, round(t.period / WINDOW))
        assert np.all(_r5(m) == pm) and np.all(_r5(p) == pp)
        assert np.all(_r5((p - m * m) * 800 / 799) == pv)


@pytest.mark.parametrize("base", (2, 4, 6))
def test_2x_terrains_are_exactly_twice_their_base(base):
    y = np.linspace(-50.0, 3000.0, 200001)
    for i in range(K):
        t, b = family_realization(base + 1, i, 0), family_realization(base, i, 0)
        assert isinstance(t, ScaledTerrain) and t.factor == 2.0
        assert np.array_equal(t.height(y), 2.0 * b.height(y))


def test_reproducible_from_k_and_seed_and_seeds_differ():
    y = np.linspace(0.0, 100.0, 5001)
    a = terrain_family(6, 3, seed=3)
    b = terrain_family(6, 5, seed=3)[:3]  # a longer family extends, never reshuffles
    assert [t.name for t in a] == [t.name for t in b]
    for ta, tb in zip(a, b, strict=True):
        assert np.array_equal(ta.height(y), tb.height(y))
    fresh = _base_realization.__wrapped__(6, 5, 3)  # rebuilt, not the cached object
    assert np.array_equal(fresh._kz, family_realization(6, 5, 3)._kz)
    c = terrain_family(6, 3, seed=4)
    assert all(not np.array_equal(ta.height(y), tc.height(y)) for ta, tc in zip(a, c,
                                                                              strict=True))


@pytest.mark.parametrize("base", (2, 4, 6))
def test_family_is_varied_and_partly_non_periodic(base):
    fam = terrain_family(base, K, 0)
    assert len({t.period for t in fam}) >= 4
    # some realizations do not repeat within any run: period 16384 r0 > 1000 strides
    assert sum(t.period >= LONG_WINDOWS * WINDOW for t in fam) >= 3
    assert len({round(t.dominant_wavelength, 3) for t in fam}) >= 4
    assert any(t.kind == "band-limited" for t in fam)


@pytest.mark.parametrize("n,i", [(2, 3), (4, 4), (6, 3)])
def test_windowed_profile_continuous_and_bounded(n, i):
    t = family_realization(n, i, 0)
    assert isinstance(t, WindowedTerrain)
    y = np.linspace(-t.period, 2 * t.period, 400003)
    z = t.height(y)
    assert z.min() >= t.zmin and z.max() <= t.zmax
    assert np.array_equal(t.height(y[:1000]), t.height(y[:1000] + t.period))  # periodic
    # continuous: a jump would show as a step much larger than the steepest ramp allows
    seams = np.arange(0.0, t.period + 1, WINDOW)
    left, right = t.height(seams - 1e-9), t.height(seams + 1e-9)
    assert np.max(np.abs(left - right)) < 1e-6
    # the vectorised resolution agrees with the reference pl_resolution
    ky = np.arange(t._kz.size) * (t.period / (t._kz.size - 1))
    assert grid_resolution(t._kz) == pytest.approx(pl_resolution(ky, t._kz, periodic=True),
                                                   abs=1e-9)


def test_family_rejects_bad_arguments():
    for bad in ((1, 8, 0), (8, 8, 0), (2, 0, 0), (2, 8, -1), (2.5, 8, 0), (True, 8, 0)):
        with pytest.raises(ValueError, match="family"):
            terrain_family(*bad)
