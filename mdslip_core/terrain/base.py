"""Terrain interface: a ground profile ``z_g(y)`` evaluated on numpy arrays.

Subclasses implement :meth:`Terrain.height`.  ``zmin``/``zmax`` bound the profile
(used to limit event searches) and ``resolution`` is the shortest horizontal
feature length [r0] that event location must resolve.

Contract of ``height(y)`` (every terrain, issue 12): ``y`` must be finite and in
:data:`Y_RANGE` (far beyond any reachable apex, ``APEX_Y_RANGE`` = +-1e6); then the
height is finite.  Anything else (NaN, +-inf, |y| > 1e9) raises ValueError naming ``y``
and the range.
"""
from __future__ import annotations

import numpy as np

from mdslip_core.limits import HEIGHT_RANGE, Y_RANGE  # positions, heights [r0]
from mdslip_core.validate import check_array, check_finite


def positions(y) -> np.ndarray:
    """``y`` as a float array, ValueError naming ``y`` unless finite and in :data:`Y_RANGE`."""
    return check_array("y", y, *Y_RANGE)


class Terrain:
    """Ground height profile.  Default bounds are unknown (infinite)."""

    zmin: float = -np.inf
    zmax: float = np.inf
    resolution: float = 0.02

    def height(self, y):
        """Ground height at horizontal position(s) ``y`` (same shape as ``y``); ``y``
        finite in :data:`Y_RANGE`, else ValueError naming ``y``."""
        raise NotImplementedError

    def __call__(self, y):
        return self.height(y)

    def engine_code(self):
        """This terrain as the compiled engine's ``(kind, params)`` pair (cached on the
        object; ValueError for classes the engine cannot run): :mod:`.encode`."""
        from mdslip_core.terrain.encode import encode

        return encode(self)


class Flat(Terrain):
    """Level ground at constant height ``h`` (default 0, the paper's terrain 1).

    Valid: ``h`` in :data:`HEIGHT_RANGE` = [-1e3, 1e3] r0 (ValueError naming ``h``).
    """
    _engine_kind = "flat"  #: :mod:`mdslip_core.terrain.encode` layout (this class only)

    resolution = np.inf

    def __init__(self, h: float = 0.0):
        self.h = check_finite("flat terrain height h", h, *HEIGHT_RANGE)
        self.zmin = self.zmax = self.h

    def height(self, y):
        return np.full_like(positions(y), self.h)

    def __repr__(self):
        return f"Flat(h={self.h})"


FLAT = Flat()
