"""The compiled SLIP / TD-SLIP stance ODE: right-hand side and state layout.

Stance ODE (eqs 5-6 with the hip torque of eq 10, conventions in :mod:`mdslip_core`)::

    r''  = r th'^2 + k (1 - r) - cos th - c r'
    th'' = (sin th - 2 r' th') / r + tau / r^2
    tau(t) = tau0 (1 - t / t_f) for t <= t_f, else 0,   tau0 = alpha / th'_td

``alpha = 0`` is the passive dissipative SLIP, ``c = 0`` the conservative one.  With the
work terms the state has three more components: ``hip = int tau th'``, ``damping =
int c r'^2``, ``positive = int max(tau th', 0)`` (as the scalar model's ``res.work``).

Units: dimensionless (paper Table 1; gravity 1, leg rest length 1).

Bit-identity contract: :func:`rhs` is ``slip.integrate_stance.rhs`` operation by
operation (same libm ``sin``/``cos`` as ``math``), so a step of :mod:`.dop853` takes the
scalar model's values up to the stage sums' summation order (see :mod:`.ode_stance`).
"""
from __future__ import annotations

import math

from numba import njit

NSTATE, NWORK = 4, 7  #: components without / with the work integrals


@njit(cache=True, error_model="numpy")
def rhs(t, W, src, dst, k, c, tau0, t_f, n):
    """``slip.integrate_stance.rhs`` (gravity 1) of state row ``src`` into row ``dst``.

    Workspace rows, not array views, are passed around: a view costs a reference-count
    round trip per call, which was half the time of a step.
    """
    r = W[src, 0]
    th = W[src, 1]
    rd = W[src, 2]
    thd = W[src, 3]
    if tau0 != 0.0 and t <= t_f:  # slip._ramp
        tau = tau0 * (1.0 - t / t_f)
    else:
        tau = 0.0
    W[dst, 0] = rd
    W[dst, 1] = thd
    W[dst, 2] = r * thd * thd + k * (1.0 - r) - math.cos(th) - c * rd
    W[dst, 3] = (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)
    if n > NSTATE:
        p = tau * thd
        W[dst, 4] = p
        W[dst, 5] = c * rd * rd
        W[dst, 6] = 0.0 if 0.0 > p else p  # Python max(p, 0.0)
