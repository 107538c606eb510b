"""Every valid range and horizon of the library, stated once (issue 12 ranges, issue 20).

Dimensionless unless marked SI (paper Table 1: lengths in r0, time in sqrt(r0/g),
speeds in sqrt(g r0)).  Ranges are closed ``(lo, hi)`` intervals unless a comment says
open.  Wide enough for every paper box and test, tight enough that no float overflows
and no compiled stride runs forever.  The models, the engine's validators, the terrain
constructors, :mod:`mdslip_core.units` and the ROS parameter declarations import them
from here.
"""
import math

# -- horizons [sqrt(r0/g)] ---------------------------------------------------------------
STANCE_HORIZON = 20.0  #: longest stance searched
FLIGHT_HORIZON = 50.0  #: longest descent searched on unbounded terrain

# -- the hopper model ----------------------------------------------------------------------
K_RANGE = (1e-3, 1e5)          #: stiffness k
C_RANGE = (0.0, 1e3)           #: damping c
APEX_Z_RANGE = (-1e3, 1e3)     #: apex height z (absolute, world frame) [r0]
APEX_YDOT_RANGE = (0.0, 100.0)  #: apex forward speed [sqrt(g r0)]
APEX_Y_RANGE = (-1e6, 1e6)     #: apex position y [r0]
THETA_RANGE = (-math.pi / 2, math.pi / 2)  #: touchdown / leg angle, open interval [rad]
TD_R_RANGE = (1e-6, 10.0)      #: measured leg length r [r0] (below: 1/r overflows)
TD_RATE_RANGE = (-1e3, 1e3)    #: measured rdot, thetadot [sqrt(g/r0)]
LAW_T_RANGE = (0.0, 1e6)       #: stance time t >= 0 of a law's call / predict
MU_RANGE = (0.0, 1e3)          #: friction coefficient mu (None: the paper's bilateral contact)

# -- controls ------------------------------------------------------------------------------
C0_RANGE = (-10.0, 10.0)   #: MD-SLIP radial control C0
C1_RANGE = (-1.5, 1.5)     #: MD-SLIP angular control C1 [rad]
ALPHA_RANGE = (-100.0, 100.0)  #: TD-SLIP hip torque ramp alpha
TAU0_MAX = 1e4  #: largest TD-SLIP torque |tau0| = |alpha / thetadot_td| (INVALID_CONTROL above)

# -- terrain [r0] --------------------------------------------------------------------------
Y_RANGE = (-1e9, 1e9)        #: positions y accepted by ``height`` (and CSV samples)
HEIGHT_RANGE = (-1e3, 1e3)   #: any terrain height, amplitude, offset or base
LENGTH_RANGE = (1e-6, 1e6)   #: periods, widths, wavelengths

# -- the physical robot (SI) -----------------------------------------------------------------
#: every derived scale stays a finite positive float: kg, m, N/m, N s/m, m/s^2
SI_RANGES = {"mass": (1e-3, 1e4), "rest_length": (1e-3, 1e2), "stiffness": (1e-3, 1e9),
             "damping": (0.0, 1e7), "gravity": (1e-2, 1e3)}
