"""The paper's terrains 1-7 (Table 3, Fig 11).

Every terrain here is a pure, vectorised function of the absolute world ``y``
[r0] (no state, no frame offset), and all but the ``hold`` CSV terrain are
periodic with period :attr:`PeriodicTerrain.period`.  Each class knows its exact
first and second moments over one period (:meth:`moments`, closed form), from
which :func:`terrain_stats` gives mean, variance and average power.

Paper terrains (see ``docs/terrains.md`` for the shapes and the derivation)::

    1  Flat()                        level ground
    2  rolling multi-sine            3 sinusoids, wavelengths 4, 1.6, 8/11 r0
    3  2 x terrain 2                 (ScaledTerrain, literally)
    4  mound train                   4 raised-cosine mounds, 2 r0 apart
    5  2 x terrain 4
    6  terraces with ditches         piecewise-linear steps with 0.1 r0 ramps
    7  2 x terrain 6

Table 3 cannot be met by exact population statistics in row 3 (variance +
mean**2 exceeds the printed power for every value that rounds to the printed
mean and variance).  The printed variances are consistent with Bessel's
correction ``N/(N-1)`` over ``N`` samples of a period (as MATLAB ``var`` does)
for 544 <= N <= 1019; we use ``N = 800`` (one 8 r0 period sampled every 0.01 r0).
:func:`terrain_stats` reports both the exact population variance and that
sample variance; mean and power are exact and match all rows.
"""
from __future__ import annotations

import numbers

from mdslip_core.terrain.base import Flat, Terrain
from mdslip_core.terrain.shapes import Mounds, MultiSine, PiecewiseLinear, ScaledTerrain
from mdslip_core.terrain.stats import PAPER_SAMPLES  # noqa: F401 (Table 3 convention)

#: Table 3 of the paper, "Properties of the Terrains": (mean, variance, average power).
PAPER_TABLE3 = {
    1: (0.00000, 0.00000, 0.00000),
    2: (-0.01719, 0.00552, 0.00581),
    3: (-0.03438, 0.02207, 0.02322),
    4: (0.06568, 0.00228, 0.00659),
    5: (0.13136, 0.00911, 0.02636),
    6: (-0.07099, 0.00112, 0.00616),
    7: (-0.14199, 0.00449, 0.02465),
}
PAPER_PERIOD = 8.0   #: period of the rough paper terrains [r0]


# --------------------------------------------------------------------------- paper terrains
def _t2_shape():
    # rolling ground: three incommensurate-looking harmonics of the 8 r0 period
    return MultiSine(PAPER_PERIOD, [2, 5, 11], [1.0, 0.55, 0.3], [0.0, 1.1, 2.6])


def _t4_shape():
    # a train of four mounds (spacing 2 r0) of unequal width/height on level ground
    return Mounds(PAPER_PERIOD, [1.0, 3.0, 5.0, 7.0], [0.55, 0.4, 0.7, 0.45],
                  [1.0, 0.75, 0.9, 0.6])


def _t6_shape():
    # terraces: plateaus (start, level) joined by 0.1 r0 ramps centred on each start; a
    # stepped descent into a ditch, back up, a second narrow ditch, then a gentle climb
    # back to the first level at the seam (y = 8)
    levels = [(0.0, 0.0), (1.0, -0.6), (2.2, -1.1), (3.0, -1.7), (3.7, -1.0), (5.0, -0.3),
              (5.6, -0.9), (6.3, -0.2)]
    ramp = 0.1
    ys, zs = [0.0], [levels[0][1]]
    for (_, z0), (y1, z1) in zip(levels[:-1], levels[1:], strict=True):
        ys += [y1 - ramp / 2, y1 + ramp / 2]
        zs += [z0, z1]
    ys.append(PAPER_PERIOD)
    zs.append(levels[0][1])
    t = PiecewiseLinear(ys, zs)
    t.name = "terraces"
    t.design_wavelengths = (PAPER_PERIOD,)
    return t


#: (shape, exact mean, exact population variance) of the base terrains 2, 4, 6.  The
#: targets lie inside the admissible boxes of docs/terrains.md: they and their 2x scaled
#: versions round to every Table 3 entry (variance with Bessel's correction, N = 800).
_BASE = {
    2: (_t2_shape, "rolling multi-sine", -0.0171912, 0.00551009),
    4: (_t4_shape, "mound train", 0.0656813, 0.00227531),
    6: (_t6_shape, "terraces", -0.0709939, 0.0011217977),
}
_CACHE: dict = {}


def paper_terrain(n: int) -> Terrain:
    """Terrain ``n`` (1..7) of the paper (Fig 11, Table 3).  3, 5, 7 are 2 x 2, 4, 6."""
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or not 1 <= n <= 7:
        raise ValueError(f"paper terrain number must be an integer 1..7, got {n!r}")
    n = int(n)
    if n not in _CACHE:
        if n == 1:
            t = Flat()
        elif n % 2 == 0:
            shape, label, mean, var = _BASE[n]
            s = shape()
            t = s.normalised(mean, var)
            t.name, t.design_wavelengths = label, s.design_wavelengths
        else:
            t = ScaledTerrain(paper_terrain(n - 1), 2.0)
        t.paper_number = n
        _CACHE[n] = t
    return _CACHE[n]
