"""Rough terrains: the paper's terrains 1-7 (Table 3, Fig 11), CSV and random profiles.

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

import csv
import math
import numbers
import os
from dataclasses import dataclass

import numpy as np

from .terrain import Flat, Terrain

__all__ = ["PeriodicTerrain", "MultiSine", "Mounds", "PiecewiseLinear", "ScaledTerrain",
           "CsvTerrain", "RandomTerrain", "TerrainFileError", "TerrainStats", "terrain_stats",
           "paper_terrain", "terrain_psd", "PAPER_TABLE3", "PAPER_PERIOD", "PAPER_SAMPLES"]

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
PAPER_SAMPLES = 800  #: samples per period behind the Bessel-corrected variance column

TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------- helpers
def _finite(name, value, lo=-math.inf, hi=math.inf, lo_open=False):
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
        rng = f"({lo}, {hi}]" if lo_open else f"[{lo}, {hi}]"
        raise ValueError(f"{name} must be finite and in {rng}, got {value!r}")
    return v


def _as_array(y):
    return np.asarray(y, dtype=float)


def pl_moments(y, z):
    """Exact (integral of z, integral of z**2) of the piecewise-linear function through (y, z)."""
    y = np.asarray(y, float)
    z = np.asarray(z, float)
    h = np.diff(y)
    a, b = z[:-1], z[1:]
    return float(np.sum(h * (a + b)) / 2.0), float(np.sum(h * (a * a + a * b + b * b)) / 3.0)


def pl_resolution(y, z, periodic=False):
    """Shortest feature of a piecewise-linear profile [r0].

    Features are the monotone stretches between turning points (where the slope
    changes sign, flat stretches joining either side); a first-contact search with
    a step below this length cannot step over a crest.  Returns ``inf`` for a
    constant profile and the span for a monotone one.
    """
    y = np.asarray(y, float)
    z = np.asarray(z, float)
    if periodic:  # two periods, so turning points at the seam are seen
        span = y[-1] - y[0]
        y = np.concatenate([y, y[1:] + span])
        z = np.concatenate([z, z[1:]])
    s = np.sign(np.diff(z))
    nz = np.flatnonzero(s)
    if nz.size == 0:
        return math.inf
    turns = []  # y of each turning region: (start, end)
    for i, j in zip(nz[:-1], nz[1:], strict=True):
        if s[i] != s[j]:
            turns.append((y[i + 1], y[j]))
    if not turns:
        return float(y[-1] - y[0]) / (2.0 if periodic else 1.0)
    widths = [e - b for b, e in turns if e > b]
    widths += [b2 - e1 for (_, e1), (b2, _) in zip(turns[:-1], turns[1:], strict=True)]
    widths += [turns[0][0] - y[0], y[-1] - turns[-1][1]] if not periodic else []
    widths = [w for w in widths if w > 0]
    return float(min(widths)) if widths else float(np.min(np.diff(y)))


# --------------------------------------------------------------------------- base classes
class PeriodicTerrain(Terrain):
    """A terrain with ``height(y + period) == height(y)`` and exact moments."""

    period: float = math.inf
    name: str = "terrain"
    #: wavelengths [r0] where the design puts spectral peaks (checked against Welch)
    design_wavelengths: tuple = ()

    def moments(self):
        """Exact ``(mean of z, mean of z**2)`` over one period."""
        raise NotImplementedError

    def affine(self, scale: float, offset: float = 0.0) -> "PeriodicTerrain":
        """A terrain of the same kind with height ``scale * z + offset`` (exact moments kept)."""
        raise NotImplementedError

    def normalised(self, mean: float, variance: float) -> "PeriodicTerrain":
        """The affine image of this shape with exactly the given mean and variance."""
        mean = _finite("mean", mean)
        variance = _finite("variance", variance, 0.0)
        m, p = self.moments()
        v = p - m * m
        if v <= 0.0:
            raise ValueError(f"{self!r} is constant; it cannot be given variance {variance}")
        s = math.sqrt(variance / v)
        return self.affine(s, mean - s * m)


class MultiSine(PeriodicTerrain):
    """``z = offset + sum_i a_i sin(2 pi n_i y / period + phi_i)``, distinct integers ``n_i``."""

    name = "multi-sine"

    def __init__(self, period, harmonics, amplitudes, phases=None, offset=0.0):
        self.period = _finite("period", period, 0.0, lo_open=True)
        n = np.asarray(harmonics)
        if n.ndim != 1 or n.size == 0 or not np.all(n == np.round(n)) or np.any(n < 1):
            raise ValueError(f"harmonics must be positive integers, got {harmonics!r}")
        if np.unique(n).size != n.size:
            raise ValueError(f"harmonics must be distinct, got {harmonics!r}")
        a = np.asarray(amplitudes, float)
        ph = np.zeros_like(a) if phases is None else np.asarray(phases, float)
        if a.shape != n.shape or ph.shape != n.shape or not np.all(np.isfinite(a)) \
                or not np.all(np.isfinite(ph)):
            raise ValueError("amplitudes and phases must be finite and match harmonics")
        self.harmonics = n.astype(int)
        self.amplitudes = a
        self.phases = ph
        self.offset = _finite("offset", offset)
        self._w = TWO_PI * self.harmonics / self.period
        self.design_wavelengths = tuple(self.period / self.harmonics)
        # bounds from a dense sample, padded by the interpolation error bound |z''| dy^2 / 8
        yy = np.linspace(0.0, self.period, 64 * int(self.harmonics.max()) * 16 + 1)
        zz = self.height(yy)
        dy = yy[1] - yy[0]
        pad = float(np.sum(np.abs(a) * self._w**2)) * dy * dy / 8.0 + 1e-15
        self.zmin, self.zmax = float(zz.min() - pad), float(zz.max() + pad)
        self.resolution = pl_resolution(yy, zz, periodic=True)

    def height(self, y):
        y = _as_array(y)
        z = np.full(y.shape, self.offset)
        tmp = np.empty(y.shape)
        for w, a, p in zip(self._w, self.amplitudes, self.phases, strict=True):
            np.multiply(y, w, out=tmp)
            tmp += p
            np.sin(tmp, out=tmp)
            tmp *= a
            z += tmp
        return z

    def moments(self):
        return self.offset, self.offset**2 + 0.5 * float(np.sum(self.amplitudes**2))

    def affine(self, scale, offset=0.0):
        return MultiSine(self.period, self.harmonics, scale * self.amplitudes, self.phases,
                         scale * self.offset + offset)

    def __repr__(self):
        return (f"MultiSine(period={self.period}, harmonics={self.harmonics.tolist()}, "
                f"amplitudes={self.amplitudes.tolist()}, phases={self.phases.tolist()}, "
                f"offset={self.offset})")


class Mounds(PeriodicTerrain):
    """Raised-cosine mounds on a level base, repeated with ``period``.

    Mound ``j`` is ``heights[j] * cos(pi (y - centres[j]) / (2 half_widths[j]))**2`` for
    ``|y - centres[j]| < half_widths[j]`` (C1-smooth, zero slope at both feet); mounds
    must not overlap (modulo the period).  Negative heights give dips.
    """

    name = "mounds"

    def __init__(self, period, centres, half_widths, heights, base=0.0):
        self.period = _finite("period", period, 0.0, lo_open=True)
        c = np.mod(np.asarray(centres, float), self.period)
        w = np.asarray(half_widths, float)
        h = np.asarray(heights, float)
        if not (c.shape == w.shape == h.shape) or c.ndim != 1 or c.size == 0:
            raise ValueError("centres, half_widths and heights must be 1-D of equal length")
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(w)) and np.all(w > 0)):
            raise ValueError("heights must be finite and half_widths finite and > 0")
        order = np.argsort(c)
        c, w, h = c[order], w[order], h[order]
        gaps = np.diff(np.concatenate([c, [c[0] + self.period]])) - w - np.roll(w, -1)
        if np.any(gaps < 0.0):
            raise ValueError("mounds overlap (modulo the period)")
        self.centres, self.half_widths, self.heights = c, w, h
        self.base = _finite("base", base)
        self.zmin = self.base + min(0.0, float(h.min()))
        self.zmax = self.base + max(0.0, float(h.max()))
        g = int(np.argmax(gaps))  # widest gap: after mound g, before mound g + 1
        self._origin = float(c[g] + w[g] + 0.5 * gaps[g])
        cc = np.mod(c - self._origin, self.period)
        o = np.argsort(cc)
        self._c, self._w, self._h = cc[o], w[o], h[o]
        self._starts = self._c - self._w
        self._k = 0.5 * math.pi / self._w
        feats = np.concatenate([w, gaps[gaps > 0]])
        self.resolution = float(feats.min())
        # spectral design: mounds evenly spaced -> the spacing is the dominant wavelength
        sp = np.diff(np.concatenate([c, [c[0] + self.period]]))
        self.design_wavelengths = (float(sp[0]),) if np.allclose(sp, sp[0]) else ()

    def height(self, y):
        y = _as_array(y)
        # origin in the widest gap, so no mound straddles the seam of u in [0, period)
        u = np.mod(y - self._origin, self.period)
        j = np.clip(np.searchsorted(self._starts, u, side="right") - 1, 0, None)
        d = u - self._c[j]
        inside = np.abs(d) < self._w[j]
        z = np.full(y.shape, self.base)
        jj, dd = j[inside], d[inside]
        z[inside] += self._h[jj] * np.cos(self._k[jj] * dd) ** 2
        return z

    def moments(self):
        # int cos^2 over the mound = w, int cos^4 = 3 w / 4
        s1 = float(np.sum(self.heights * self.half_widths))
        s2 = float(np.sum(0.75 * self.heights**2 * self.half_widths))
        P, b = self.period, self.base
        return b + s1 / P, b * b + (2.0 * b * s1 + s2) / P

    def affine(self, scale, offset=0.0):
        return Mounds(self.period, self.centres, self.half_widths, scale * self.heights,
                      scale * self.base + offset)

    def __repr__(self):
        return (f"Mounds(period={self.period}, centres={self.centres.tolist()}, "
                f"half_widths={self.half_widths.tolist()}, heights={self.heights.tolist()}, "
                f"base={self.base})")


class PiecewiseLinear(PeriodicTerrain):
    """Periodic linear interpolation through knots ``(y_i, z_i)``, ``y_0 = 0 < ... < y_n = period``.

    ``z_n`` must equal ``z_0`` (the profile is continuous across the seam).
    """

    name = "piecewise-linear"

    def __init__(self, knots_y, knots_z):
        y = np.asarray(knots_y, float)
        z = np.asarray(knots_z, float)
        if y.ndim != 1 or y.shape != z.shape or y.size < 2:
            raise ValueError("knots_y and knots_z must be 1-D of equal length >= 2")
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
            raise ValueError("knots must be finite")
        if y[0] != 0.0 or np.any(np.diff(y) <= 0.0):
            raise ValueError("knots_y must start at 0 and increase strictly")
        if z[-1] != z[0]:
            raise ValueError("periodic profile needs knots_z[-1] == knots_z[0]")
        self.y, self.z = y, z
        self.period = float(y[-1])
        self.zmin, self.zmax = float(z.min()), float(z.max())
        self.resolution = pl_resolution(y, z, periodic=True)

    def height(self, y):
        y = _as_array(y)
        return np.interp(np.mod(y, self.period), self.y, self.z)

    def moments(self):
        i1, i2 = pl_moments(self.y, self.z)
        return i1 / self.period, i2 / self.period

    def affine(self, scale, offset=0.0):
        t = PiecewiseLinear(self.y, scale * self.z + offset)
        t.name, t.design_wavelengths = self.name, self.design_wavelengths
        return t

    def __repr__(self):
        return f"PiecewiseLinear(knots_y={self.y.tolist()}, knots_z={self.z.tolist()})"


class ScaledTerrain(PeriodicTerrain):
    """``height(y) = factor * base.height(y)`` (how Table 3 relates terrains 3, 5, 7 to 2, 4, 6)."""

    def __init__(self, base: PeriodicTerrain, factor: float):
        self.base = base
        self.factor = _finite("factor", factor)
        self.period = base.period
        lo, hi = self.factor * base.zmin, self.factor * base.zmax
        self.zmin, self.zmax = min(lo, hi), max(lo, hi)
        self.resolution = base.resolution
        self.design_wavelengths = base.design_wavelengths
        self.name = f"{self.factor:g} x {base.name}"

    def height(self, y):
        return self.factor * self.base.height(y)

    def moments(self):
        m, p = self.base.moments()
        return self.factor * m, self.factor**2 * p

    def affine(self, scale, offset=0.0):
        return self.base.affine(scale * self.factor, offset)

    def __repr__(self):
        return f"ScaledTerrain({self.base!r}, {self.factor})"


# --------------------------------------------------------------------------- statistics
@dataclass(frozen=True)
class TerrainStats:
    """Exact statistics over one period (or the sampled range of a non-periodic CSV)."""

    mean: float
    variance: float         #: population variance, E[(z - mean)^2]
    power: float            #: average power, E[z^2] = variance + mean^2
    sample_variance: float  #: variance * N / (N - 1): the paper's (Bessel-corrected) convention
    samples: int            #: the N used for ``sample_variance``


def terrain_stats(terrain: Terrain, samples: int = PAPER_SAMPLES) -> TerrainStats:
    """Mean, variance and average power of ``terrain`` over one period, computed exactly.

    ``sample_variance`` applies Bessel's correction for ``samples`` points per period,
    the convention that reproduces every variance printed in Table 3 (see module doc).
    """
    if isinstance(samples, bool) or not isinstance(samples, numbers.Integral) or samples < 2:
        raise ValueError(f"samples must be an integer >= 2, got {samples!r}")
    if isinstance(terrain, Flat):
        m, p = terrain.h, terrain.h**2
    elif hasattr(terrain, "moments"):
        m, p = terrain.moments()
    else:
        raise ValueError(f"{type(terrain).__name__} has no exact moments (needs .moments())")
    v = max(p - m * m, 0.0)
    return TerrainStats(float(m), float(v), float(p), float(v * samples / (samples - 1)),
                        int(samples))


def terrain_psd(terrain: Terrain, fs: float = 100.0, n_periods: int = 64,
                seg_periods: int = 4, length: float | None = None):
    """Welch PSD of the profile sampled at ``fs`` samples/r0 (``scipy.signal.welch``).

    Periodic terrains are sampled over ``n_periods`` periods with segments of
    ``seg_periods`` periods (so every harmonic of the period is a frequency bin);
    others over ``length`` r0 (default 512) with 4096-sample segments.  Returns
    ``(f [cycles/r0], S [r0^2 / (cycles/r0)])``; the mean is removed (``detrend='constant'``).
    """
    from scipy.signal import welch

    fs = _finite("fs", fs, 0.0, lo_open=True)
    P = getattr(terrain, "period", math.inf)
    if length is None and math.isfinite(P):
        ints = isinstance(n_periods, numbers.Integral) and isinstance(seg_periods,
                                                                      numbers.Integral)
        if not (ints and 1 <= seg_periods <= n_periods):
            raise ValueError("need integers 1 <= seg_periods <= n_periods")
        n, nseg = int(round(n_periods * P * fs)), int(round(seg_periods * P * fs))
    else:
        L = 512.0 if length is None else _finite("length", length, 0.0, lo_open=True)
        n = int(round(L * fs))
        nseg = min(4096, n)
    if n < 8 or n > 2**26:
        raise ValueError(f"PSD needs between 8 and 2**26 samples, got {n}")
    y = np.arange(n) / fs
    return welch(terrain.height(y), fs=fs, nperseg=nseg, detrend="constant")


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


# --------------------------------------------------------------------------- CSV terrains
class TerrainFileError(ValueError):
    """A malformed terrain file; the message names the file and the line."""


class CsvTerrain(PeriodicTerrain):
    """Linear interpolation through user samples ``(y_i, z_i)`` [r0], ``y`` strictly increasing.

    ``outside`` chooses the behaviour beyond the sampled range:

    * ``"hold"`` (default): the end values continue as level ground, so
      ``height(y) = z_0`` for ``y < y_0`` and ``z_n`` for ``y > y_n``.  Statistics
      are over the sampled range ``[y_0, y_n]``.
    * ``"periodic"``: the profile repeats with ``period`` (default ``y_n - y_0``,
      which needs ``z_n == z_0``; a longer period closes the profile with a straight
      segment from ``(y_n, z_n)`` to ``(y_0 + period, z_0)``).  Statistics are over one period.
    """

    name = "csv"

    def __init__(self, y, z, outside: str = "hold", period: float | None = None,
                 source: str = "<arrays>"):
        y = np.asarray(y, float)
        z = np.asarray(z, float)
        if y.ndim != 1 or y.shape != z.shape:
            raise ValueError(f"{source}: y and z must be 1-D of equal length")
        if y.size < 2:
            raise ValueError(f"{source}: a terrain needs at least 2 points, got {y.size}")
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
            raise ValueError(f"{source}: y and z must be finite (no NaN/inf)")
        if np.any(np.diff(y) <= 0.0):
            i = int(np.flatnonzero(np.diff(y) <= 0.0)[0]) + 1
            raise ValueError(f"{source}: y must increase strictly (point {i}: y = {y[i]!r} "
                             f"after {y[i - 1]!r})")
        if outside not in ("hold", "periodic"):
            raise ValueError(f"outside must be 'hold' or 'periodic', got {outside!r}")
        self.y, self.z, self.outside, self.source = y, z, outside, source
        span = float(y[-1] - y[0])
        if outside == "periodic":
            P = span if period is None else _finite("period", period, 0.0, lo_open=True)
            if P < span:
                raise ValueError(f"{source}: period {P} is shorter than the sampled span {span}")
            if P == span and z[-1] != z[0]:
                raise ValueError(f"{source}: periodic repeat needs the last z ({z[-1]!r}) to "
                                 f"equal the first ({z[0]!r}); or pass period > {span} to close "
                                 "the profile with a straight segment")
            if P > span:
                self._ky = np.append(y, y[0] + P) - y[0]
                self._kz = np.append(z, z[0])
            else:
                self._ky, self._kz = y - y[0], z.copy()
            self.period = P
            self.resolution = pl_resolution(self._ky, self._kz, periodic=True)
        else:
            if period is not None:
                raise ValueError("period applies only with outside='periodic'")
            self.period = math.inf
            self.resolution = pl_resolution(y, z)
        self.zmin, self.zmax = float(z.min()), float(z.max())

    @classmethod
    def from_file(cls, path, outside: str = "hold", period: float | None = None,
                  delimiter: str | None = None) -> "CsvTerrain":
        """Read two columns ``y, z`` [r0]; an optional first header line; ``#`` comments.

        Columns are split on ``delimiter`` (default: ``,`` if the line has one, else
        whitespace).  Raises :class:`TerrainFileError` naming the file and line.
        """
        path = os.fspath(path)
        try:
            with open(path, newline="", encoding="utf-8-sig") as fh:
                lines = fh.read().splitlines()
        except OSError as exc:
            raise TerrainFileError(f"{path}: cannot read terrain file ({exc.strerror})") from None
        except UnicodeDecodeError:
            raise TerrainFileError(f"{path}: not a text file") from None
        ys, zs = [], []
        first = _first_content_line(lines)
        for lineno, raw in enumerate(lines, start=1):
            text = raw.split("#", 1)[0].strip()
            if not text:
                continue
            if delimiter is not None:
                fields = next(csv.reader([text], delimiter=delimiter))
            elif "," in text:
                fields = next(csv.reader([text]))
            else:
                fields = text.split()
            fields = [f.strip() for f in fields]
            try:
                vals = [float(f) for f in fields]
            except ValueError:
                header = lineno == first and not any(_is_float(f) for f in fields)
                if header:
                    continue  # a header line: the first content line, no numeric field
                bad = next(f for f in fields if not _is_float(f))
                raise TerrainFileError(f"{path}:{lineno}: non-numeric value {bad!r} "
                                       f"in line {raw.strip()!r}") from None
            if len(vals) != 2:
                raise TerrainFileError(f"{path}:{lineno}: expected 2 columns (y, z), got "
                                       f"{len(vals)} in line {raw.strip()!r}")
            if not all(math.isfinite(v) for v in vals):
                raise TerrainFileError(f"{path}:{lineno}: NaN or infinite value in line "
                                       f"{raw.strip()!r}")
            if ys and vals[0] <= ys[-1][0]:
                raise TerrainFileError(f"{path}:{lineno}: y must increase strictly, got "
                                       f"{vals[0]!r} after {ys[-1][0]!r} (line {ys[-1][1]})")
            ys.append((vals[0], lineno))
            zs.append(vals[1])
        if len(ys) < 2:
            raise TerrainFileError(f"{path}: a terrain needs at least 2 data points, "
                                   f"found {len(ys)}")
        try:
            return cls([v for v, _ in ys], zs, outside=outside, period=period, source=path)
        except TerrainFileError:
            raise
        except ValueError as exc:
            msg = str(exc)
            raise TerrainFileError(msg if msg.startswith(path) else f"{path}: {msg}") from None

    def to_file(self, path, header: bool = True) -> None:
        """Write the samples as ``y,z`` CSV (exact round trip with :meth:`from_file`)."""
        with open(path, "w") as fh:
            if header:
                fh.write("y,z\n")
            for a, b in zip(self.y, self.z, strict=True):
                fh.write(f"{float(a)!r},{float(b)!r}\n")

    def height(self, y):
        y = _as_array(y)
        if self.outside == "periodic":
            return np.interp(np.mod(y - self.y[0], self.period), self._ky, self._kz)
        return np.interp(y, self.y, self.z)

    def moments(self):
        if self.outside == "periodic":
            i1, i2 = pl_moments(self._ky, self._kz)
            return i1 / self.period, i2 / self.period
        i1, i2 = pl_moments(self.y, self.z)
        span = self.y[-1] - self.y[0]
        return i1 / span, i2 / span

    def affine(self, scale, offset=0.0):
        return CsvTerrain(self.y, scale * self.z + offset, self.outside,
                          None if self.outside == "hold" else self.period, self.source)

    def __repr__(self):
        return f"CsvTerrain({self.source!r}, {self.y.size} points, outside={self.outside!r})"


def _is_float(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def _first_content_line(lines):
    for i, raw in enumerate(lines, start=1):
        if raw.split("#", 1)[0].strip():
            return i
    return 0


# --------------------------------------------------------------------------- random terrains
SPECTRA = ("lowpass", "bandpass")


class RandomTerrain(PeriodicTerrain):
    """Seeded random periodic terrain with an exact mean and variance.

    A random-phase sum of the harmonics ``f_n = n / period`` with amplitudes
    ``sqrt(S(f_n))`` is synthesised on a grid of step ``dy`` and linearly
    interpolated (periodic); the result is shifted and scaled so that the *exact*
    mean and variance of the interpolated profile equal ``mean`` and ``variance``.

    ``spectrum``: shape of the height PSD ``S(f)`` (``f`` in cycles/r0,
    ``fc = 1/corner_wavelength``):

    * ``"lowpass"``: ``1 / (1 + (f/fc)**(2*order))`` (Butterworth, flat below fc);
    * ``"bandpass"``: ``exp(-((f - fc) / (bandwidth * fc))**2 / 2)`` (peak at the corner);
    * a callable ``S(f) -> array >= 0``.

    Harmonics above ``1/min_wavelength`` (default ``corner_wavelength / 8``) are
    omitted; ``dy`` defaults to ``min_wavelength / 8``.  The same arguments and
    ``seed`` always give the same terrain.
    """

    name = "random"

    def __init__(self, mean: float = 0.0, variance: float = 0.0025,
                 corner_wavelength: float = 1.0, seed: int = 0, period: float = 64.0,
                 spectrum="lowpass", order: int = 2, bandwidth: float = 0.25,
                 min_wavelength: float | None = None, dy: float | None = None):
        self.mean = _finite("mean", mean)
        self.variance = _finite("variance", variance, 0.0)
        lc = _finite("corner_wavelength", corner_wavelength, 0.0, lo_open=True)
        self.period = _finite("period", period, 0.0, lo_open=True)
        if self.period < lc:
            raise ValueError(f"period ({self.period}) must be >= corner_wavelength ({lc})")
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        lmin = lc / 8.0 if min_wavelength is None else _finite(
            "min_wavelength", min_wavelength, 0.0, lo_open=True)
        if lmin > lc:
            raise ValueError(f"min_wavelength ({lmin}) must be <= corner_wavelength ({lc})")
        step = lmin / 8.0 if dy is None else _finite("dy", dy, 0.0, lo_open=True)
        n = int(math.ceil(self.period / step))
        if n > 2**24:
            raise ValueError(f"grid of {n} points is too fine; raise dy or min_wavelength")
        if 2.0 * self.period / n > lmin:
            raise ValueError(f"dy must be <= min_wavelength / 2 = {lmin / 2}")
        fc = 1.0 / lc
        f = np.arange(1, n // 2) / self.period
        f = f[f <= 1.0 / lmin * (1 + 1e-12)]
        if callable(spectrum):
            S = np.asarray(spectrum(f), float)
            if S.shape != f.shape or not np.all(np.isfinite(S)) or np.any(S < 0):
                raise ValueError("spectrum(f) must return finite values >= 0, one per frequency")
        elif spectrum == "lowpass":
            if isinstance(order, bool) or not isinstance(order, numbers.Integral) or order < 1:
                raise ValueError(f"order must be a positive integer, got {order!r}")
            S = 1.0 / (1.0 + (f / fc) ** (2 * order))
        elif spectrum == "bandpass":
            bw = _finite("bandwidth", bandwidth, 0.0, lo_open=True)
            S = np.exp(-0.5 * ((f - fc) / (bw * fc)) ** 2)
        else:
            raise ValueError(f"spectrum must be one of {SPECTRA} or a callable, got {spectrum!r}")
        if not np.any(S > 0):
            raise ValueError("spectrum is zero at every harmonic of the period")
        self.seed, self.corner_wavelength, self.min_wavelength = int(seed), lc, lmin
        self.spectrum = spectrum
        rng = np.random.default_rng(self.seed)
        phase = rng.uniform(0.0, TWO_PI, f.size)
        spec = np.zeros(n // 2 + 1, complex)
        spec[1:1 + f.size] = np.sqrt(S) * np.exp(1j * phase)
        x = np.fft.irfft(spec, n)
        self._ky = np.linspace(0.0, self.period, n + 1)
        xk = np.append(x, x[0])
        i1, i2 = pl_moments(self._ky, xk)
        m0, v0 = i1 / self.period, i2 / self.period - (i1 / self.period) ** 2
        s = math.sqrt(self.variance / v0) if v0 > 0 else 0.0
        self._kz = self.mean + s * (xk - m0)
        self._kz[-1] = self._kz[0]
        self.frequencies, self.psd_shape = f, S
        self.zmin, self.zmax = float(self._kz.min()), float(self._kz.max())
        self.resolution = pl_resolution(self._ky, self._kz, periodic=True)
        self.design_wavelengths = (lc,) if spectrum == "bandpass" else ()

    def height(self, y):
        # uniform grid: direct indexing instead of np.interp's binary search
        y = _as_array(y)
        n = self._kz.size - 1
        u = np.mod(y, self.period) * (n / self.period)
        i = np.minimum(u.astype(np.intp), n - 1)
        u -= i
        z0 = self._kz[i]
        return z0 + u * (self._kz[i + 1] - z0)

    def moments(self):
        i1, i2 = pl_moments(self._ky, self._kz)
        return i1 / self.period, i2 / self.period

    def affine(self, scale, offset=0.0):
        t = object.__new__(RandomTerrain)
        t.__dict__.update(self.__dict__)
        t._kz = scale * self._kz + offset
        t.zmin, t.zmax = float(t._kz.min()), float(t._kz.max())
        t.mean, t.variance = scale * self.mean + offset, scale * scale * self.variance
        return t

    def __repr__(self):
        return (f"RandomTerrain(mean={self.mean}, variance={self.variance}, "
                f"corner_wavelength={self.corner_wavelength}, seed={self.seed}, "
                f"period={self.period}, spectrum={self.spectrum!r})")
