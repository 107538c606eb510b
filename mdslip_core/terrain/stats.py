"""Terrain statistics: Table 3's mean, variance and average power (exact), and Welch PSDs
(Fig 12).  See :mod:`mdslip_core.terrain.paper` for the variance convention."""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from mdslip_core.terrain.base import Flat, Terrain
from mdslip_core.validate import check_finite

PAPER_SAMPLES = 800  #: samples per period behind the Bessel-corrected variance column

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

    fs = check_finite("fs", fs, 0.0, lo_open=True)
    P = getattr(terrain, "period", math.inf)
    if length is None and math.isfinite(P):
        ints = isinstance(n_periods, numbers.Integral) and isinstance(seg_periods,
                                                                      numbers.Integral)
        if not (ints and 1 <= seg_periods <= n_periods):
            raise ValueError("need integers 1 <= seg_periods <= n_periods")
        n, nseg = int(round(n_periods * P * fs)), int(round(seg_periods * P * fs))
    else:
        L = 512.0 if length is None else check_finite("length", length, 0.0, lo_open=True)
        n = int(round(L * fs))
        nseg = min(4096, n)
    if n < 8 or n > 2**26:
        raise ValueError(f"PSD needs between 8 and 2**26 samples, got {n}")
    y = np.arange(n) / fs
    return welch(terrain.height(y), fs=fs, nperseg=nseg, detrend="constant")
