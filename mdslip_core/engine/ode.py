"""Python entry points of the compiled SLIP / TD-SLIP stance: :func:`stance`, :func:`batch_stance`.

The stance (eqs 5-6 with the hip torque of eq 10; leg force ``F = k (1 - r) - c r'``,
eq 33) runs in :mod:`.ode_stance` (events, integration, the TD-SLIP Newton for ``t_f``)
on the DOP853 of :mod:`.dop853` and the right-hand side of :mod:`.stance_rhs`; this
module validates and broadcasts the inputs and packs the results.

Units: dimensionless (paper Table 1).

Bit-identity contract: both entry points run the per-hopper kernel
:func:`.ode_stance.stance_into`, so hopper ``i`` of a batch (parallel, serial, any thread
count) gets exactly the bits :func:`stance` gives; against the scalar model
``TDSLIP(k, c).stance`` (``SLIP`` for ``alpha = 0``) passive stances agree to ~1e-14,
TD-SLIP to its t_f tolerance plus the scalar model's kink error (Newton, not the scalar
secant: see :mod:`.ode_stance`); a torque ``|alpha / thetadot| > TAU0_MAX`` is
INVALID_CONTROL in both.

Usage::

    from mdslip_core.engine.ode import stance, batch_stance
    s = stance(theta=0.3, rdot=-1.2, thetadot=-2.0, k=36.0, c=0.5, alpha=0.4)
    b = batch_stance(theta_array, rdot_array, thetadot_array, k=36.0, c=0.5, alpha=a)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import numpy as np

from .api import launch
from .inputs import (
    ALPHA,
    ANGLE,
    DAMPING,
    LEG_R,
    OK,
    RATE,
    STIFFNESS,
    broadcast,
    check_horizon,
    check_option,
    check_real,
)
from .ode_stance import (
    ATOL,
    EPS,
    NCODE,
    NOUT,
    NSTATE,
    NWORK,
    O_DAMP,
    O_HIP,
    O_POS,
    O_R,
    O_RD,
    O_STEPS,
    O_T,
    O_TAU0,
    O_TF,
    O_TH,
    O_THD,
    O_UNLOAD,
    RTOL,
    STANCE_HORIZON,
)
from .slip_stance import MAX_ITER, TF_TOL, stance_batch, stance_serial

__all__ = ["stance", "batch_stance", "StanceResult", "StanceBatch", "STANCE_HORIZON",
           "RTOL", "ATOL", "TF_TOL", "MAX_ITER"]


class StanceResult(NamedTuple):
    """One stance: liftoff state and time (nan unless ``failure == 0``), failure codes.

    ``failure``: as ``model.stance(td).failure``; ``map_failure``: as
    ``model.apex_map`` on flat ground (adds FORWARD_REVERSAL / NO_FLIGHT at liftoff).
    ``work``: hip, damping, positive (nan with ``work=False``) and unload, as
    ``res.work``.  ``tau0``, ``t_f``: the TD-SLIP ramp (t_f nan when passive);
    ``iterations``: Newton rounds; ``steps``: accepted integrator steps in total.
    """

    r: float
    theta: float
    rdot: float
    thetadot: float
    t_lo: float
    failure: int
    map_failure: int
    hip: float
    damping: float
    positive: float
    unload: float
    tau0: float
    t_f: float
    iterations: int
    steps: int

    ok = OK


@dataclass
class StanceBatch:
    """:func:`batch_stance` output, every array of the broadcast input shape."""

    r: np.ndarray
    theta: np.ndarray
    rdot: np.ndarray
    thetadot: np.ndarray
    t_lo: np.ndarray
    failure: np.ndarray
    map_failure: np.ndarray
    hip: np.ndarray
    damping: np.ndarray
    positive: np.ndarray
    unload: np.ndarray
    tau0: np.ndarray
    t_f: np.ndarray
    iterations: np.ndarray
    steps: np.ndarray

    ok = OK

    @property
    def liftoff(self) -> np.ndarray:
        """(..., 4) liftoff states (r, theta, rdot, thetadot)."""
        return np.stack([self.r, self.theta, self.rdot, self.thetadot], axis=-1)


_RANGES = {"theta": ANGLE, "rdot": RATE, "thetadot": RATE, "r": LEG_R, "k": STIFFNESS,
           "c": DAMPING, "alpha": ALPHA}


def _options(horizon, rtol, atol, tf_tol, max_iter):
    positive = "finite and in (0, inf)"
    return (check_horizon(horizon),
            check_option("rtol", rtol, 100 * EPS, 1.0,
                         f"finite and in [{100 * EPS}, 1) (scipy's floor 100 eps)",
                         hi_open=True),
            check_option("atol", atol, 0.0, math.inf, positive, lo_open=True),
            check_option("tf_tol", tf_tol, 0.0, math.inf, positive, lo_open=True),
            check_option("max_iter", max_iter, 1, 100000, "an integer in [1, 100000]",
                         integer=True))


def _unpack(out, codes):
    return (out[:, O_R], out[:, O_TH], out[:, O_RD], out[:, O_THD], out[:, O_T],
            codes[:, 0], codes[:, 1], out[:, O_HIP], out[:, O_DAMP], out[:, O_POS],
            out[:, O_UNLOAD], out[:, O_TAU0], out[:, O_TF], codes[:, 2],
            out[:, O_STEPS].astype(np.int64))


def _run(kernel, a, opts, work):
    """Every hopper of the flat inputs ``a`` through ``kernel(*args)``: the fields."""
    m = a["theta"].size
    out = np.empty((m, NOUT))
    codes = np.empty((m, NCODE), np.int64)
    kernel(a["k"], a["c"], a["r"], a["theta"], a["rdot"], a["thetadot"],
           a["alpha"], opts[0], opts[1], opts[2], NWORK if work else NSTATE, opts[3],
           opts[4], out, codes)
    return _unpack(out, codes)


def stance(theta, rdot, thetadot, k=36.0, c=0.0, alpha=0.0, r=1.0, horizon=STANCE_HORIZON,
           rtol=RTOL, atol=ATOL, work=True, tf_tol=TF_TOL, max_iter=MAX_ITER) -> StanceResult:
    """One stance from touchdown ``(r, theta, rdot, thetadot)``: plain floats and ints.

    Same outcome as ``TDSLIP(k, c).stance(PolarState(r, theta, rdot, thetadot), alpha)``
    (``alpha = 0``: ``SLIP(k, c).stance``) to rounding.  ``work=False`` integrates the
    four states only (work terms nan; the error norm then differs from the scalar
    model's, so results agree to the tolerance, not to rounding).
    """
    values = {"theta": theta, "rdot": rdot, "thetadot": thetadot, "k": k, "c": c,
              "alpha": alpha, "r": r}
    a = {n: np.array([check_real(n, v, _RANGES[n], "stance", "batch_stance")])
         for n, v in values.items()}
    opts = _options(horizon, rtol, atol, tf_tol, max_iter)
    fields = _run(stance_serial, a, opts, work)
    return StanceResult(*(int(v[0]) if v.dtype.kind == "i" else float(v[0]) for v in fields))


def batch_stance(theta, rdot, thetadot, k=36.0, c=0.0, alpha=0.0, r=1.0,
                 horizon=STANCE_HORIZON, rtol=RTOL, atol=ATOL, work=True, tf_tol=TF_TOL,
                 max_iter=MAX_ITER, threads=None) -> StanceBatch:
    """Every hopper's stance (inputs broadcast; ``prange`` over hoppers where numba's
    threading layer allows it, see :func:`.api.parallel_ok`).

    Hopper ``i`` gets exactly the bits :func:`stance` gives for its inputs.
    ``threads``: numba threads for this call (default: numba's current setting).
    """
    a, shape = broadcast(_RANGES, {"theta": theta, "rdot": rdot, "thetadot": thetadot,
                                   "k": k, "c": c, "alpha": alpha, "r": r})
    opts = _options(horizon, rtol, atol, tf_tol, max_iter)
    fields = _run(partial(launch, stance_batch, stance_serial, threads), a, opts, work)
    return StanceBatch(*(v.reshape(shape) for v in fields))
