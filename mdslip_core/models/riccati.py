"""Closed-form flow of the enforced angular law  phi' = B0 cos(phi) + B1  (eq 20).

With ``phi = theta + C1`` and ``u = tan(phi/2)`` eq 20 becomes the constant-
coefficient Riccati equation ``u' = (a + b u^2)/2``, ``a = B1 + B0``, ``b = B1 - B0``.
Its flow is the Moebius map

    u(t) = (u0 C + (a/2) S) / (C - (b/2) u0 S),
    C = cos(s t), S = sin(s t)/s,  s^2 = a b / 4 = (B1^2 - B0^2)/4,

entire in ``s^2``: it covers real ``B2 = sqrt(B0^2 - B1^2)`` (s = i B2/2, the
paper's tanh form, eq 24), imaginary B2 (tan form) and B2 = 0 with one formula.
Writing ``phi = 2 atan2(num, den)`` keeps phi continuous (den(0) = 1 and
num, den never vanish together since C^2 + s^2 S^2 = 1).  Works on numpy arrays.
"""
from __future__ import annotations

import numpy as np


def _cs(q, t):
    """C(t) and S(t) for s^2 = q, both divided by cosh when q < 0 (no overflow;
    the common positive factor leaves atan2 unchanged)."""
    sq = np.sqrt(np.abs(q))
    x = sq * t
    pos = q > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(pos, np.sin(x), np.tanh(x)) / x
    ratio = np.where(x == 0.0, 1.0, ratio)
    return np.where(pos, np.cos(x), 1.0), t * ratio


def phi_of_t(t, phi0, b0, b1):
    """phi(t) solving phi' = b0 cos(phi) + b1, phi(0) = phi0 (arrays broadcast)."""
    a, b = b1 + b0, b1 - b0
    u0 = np.tan(0.5 * phi0)
    c, s = _cs(0.25 * a * b, t)
    return 2.0 * np.arctan2(u0 * c + 0.5 * a * s, c - 0.5 * b * u0 * s)
