"""Sampled terrains: user profiles from CSV files or arrays (linear interpolation) and
seeded random band-limited profiles."""
from __future__ import annotations

import math
import numbers
import os

import numpy as np

from mdslip_core.terrain.base import HEIGHT_RANGE, Y_RANGE
from mdslip_core.terrain.csv_file import (
    TerrainFileError,
    check_rows,
    content_line,
    header_line,
    read_lines,
    rows_fast,
    rows_slow,
)
from mdslip_core.terrain.shapes import (
    LENGTH_RANGE,
    MAX_POINTS,
    TWO_PI,
    PeriodicTerrain,
    _as_array,
    check_knots,
    pl_moments,
    pl_resolution,
)
from mdslip_core.validate import check_finite, quiet


def grid_height(kz, period: float, y):
    """Periodic linear interpolation of the heights ``kz`` on a uniform grid over one
    ``period`` (kz[-1] = kz[0]) at validated positions ``y``: direct indexing instead of
    np.interp's binary search (the engine's RANDOM kind repeats it bit for bit)."""
    y = _as_array(y)
    n = kz.size - 1
    u = np.mod(y, period) * (n / period)
    i = np.minimum(u.astype(np.intp), n - 1)
    u -= i
    z0 = kz[i]
    return z0 + u * (kz[i + 1] - z0)


# --------------------------------------------------------------------------- CSV terrains
class CsvTerrain(PeriodicTerrain):
    """Linear interpolation through user samples ``(y_i, z_i)`` [r0].

    Valid: 2 to 2^24 points, ``y`` finite in [-1e9, 1e9] and increasing by >= 1e-9 per
    point, ``z`` finite in [-1e3, 1e3] (ValueError naming the source otherwise).

    ``outside`` chooses the behaviour beyond the sampled range:

    * ``"hold"`` (default): the end values continue as level ground, so
      ``height(y) = z_0`` for ``y < y_0`` and ``z_n`` for ``y > y_n``.  Statistics
      are over the sampled range ``[y_0, y_n]``.
    * ``"periodic"``: the profile repeats with ``period`` (default ``y_n - y_0``,
      which needs ``z_n == z_0``; a longer period closes the profile with a straight
      segment from ``(y_n, z_n)`` to ``(y_0 + period, z_0)``).  Statistics are over one period.
    """
    _engine_kind = "csv"  #: :mod:`mdslip_core.terrain.encode` layout (this class only)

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
        if y.size > MAX_POINTS:
            raise ValueError(f"{source}: at most {MAX_POINTS} points, got {y.size}")
        if np.any(np.abs(y) > Y_RANGE[1]):
            raise ValueError(f"{source}: y must be in {list(Y_RANGE)}")
        if np.any(z < HEIGHT_RANGE[0]) or np.any(z > HEIGHT_RANGE[1]):
            raise ValueError(f"{source}: z must be in {list(HEIGHT_RANGE)}")
        check_knots("y", y, f"{source}: ")
        if outside not in ("hold", "periodic"):
            raise ValueError(f"outside must be 'hold' or 'periodic', got {outside!r}")
        self.y, self.z, self.outside, self.source = y, z, outside, source
        span = float(y[-1] - y[0])
        if outside == "periodic":
            P = span if period is None else check_finite("period", period, *LENGTH_RANGE)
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
        whitespace); fields may be quoted (``"1.5"``).  Valid values: ``y`` finite in
        [-1e9, 1e9], increasing by >= 1e-9 per line, ``z`` finite in [-1e3, 1e3], at
        least 2 data lines.  Anything else raises :class:`TerrainFileError` naming the
        file and (for a defect on one line) ``path:line:``.  Large files load at numpy
        speed (a valid 1e6-line file well under a second).
        """
        path = os.fspath(path)
        lines = read_lines(path)
        header = header_line(lines, delimiter)
        rows = rows_fast(lines, delimiter, header)
        if rows is None:  # a textual defect somewhere: find it line by line
            rows, linenos = rows_slow(path, lines, delimiter, header)
            line_of = linenos.__getitem__
        else:
            def line_of(k):
                return content_line(lines, k, header)
        check_rows(path, rows, line_of)
        try:
            return cls(rows[:, 0], rows[:, 1], outside=outside, period=period, source=path)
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
    _engine_kind = "grid"  #: :mod:`mdslip_core.terrain.encode` layout (this class only)

    name = "random"

    def __init__(self, mean: float = 0.0, variance: float = 0.0025,
                 corner_wavelength: float = 1.0, seed: int = 0, period: float = 64.0,
                 spectrum="lowpass", order: int = 2, bandwidth: float = 0.25,
                 min_wavelength: float | None = None, dy: float | None = None):
        self.mean = check_finite("mean", mean, *HEIGHT_RANGE)
        self.variance = check_finite("variance", variance, 0.0, 1e6)
        lc = check_finite("corner_wavelength", corner_wavelength, *LENGTH_RANGE)
        self.period = check_finite("period", period, *LENGTH_RANGE)
        if self.period < lc:
            raise ValueError(f"period ({self.period}) must be >= corner_wavelength ({lc})")
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        lmin = lc / 8.0 if min_wavelength is None else check_finite(
            "min_wavelength", min_wavelength, *LENGTH_RANGE)
        if lmin > lc:
            raise ValueError(f"min_wavelength ({lmin}) must be <= corner_wavelength ({lc})")
        step = lmin / 8.0 if dy is None else check_finite("dy", dy, 1e-9, LENGTH_RANGE[1])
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
            with quiet():  # far above the corner (f/fc)**(2 order) overflows: S = 0 exactly
                S = 1.0 / (1.0 + (f / fc) ** (2 * order))
        elif spectrum == "bandpass":
            bw = check_finite("bandwidth", bandwidth, 0.0, lo_open=True)
            with quiet():  # a very narrow band: the exponent overflows, S = 0 exactly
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
        return grid_height(self._kz, self.period, y)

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
