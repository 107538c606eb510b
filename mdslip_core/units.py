"""SI <-> dimensionless conversion (paper Table 1), the only place units change.

Scales: length r0 [m], time sqrt(r0/g) [s], velocity sqrt(g r0) [m/s],
force m g [N], energy and torque m g r0 [J, N m], angular rate sqrt(g/r0) [rad/s].
Derived parameters: k = k_bar r0/(m g), c = c_bar sqrt(r0/g)/m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mdslip_core.limits import SI_RANGES  # valid SI ranges (issue 12)
from mdslip_core.validate import check_finite


def _positive(name: str, value: float, allow_zero: bool = False) -> float:
    lo, hi = SI_RANGES.get(name, (0.0, 1e300))
    return check_finite(name, value, lo, hi, lo_open=not allow_zero and lo == 0.0)


def _finite_values(name: str, value):
    """``value`` (float or array) finite with |value| <= 1e300, else ValueError."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real numbers in [-1e300, 1e300], got {value!r}") \
            from None
    if not np.all(np.isfinite(a)) or np.any(np.abs(a) > 1e300):
        raise ValueError(f"{name} must be finite and in [-1e300, 1e300], got {value!r}")


def _convert(value, quantity, scale, invert):
    _finite_values("value", value)
    with np.errstate(all="ignore"):
        out = value / scale if invert else value * scale
    if not np.all(np.isfinite(np.asarray(out, dtype=float))):
        raise ValueError(f"value {value!r} overflows when converting {quantity}: "
                         "the result must be finite")
    return out


@dataclass(frozen=True)
class RobotParams:
    """Physical hopper parameters in SI.

    mass [kg], rest_length r0 [m], stiffness k_bar [N/m], damping c_bar [N s/m],
    gravity g [m/s^2].  Valid ranges (ValueError naming the field outside):
    mass [1e-3, 1e4], rest_length [1e-3, 1e2], stiffness [1e-3, 1e9], damping
    [0, 1e7], gravity [1e-2, 1e3] (:data:`SI_RANGES`).
    """

    mass: float = 10.0
    rest_length: float = 1.0
    stiffness: float = 36.0 * 10.0 * 9.81
    damping: float = 0.96 * 10.0 * math.sqrt(9.81)
    gravity: float = 9.81

    def __post_init__(self):
        for name in ("mass", "rest_length", "stiffness", "gravity"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        object.__setattr__(self, "damping", _positive("damping", self.damping, True))

    @classmethod
    def from_dimensionless(cls, k: float, c: float, mass: float = 10.0,
                           rest_length: float = 1.0, gravity: float = 9.81) -> "RobotParams":
        """SI parameters that realise dimensionless stiffness ``k`` and damping ``c``
        (k in [1e-3, 1e5], c in [0, 1e3], the model ranges; the SI values must then lie
        in :data:`SI_RANGES`)."""
        check_finite("k", k, 1e-3, 1e5)
        check_finite("c", c, 0.0, 1e3)
        p = cls(mass, rest_length, 1.0, 0.0, gravity)
        return cls(mass, rest_length, k * p.force / rest_length, c * mass / p.time, gravity)

    # scales ------------------------------------------------------------
    @property
    def time(self) -> float:
        """Time scale sqrt(r0/g) [s]."""
        return math.sqrt(self.rest_length / self.gravity)

    @property
    def length(self) -> float:
        return self.rest_length

    @property
    def velocity(self) -> float:
        """Velocity scale sqrt(g r0) [m/s]."""
        return math.sqrt(self.gravity * self.rest_length)

    @property
    def force(self) -> float:
        """Force scale m g [N]."""
        return self.mass * self.gravity

    @property
    def energy(self) -> float:
        """Energy and torque scale m g r0 [J] = [N m]."""
        return self.mass * self.gravity * self.rest_length

    @cached_property
    def scales(self) -> dict:
        """SI value of one dimensionless unit of every quantity in :data:`QUANTITIES`."""
        return {q: _scale(self, q) for q in QUANTITIES}

    # dimensionless model parameters ------------------------------------
    @property
    def k(self) -> float:
        """Dimensionless stiffness k = k_bar r0/(m g)."""
        return self.stiffness * self.rest_length / self.force

    @property
    def c(self) -> float:
        """Dimensionless damping c = c_bar sqrt(r0/g)/m."""
        return self.damping * self.time / self.mass


QUANTITIES = ("time", "length", "velocity", "force", "energy", "torque", "power", "angle",
              "angular_velocity", "acceleration")


def _scale(params: RobotParams, quantity: str) -> float:
    """SI value of one dimensionless unit of ``quantity`` (power = torque x angular rate,
    the unit of the TD-SLIP alpha)."""
    return {"time": params.time, "length": params.length, "velocity": params.velocity,
            "force": params.force, "energy": params.energy, "torque": params.energy,
            "power": params.energy * (1.0 / params.time), "angle": 1.0,
            "angular_velocity": 1.0 / params.time, "acceleration": params.gravity}[quantity]


def to_si(value, quantity: str, params: RobotParams):
    """Dimensionless -> SI for ``quantity`` (works on floats and numpy arrays).

    ``value`` finite, |value| <= 1e300, and the result finite (ValueError otherwise)."""
    try:
        return _convert(value, quantity, params.scales[quantity], False)
    except KeyError:
        raise ValueError(f"quantity must be one of {sorted(QUANTITIES)}, got {quantity!r}") \
            from None


def to_dimensionless(value, quantity: str, params: RobotParams):
    """SI -> dimensionless for ``quantity`` (inverse of :func:`to_si`; same ranges)."""
    try:
        return _convert(value, quantity, params.scales[quantity], True)
    except KeyError:
        raise ValueError(f"quantity must be one of {sorted(QUANTITIES)}, got {quantity!r}") \
            from None
