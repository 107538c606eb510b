"""Periodic terrain shapes, vectorised pure functions of the world ``y`` [r0]: multi-sines,
mound trains, piecewise-linear profiles and scaled copies.  Each knows its exact first
and second moments over one period (``moments``), from which
:func:`mdslip_core.terrain.stats.terrain_stats` gives Table 3's statistics."""
from __future__ import annotations

import math

import numpy as np

from mdslip_core.limits import LENGTH_RANGE  # periods, widths, wavelengths
from mdslip_core.terrain.base import HEIGHT_RANGE, Terrain, positions
from mdslip_core.validate import check_array, check_finite

# Valid parameter ranges of the terrain constructors (issue 12), in r0 (and HEIGHT_RANGE).
MIN_SPACING = 1e-9           #: smallest knot / sample spacing (finite slopes, resolution)
HARMONIC_MAX = 10_000        #: largest MultiSine harmonic
MAX_POINTS = 2**24           #: most knots / samples / mounds a terrain holds

TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------- helpers
_as_array = positions  #: every height(y) validates y (see terrain.base)


def check_knots(name: str, y: np.ndarray, source: str = "") -> None:
    """ValueError unless ``y`` increases with steps >= :data:`MIN_SPACING`."""
    steps = np.diff(y)
    if np.any(steps < MIN_SPACING):
        i = int(np.flatnonzero(steps < MIN_SPACING)[0]) + 1
        raise ValueError(f"{source}{name} must increase by >= {MIN_SPACING} per point "
                         f"(point {i}: {y[i]!r} after {y[i - 1]!r})")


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
    i, j = nz[:-1], nz[1:]
    turn = s[i] != s[j]  # y of each turning region: (start, end), vectorised
    tb, te = y[i[turn] + 1], y[j[turn]]
    if tb.size == 0:
        return float(y[-1] - y[0]) / (2.0 if periodic else 1.0)
    widths = [(te - tb)[te > tb], tb[1:] - te[:-1]]
    if not periodic:
        widths.append(np.array([tb[0] - y[0], y[-1] - te[-1]]))
    widths = np.concatenate(widths)
    widths = widths[widths > 0]
    return float(widths.min()) if widths.size else float(np.min(np.diff(y)))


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
        mean = check_finite("mean", mean)
        variance = check_finite("variance", variance, 0.0)
        m, p = self.moments()
        v = p - m * m
        if v <= 0.0:
            raise ValueError(f"{self!r} is constant; it cannot be given variance {variance}")
        s = math.sqrt(variance / v)
        return self.affine(s, mean - s * m)


class MultiSine(PeriodicTerrain):
    """``z = offset + sum_i a_i sin(2 pi n_i y / period + phi_i)``, distinct integers ``n_i``.

    Valid: period in [1e-6, 1e6], 1 to 64 harmonics, integers in [1, 1e4]; amplitudes,
    offset in [-1e3, 1e3], phases in [-1e6, 1e6] (ValueError naming the field outside).
    """
    _engine_kind = "multisine"  #: :mod:`mdslip_core.terrain.encode` layout (this class only)

    name = "multi-sine"

    def __init__(self, period, harmonics, amplitudes, phases=None, offset=0.0):
        self.period = check_finite("period", period, *LENGTH_RANGE)
        try:
            n = np.asarray(harmonics, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"harmonics must be positive integers, got {harmonics!r}") from None
        if n.ndim != 1 or n.size == 0 or n.size > 64 or not np.all(np.isfinite(n)) \
                or not np.all(n == np.round(n)) or np.any(n < 1) or np.any(n > HARMONIC_MAX):
            raise ValueError(f"harmonics must be 1 to 64 integers in [1, {HARMONIC_MAX}], "
                             f"got {harmonics!r}")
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
        check_array("amplitudes", a, *HEIGHT_RANGE)
        check_array("phases", ph, -1e6, 1e6)
        self.harmonics = n.astype(int)
        self.amplitudes = a
        self.phases = ph
        self.offset = check_finite("offset", offset, *HEIGHT_RANGE)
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
    _engine_kind = "mounds"  #: :mod:`mdslip_core.terrain.encode` layout (this class only)

    name = "mounds"

    def __init__(self, period, centres, half_widths, heights, base=0.0):
        """Valid: period in [1e-6, 1e6], at most 2^24 mounds, centres in [-1e9, 1e9],
        half_widths in [1e-6, 1e6], heights and base in [-1e3, 1e3] (ValueError)."""
        self.period = check_finite("period", period, *LENGTH_RANGE)
        c = np.mod(check_array("centres", centres, -1e9, 1e9), self.period)
        w = np.asarray(half_widths, float)
        h = np.asarray(heights, float)
        if not (c.shape == w.shape == h.shape) or c.ndim != 1 or c.size == 0 \
                or c.size > MAX_POINTS:
            raise ValueError("centres, half_widths and heights must be 1-D of equal length "
                             f"in [1, {MAX_POINTS}]")
        check_array("half_widths", w, *LENGTH_RANGE)
        check_array("heights", h, *HEIGHT_RANGE)
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(w)) and np.all(w > 0)):
            raise ValueError("heights must be finite and half_widths finite and > 0")
        order = np.argsort(c)
        c, w, h = c[order], w[order], h[order]
        gaps = np.diff(np.concatenate([c, [c[0] + self.period]])) - w - np.roll(w, -1)
        if np.any(gaps < 0.0):
            raise ValueError("mounds overlap (modulo the period)")
        self.centres, self.half_widths, self.heights = c, w, h
        self.base = check_finite("base", base, *HEIGHT_RANGE)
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
    _engine_kind = "piecewise"  #: :mod:`mdslip_core.terrain.encode` layout (this class only)

    name = "piecewise-linear"

    def __init__(self, knots_y, knots_z):
        """Valid: 2 to 2^24 knots, knots_y from 0 increasing (steps >= 1e-9) to a period in
        [1e-6, 1e6], knots_z in [-1e3, 1e3] (ValueError naming the field outside)."""
        y = check_array("knots_y", knots_y, 0.0, LENGTH_RANGE[1])
        z = check_array("knots_z", knots_z, *HEIGHT_RANGE)
        if y.ndim != 1 or y.shape != z.shape or y.size < 2 or y.size > MAX_POINTS:
            raise ValueError(f"knots_y and knots_z must be 1-D of equal length in "
                             f"[2, {MAX_POINTS}]")
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
            raise ValueError("knots must be finite")
        if y[0] != 0.0:
            raise ValueError(f"knots_y must start at 0, got {y[0]!r}")
        check_knots("knots_y", y)
        if z[-1] != z[0]:
            raise ValueError("periodic profile needs knots_z[-1] == knots_z[0]")
        self.y, self.z = y, z
        self.period = check_finite("knots_y[-1] (period)", y[-1], *LENGTH_RANGE)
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
    _engine_kind = "scaled"  #: :mod:`mdslip_core.terrain.encode` layout (this class only)

    def __init__(self, base: PeriodicTerrain, factor: float):
        self.base = base
        self.factor = check_finite("factor", factor)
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
