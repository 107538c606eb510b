"""Seeded families of Table 3 terrains (issue 9): many shapes, one set of statistics.

Table 3 fixes only each terrain's mean, variance and average power; the shapes are ours
(docs/terrains.md).  :func:`terrain_family` gives, for a paper terrain 2..7, ``K`` seeded
realizations of different shapes, wavelengths, phases and periods, every one with exactly
the statistics of our base terrain (so each rounds to every printed digit of its Table 3
row, with the variance convention of docs/terrains.md).  Terrains 3, 5, 7 are literally
``ScaledTerrain(realization of 2, 4, 6, 2.0)``.

The statistics convention: Table 3's variance column is the population variance times
``N/(N-1)`` with **N = 800 samples per 8 r0** (the paper's period and our sampling).  A
long period cannot satisfy row 3 under that convention (N = 100 samples/r0 times a
period > 10.19 r0 leaves the admissible interval, docs/terrains.md), so every
realization is built on **8 r0 statistics windows**: each window ``[8j, 8j + 8]`` has
exactly the target mean and population variance (N = 800 samples in it), and therefore
so does every union of whole windows, the whole period included.  The periodic
realizations with period 8 or 8/k satisfy this trivially; the *windowed* ones (period
8 W, W = 2, 3 or :data:`LONG_WINDOWS`) are normalised window by window, continuously
across the seams (see :class:`WindowedTerrain`).  ``W = LONG_WINDOWS`` gives a period
of 16384 r0, longer than any campaign run (1000 strides of at most ~12 r0), so such a
realization is non-periodic over the whole run.  "Exactly" means the exact moments (of the
piecewise-linear interpolant for the windowed slots): 800 point samples per window taken
literally miss a printed digit in most windows of slots 3-7 (docs/ablations.md, item 3).

Slots (realization ``i`` uses slot ``i % 8``; ``i >= 8`` repeat them with new draws)::

    0  the terrain's own kind, closed form, period 8
    1  own kind, closed form, period 8/2 or 8/3 (shorter features)
    2  own kind, closed form, period 8, long-wavelength emphasis
    3  own kind, windowed, period 16
    4  own kind, windowed, period 24
    5  own kind, windowed, non-periodic over the run (period 16384)
    6  band-limited random (Gaussian band around a random wavelength), non-periodic
    7  band-limited random (low-pass), non-periodic

A realization depends only on ``(seed, base terrain, i)``: ``terrain_family(n, K, seed)``
is a prefix of ``terrain_family(n, K + 1, seed)``.
"""
from __future__ import annotations

import math
import numbers
from functools import lru_cache

import numpy as np

from mdslip_core.terrain.base import Terrain
from mdslip_core.terrain.paper import _BASE, PAPER_PERIOD
from mdslip_core.terrain.sampled import grid_height
from mdslip_core.terrain.shapes import (
    Mounds,
    MultiSine,
    PeriodicTerrain,
    PiecewiseLinear,
    ScaledTerrain,
)

WINDOW = PAPER_PERIOD       #: length of a statistics window [r0]
WINDOW_SAMPLES = 800        #: grid intervals per window (the N of Table 3's variance)
DY = WINDOW / WINDOW_SAMPLES
LONG_WINDOWS = 2048         #: windows of a non-periodic realization (period 16384 r0)
KINDS = {2: "rolling", 4: "mounds", 6: "terraces"}
SLOTS = ("closed form P=8", "closed form P=8/k", "closed form P=8 long", "windowed P=16",
         "windowed P=24", "windowed non-periodic", "band-limited (band-pass)",
         "band-limited (low-pass)")


# --------------------------------------------------------------------------- public API
def terrain_family(terrain: int, K: int = 8, seed: int = 0) -> list[Terrain]:
    """``K`` realizations of paper terrain ``terrain`` (2..7) from ``seed``."""
    _check(terrain, K, seed)
    return [family_realization(terrain, i, seed) for i in range(int(K))]


def family_realization(terrain: int, index: int, seed: int = 0) -> Terrain:
    """Realization ``index`` of paper terrain ``terrain`` (2..7); 3, 5, 7 are 2x 2, 4, 6."""
    _check(terrain, index + 1, seed)
    terrain, index, seed = int(terrain), int(index), int(seed)
    if terrain % 2 == 1:
        base = family_realization(terrain - 1, index, seed)
        t = ScaledTerrain(base, 2.0)
        _label(t, terrain, index, seed, base.kind, base.slot, base.windows)
        t.dominant_wavelength = base.dominant_wavelength
        return t
    return _base_realization(terrain, index, seed)


def _check(terrain, K, seed):
    for name, v, lo in (("terrain", terrain, 2), ("K", K, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < lo:
            raise ValueError(f"family {name} must be an integer >= {lo}, got {v!r}")
    if terrain > 7:
        raise ValueError(f"family terrain must be an integer 2..7, got {terrain!r}")


def _label(t, terrain, index, seed, kind, slot, windows):
    t.paper_number, t.family_index, t.family_seed = terrain, index, seed
    t.kind, t.slot, t.windows = kind, slot, windows
    t.name = f"T{terrain}#{index} {kind}/{SLOTS[slot]}"


@lru_cache(maxsize=64)
def _base_realization(b: int, i: int, seed: int) -> PeriodicTerrain:
    _, _, mean, var = _BASE[b]
    rng = np.random.default_rng([int(seed), b, i])
    slot = i % 8
    kind = KINDS[b]
    if slot <= 2:
        P = PAPER_PERIOD / (1 if slot != 1 else int(rng.integers(2, 4)))
        shape = _CLOSED[kind](rng, P, long=(slot == 2))
        t = shape.normalised(mean, var)
        windows = 1
    else:
        windows = {3: 2, 4: 3}.get(slot, LONG_WINDOWS)
        if slot >= 6:
            kind = "band-limited"
        g, bump = _WINDOWED[kind](rng, windows, lowpass=(slot == 7))
        t = WindowedTerrain(g, bump, mean, var)
    _label(t, b, i, seed, kind, slot, windows)
    t.dominant_wavelength = dominant_wavelength(t)
    return t


# --------------------------------------------------------------------------- closed forms
def _wavelengths(rng, n, lo, hi):
    return np.exp(rng.uniform(math.log(lo), math.log(hi), n))


def _harmonics(P, lams):
    """Distinct harmonic numbers of period ``P`` nearest the wavelengths ``lams``."""
    out = []
    for lam in lams:
        h = max(1, int(round(P / lam)))
        while h in out:
            h += 1
        out.append(h)
    return out


def _closed_rolling(rng, P, long=False):
    n = int(rng.integers(2, 5))
    lo, hi = (2.0, 8.0) if long else (0.6, 6.0)
    h = _harmonics(P, _wavelengths(rng, n, lo, min(hi, P)))
    amp = rng.uniform(0.3, 1.0, n) / np.sqrt(np.array(h, float))  # longer = larger
    return MultiSine(P, h, amp, rng.uniform(0.0, 2 * math.pi, n))


def _closed_mounds(rng, P, long=False):
    m = int(rng.integers(1, 3)) if long else max(1, int(round(P / rng.uniform(1.2, 3.0))))
    sp = P / m
    c = (np.arange(m) + 0.5 + rng.uniform(-0.08, 0.08, m)) * sp
    w = rng.uniform(0.2, 0.4, m) * sp
    h = rng.uniform(0.5, 1.0, m)
    return Mounds(P, c, w, h)


def _closed_terraces(rng, P, long=False):
    ys, zs = _terrace_knots(rng, 0.0, P, (1.0, 2.5) if long else (0.35, 1.4))
    return PiecewiseLinear(ys, zs)


def _terrace_knots(rng, y0, y1, plateau, level0=0.0):
    """Plateaus of random length in ``plateau`` and levels in [-1.7, 0] between y0 and y1,
    joined by ramps of 0.1-0.25 r0, returning to ``level0`` at y1."""
    ys, zs, y, z = [y0], [level0], y0, level0
    while True:
        L = rng.uniform(*plateau)
        ramp = rng.uniform(0.1, 0.25)
        if y + L + ramp + 0.5 > y1:
            break
        y += L
        znew = z + rng.choice((-1.0, 1.0)) * rng.uniform(0.3, 0.8)
        znew = float(-abs(znew) if znew > 0 else max(znew, -1.7 - (znew + 1.7)))
        ys += [y, y + ramp]
        zs += [z, znew]
        y, z = y + ramp, znew
    ramp = min(0.25, 0.5 * (y1 - y))
    ys += [y1 - ramp, y1]
    zs += [z, level0]
    return np.array(ys), np.array(zs)


_CLOSED = {"rolling": _closed_rolling, "mounds": _closed_mounds, "terraces": _closed_terraces}


# --------------------------------------------------------------------------- windowed
def _grid(windows):
    return np.arange(windows * WINDOW_SAMPLES) * DY


def _spectral(rng, windows, S):
    """Random-phase sum of the harmonics of 8 W with amplitudes sqrt(S(f)), on the grid."""
    n = windows * WINDOW_SAMPLES
    f = np.arange(n // 2 + 1) / (windows * WINDOW)
    amp = np.sqrt(np.where(f > 0, S(f), 0.0))
    spec = amp * np.exp(1j * rng.uniform(0.0, 2 * math.pi, f.size))
    return np.fft.irfft(spec, n)


def _win_rolling(rng, windows, lowpass=False):
    n = int(rng.integers(3, 6))
    lams = _wavelengths(rng, n, 0.6, 6.0)
    fs = 1.0 / lams
    w = rng.uniform(0.3, 1.0, n) * np.sqrt(lams / 6.0)
    width = 0.5 / (windows * WINDOW)  # each line: within half a harmonic spacing

    def S(f):
        return sum(a * a * np.exp(-0.5 * ((f - f0) / width) ** 2) for a, f0 in zip(w, fs,
                                                                                strict=True))
    return _spectral(rng, windows, S), "tukey"


def _win_band(rng, windows, lowpass=False):
    lc = float(np.exp(rng.uniform(math.log(1.0), math.log(6.0))))
    fc = 1.0 / lc
    fmax = 1.0 / 0.4  # nothing shorter than 0.4 r0

    def S(f):
        if lowpass:
            s = 1.0 / (1.0 + (f / fc) ** 4)
        else:
            s = np.exp(-0.5 * ((f - fc) / (0.3 * fc)) ** 2)
        return np.where(f <= fmax, s, 0.0)
    return _spectral(rng, windows, S), "tukey"


def _win_mounds(rng, windows, lowpass=False):
    L = windows * WINDOW
    mean_sp = rng.uniform(1.2, 3.5)
    y = _grid(windows)
    g = np.zeros_like(y)
    c = rng.uniform(0.45, 0.7) * mean_sp
    while True:
        sp = rng.uniform(0.6, 1.4) * mean_sp
        w = rng.uniform(0.2, 0.42) * min(sp, mean_sp)
        if c + w >= L - 0.05:
            break
        i0, i1 = int(max(0.0, c - w) / DY), int(math.ceil((c + w) / DY)) + 1
        d = y[i0:i1] - c
        g[i0:i1] += np.where(np.abs(d) < w, rng.uniform(0.5, 1.0) *
                             np.cos(0.5 * math.pi * d / w) ** 2, 0.0)
        c += sp
    return g, "taper"


def _win_terraces(rng, windows, lowpass=False):
    ys, zs = _terrace_knots(rng, 0.0, windows * WINDOW, (0.35, 2.0))
    return np.interp(_grid(windows), ys, zs), "ramp"


_WINDOWED = {"rolling": _win_rolling, "mounds": _win_mounds, "terraces": _win_terraces,
             "band-limited": _win_band}


def _bump(kind):
    """Window correction shape on the 801 window knots: zero at both ends."""
    u = np.arange(WINDOW_SAMPLES + 1) * DY
    taper = {"ramp": 0.1, "taper": 0.5, "tukey": 1.0}[kind]
    r = np.clip(np.minimum(u, WINDOW - u) / taper, 0.0, 1.0)
    return r if kind == "ramp" else np.sin(0.5 * math.pi * r) ** 2


def _int1(z):
    """Exact integral over a window of the linear interpolant (rows = windows)."""
    return DY * (0.5 * (z[..., 0] + z[..., -1]) + z[..., 1:-1].sum(-1))


def _int2(a, b):
    """Exact integral of the product of two linear interpolants on the window grid."""
    a0, a1, b0, b1 = a[..., :-1], a[..., 1:], b[..., :-1], b[..., 1:]
    return DY / 6.0 * np.sum(2 * a0 * b0 + a0 * b1 + a1 * b0 + 2 * a1 * b1, axis=-1)


class WindowedTerrain(PeriodicTerrain):
    """A periodic profile on a uniform 0.01 r0 grid whose every 8 r0 window has exactly
    the given mean and population variance, continuous across the window seams.

    From a continuous raw profile ``g`` (samples of ``W`` windows, periodic), window ``j``
    becomes ``u_j = g (1 + c_j b) + a_j b``: ``b`` is a bump that is 0 at both seams and 1
    inside (cos^2 tapers of 1 r0 for the smooth kinds, so ``u`` is as smooth as ``g``;
    0.5 r0 for mounds; straight 0.1 r0 ramps for terraces), so near the seams ``u = g``
    and the profile stays continuous.  ``a_j`` makes the window mean exactly 0 and the
    amplitude factor ``c_j`` (the root nearest 0) makes its mean square exactly ``V``,
    one constant for all windows: the raw variance of ``g`` (raised if one window
    cannot reach it, which the seeds used here never need).
    Then ``z = mean + sqrt(variance / V) u``.  Moments are exact for the piecewise-linear
    interpolant (closed form, :func:`window_moments`).
    """
    _engine_kind = "grid"  #: :mod:`mdslip_core.terrain.encode` layout (this class only)

    name = "windowed"

    def __init__(self, g, bump: str, mean: float, variance: float):
        g = np.asarray(g, float)
        n = g.size
        if n % WINDOW_SAMPLES or n == 0 or not np.all(np.isfinite(g)):
            raise ValueError("raw profile must be finite samples of whole windows")
        W = n // WINDOW_SAMPLES
        r = np.empty((W, WINDOW_SAMPLES + 1))
        r[:, :-1] = g.reshape(W, WINDOW_SAMPLES)       # windows share their seam knots
        r[:-1, -1] = r[1:, 0]
        r[-1, -1] = r[0, 0]
        b = _bump(bump)
        Ib = _int1(b)
        h = r * b
        e = r - (_int1(r) / Ib)[:, None] * b
        f = h - (_int1(h) / Ib)[:, None] * b
        E, F, G = _int2(e, e), _int2(e, f), _int2(f, f)
        if np.any(G <= 0):
            raise ValueError("raw profile is zero inside a window")
        qmin = E - F * F / G
        V = max(float(np.mean(g * g) - np.mean(g) ** 2), 1.05 * float(np.max(qmin)) / WINDOW)
        disc = np.sqrt(np.maximum(F * F - G * (E - WINDOW * V), 0.0))
        c1, c2 = (-F + disc) / G, (-F - disc) / G
        lam = np.where(np.abs(c1) <= np.abs(c2), c1, c2)
        u = e + lam[:, None] * f  # = r (1 + c b) + a b
        scale = math.sqrt(variance / V)
        zwin = mean + scale * u
        kz = np.empty(n + 1)
        kz[:-1] = zwin[:, :-1].reshape(-1)
        kz[-1] = kz[0]
        self._kz = kz
        self.period = W * WINDOW
        self.bump, self.lam = bump, lam
        self.zmin, self.zmax = float(kz.min()), float(kz.max())
        self.resolution = grid_resolution(kz)

    def height(self, y):
        return grid_height(self._kz, self.period, y)

    def window_moments(self):
        """Exact (mean of z, mean of z**2) of every 8 r0 window, arrays of length W."""
        W = (self._kz.size - 1) // WINDOW_SAMPLES
        z = np.empty((W, WINDOW_SAMPLES + 1))
        z[:, :-1] = self._kz[:-1].reshape(W, WINDOW_SAMPLES)
        z[:, -1] = self._kz[WINDOW_SAMPLES::WINDOW_SAMPLES]
        return _int1(z) / WINDOW, _int2(z, z) / WINDOW

    def moments(self):
        m, p = self.window_moments()
        return float(np.mean(m)), float(np.mean(p))

    def affine(self, scale, offset=0.0):
        t = object.__new__(WindowedTerrain)
        t.__dict__.update(self.__dict__)
        t._kz = scale * self._kz + offset
        t.zmin, t.zmax = sorted((float(t._kz.min()), float(t._kz.max())))
        return t

    def __repr__(self):
        return f"WindowedTerrain(period={self.period}, bump={self.bump!r})"


def grid_resolution(kz, tol: float = 0.0) -> float:
    """Shortest monotone stretch [r0] of the periodic linear interpolant of the uniform
    grid samples ``kz`` (step :data:`DY`, ``kz[-1] == kz[0]``), as ``pl_resolution``
    defines it (vectorised).  ``tol > 0`` ignores pairs of turning points whose height
    excursion is below ``tol``."""
    z = np.concatenate([kz, kz[1:]])             # two periods: turns at the seam are seen
    s = np.sign(np.diff(z))
    nz = np.flatnonzero(s)
    if nz.size < 2:
        return math.inf
    turn = nz[1:][s[nz[1:]] != s[nz[:-1]]]       # first sloped segment after each turn
    prev = nz[:-1][s[nz[1:]] != s[nz[:-1]]]      # last sloped segment before it
    if turn.size < 2:
        return 0.5 * (kz.size - 1) * DY
    start, end = (prev + 1) * DY, turn * DY      # turning region (flat if end > start)
    zt = z[turn]
    if tol > 0:
        keep = np.abs(np.diff(zt, prepend=zt[0] - 2 * tol)) >= tol
        start, end = start[keep], end[keep]
    widths = np.concatenate([(end - start)[end > start], start[1:] - end[:-1]])
    widths = widths[widths > 0]
    return float(widths.min()) if widths.size else DY


# --------------------------------------------------------------------------- spectra
def dominant_wavelength(t: PeriodicTerrain) -> float:
    """Wavelength [r0] of the strongest Fourier line of one period (sampled at 0.01 r0)."""
    n = int(round(t.period / DY))
    z = t.height(np.arange(n) * (t.period / n))
    p = np.abs(np.fft.rfft(z - z.mean())) ** 2
    p[0] = 0.0
    k = int(np.argmax(p))
    return float(t.period / k)


def window_stats(t) -> tuple[np.ndarray, np.ndarray]:
    """Per 8 r0 window (mean, mean of z**2) of a family member (one row for P <= 8)."""
    base, f = (t.base, t.factor) if isinstance(t, ScaledTerrain) else (t, 1.0)
    if isinstance(base, WindowedTerrain):
        m, p = base.window_moments()
    else:
        m0, p0 = base.moments()
        m, p = np.array([m0]), np.array([p0])
    return f * m, f * f * p
