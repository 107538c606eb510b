"""mdslip_core: SLIP-family hopper models, exact MD-SLIP stance, apex return maps.

Pure numpy/scipy; never imports rclpy. Everything here is dimensionless
(paper Table 1): lengths in leg rest lengths r0, time in sqrt(r0/g), mass in m.
Conversions to SI live in :mod:`mdslip_core.units` only.

Conventions (stated once, pinned by ``test/core/test_conventions.py``)
-----------------------------------------------------------------
* World frame: ``y`` horizontal, positive in the direction of travel; ``z`` up.
  Gravity is ``(0, -1)``.
* Leg angle ``theta`` is measured from the vertical, positive when the toe is
  *ahead* of the body (in +y).  With the toe at ``(y_toe, z_toe)`` the body sits at

      y = y_toe - r sin(theta),   z = z_toe + r cos(theta).

  A forward hop therefore touches down with ``theta > 0`` and sweeps through
  zero to ``theta < 0`` at liftoff, so ``theta_dot < 0`` in stance.
* Hip torque ``tau`` is the generalised force on ``theta`` (eq 12): positive
  ``tau`` accelerates ``theta`` positively.  Actuator power is ``tau * theta_dot``.
* ``dr_act`` (eq 13) lengthens the leg actuator; the spring/damper force along
  the leg is ``F = k (1 + dr_act - r) - c r_dot`` (positive = pushing the body
  away from the toe).  The toe leaves the ground when ``F`` reaches zero (eq 33).
"""
from mdslip_core.models.active_slip import ActiveSLIP  # noqa: F401
from mdslip_core.models.mdslip import MDSLIP, StanceLaw  # noqa: F401
from mdslip_core.models.slip import SLIP, TDSLIP  # noqa: F401
from mdslip_core.state import Apex, Failure, PolarState, StrideResult  # noqa: F401
from mdslip_core.terrain import CsvTerrain, Flat, RandomTerrain, Terrain, paper_terrain  # noqa: F401  # noqa: F401

__all__ = ["Apex", "Failure", "PolarState", "StrideResult", "Flat", "Terrain",
           "SLIP", "TDSLIP", "MDSLIP", "StanceLaw", "ActiveSLIP",
           "paper_terrain", "CsvTerrain", "RandomTerrain"]
