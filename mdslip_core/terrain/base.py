"""Terrain interface: a ground profile ``z_g(y)`` evaluated on numpy arrays.

Subclasses implement :meth:`Terrain.height`.  ``zmin``/``zmax`` bound the profile
(used to limit event searches) and ``resolution`` is the shortest horizontal
feature length [r0] that event location must resolve.
"""
from __future__ import annotations

import numpy as np


class Terrain:
    """Ground height profile.  Default bounds are unknown (infinite)."""

    zmin: float = -np.inf
    zmax: float = np.inf
    resolution: float = 0.02

    def height(self, y):
        """Ground height at horizontal position(s) ``y`` (same shape as ``y``)."""
        raise NotImplementedError

    def __call__(self, y):
        return self.height(y)


class Flat(Terrain):
    """Level ground at constant height ``h`` (default 0, the paper's terrain 1)."""

    resolution = np.inf

    def __init__(self, h: float = 0.0):
        h = float(h)
        if not np.isfinite(h):
            raise ValueError(f"flat terrain height h must be finite, got {h!r}")
        self.h = h
        self.zmin = self.zmax = h

    def height(self, y):
        return np.full_like(np.asarray(y, dtype=float), self.h)

    def __repr__(self):
        return f"Flat(h={self.h})"


FLAT = Flat()
