"""The compiled SLIP / TD-SLIP stance ODE: right-hand side and state layout.

Stance ODE (eqs 5-6 with the hip torque of eq 10, conventions in :mod:`mdslip_core`)::

    r''  = r th'^2 + k (1 - r) - cos th - c r'
    th'' = (sin th - 2 r' th') / r + tau / r^2
    tau(t) = tau0 (1 - t / t_f) for t <= t_f, else 0,   tau0 = alpha / th'_td

``alpha = 0`` is the passive dissipative SLIP, ``c = 0`` the conservative one.  With the
work terms the state has three more components: ``hip = int tau th'``, ``damping =
int c r'^2``, ``positive = int max(tau th', 0)`` (as the scalar model's ``res.work``).

Variational equation (TD-SLIP's Newton on t_f, :mod:`.ode_stance`): the sensitivity
``s = dx/dt_f`` of x = (r, th, r', th') to the ramp end obeys ``s' = J s + df/dt_f``,
``s(0) = 0``, with J = df/dx::

    s_r'   = s_r'                    s_th' = s_th'            (rows of the kinematics)
    s_r''  = (th'^2 - k) s_r + sin th s_th - c s_r' + 2 r th' s_th'
    s_th'' = (-(sin th - 2 r' th') / r^2 - 2 tau / r^3) s_r + cos th / r s_th
             - 2 th' / r s_r' - 2 r' / r s_th' + (dtau/dt_f) / r^2
    dtau/dt_f = tau0 t / t_f^2 for t <= t_f, else 0

Units: dimensionless (paper Table 1; gravity 1, leg rest length 1).

Bit-identity contract: :func:`rhs` is ``slip.integrate_stance.rhs`` operation by
operation (same libm ``sin``/``cos`` as ``math``), so a step of :mod:`.dop853` takes the
scalar model's values up to the stage sums' summation order (see :mod:`.ode_stance`).
"""
from __future__ import annotations

import math

from .jit import kernel

NSTATE, NWORK = 4, 7  #: components without / with the work integrals
NMAX = NWORK + NSTATE  #: most components integrated (work integrals and sensitivity)


@kernel(inline="always")
def rhs(t, W, src, dst, k, c, tau0, t_f, n, m):
    """``slip.integrate_stance.rhs`` (gravity 1) of state row ``src`` into row ``dst``.

    ``n``: the ODE's components (NSTATE, or NWORK with the work integrals); ``m``: the
    components integrated: ``m < n`` skips the work integrals (identically zero when
    passive and c = 0), ``m = n + NSTATE`` adds the sensitivity ``s = dx/dt_f`` at
    columns n..n+3 (module doc).  Workspace rows, not array views, are passed around: a
    view costs a reference-count round trip per call, which was half the time of a step.
    Inlined by numba (``inline="always"``): left to LLVM, the larger function was called
    per stage, 1.6x the time per step.
    """
    r = W[src, 0]
    th = W[src, 1]
    rd = W[src, 2]
    thd = W[src, 3]
    ramp = tau0 != 0.0 and t <= t_f
    if ramp:  # slip._ramp
        tau = tau0 * (1.0 - t / t_f)
    else:
        tau = 0.0
    sn = math.sin(th)
    cs = math.cos(th)
    W[dst, 0] = rd
    W[dst, 1] = thd
    W[dst, 2] = r * thd * thd + k * (1.0 - r) - cs - c * rd
    W[dst, 3] = (sn - 2.0 * rd * thd) / r + tau / (r * r)
    if n > NSTATE and m > NSTATE:
        p = tau * thd
        W[dst, 4] = p
        W[dst, 5] = c * rd * rd
        W[dst, 6] = 0.0 if 0.0 > p else p  # Python max(p, 0.0)
    if m > n:
        _variational(t, W, src, dst, k, c, tau0, t_f, n, tau, sn, cs)


@kernel(inline="never")
def _variational(t, W, src, dst, k, c, tau0, t_f, n, tau, sn, cs):
    """ds/dt = J s + df/dt_f (module doc) of the sensitivity at columns n..n+3; ``tau``,
    ``sn``, ``cs``: the torque, sin th and cos th of the state.  Not inlined (only the
    cheap Newton rounds take it): :func:`rhs` stays small."""
    r = W[src, 0]
    rd = W[src, 2]
    thd = W[src, 3]
    sr = W[src, n]
    sth = W[src, n + 1]
    srd = W[src, n + 2]
    sthd = W[src, n + 3]
    dtau = tau0 * t / (t_f * t_f) if tau0 != 0.0 and t <= t_f else 0.0
    W[dst, n] = srd
    W[dst, n + 1] = sthd
    W[dst, n + 2] = (thd * thd - k) * sr + sn * sth - c * srd + 2.0 * r * thd * sthd
    W[dst, n + 3] = ((-(sn - 2.0 * rd * thd) / (r * r) - 2.0 * tau / (r * r * r)) * sr
                     + cs / r * sth - 2.0 * thd / r * srd - 2.0 * rd / r * sthd
                     + dtau / (r * r))
