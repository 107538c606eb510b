"""Compiled apex -> apex strides of every paper model, one set of kernels for all.

A model is a small integer (:data:`MDSLIP`, :data:`ODE`) plus two controls ``u0, u1``:

* ``MDSLIP``: ``u0, u1 = C0, C1``; the closed-form stride of :mod:`.mdslip` (eqs 13-27);
* ``ODE``: SLIP and TD-SLIP, ``u0 = alpha`` (0: passive SLIP, any ``c``), ``u1`` unused:
  the shared descent of :mod:`.flight`, the compiled DOP853 stance of :mod:`.ode_stance`
  (eqs 5-6, 10; the t_f of ``TDSLIP._consistent_tf`` by Newton), the body-clearance
  check of ``hopper._body_clearance`` on rough ground (the converged stance's dense
  output, rebuilt from its recorded steps, at the scalar map's 129 times), the ascent.

The stance always integrates the three work integrals with the state, as the scalar
model does (they enter its error norm), so the steps, hence the results, are the scalar
map's to ~1e-14 whether or not the work terms are asked for.

Kernels (all ``@kernel``, :mod:`.jit`):

* :func:`stride_into` one stride into a full record (fields :data:`FIELDS`);
* :func:`stride_batch` the same for every hopper (``prange``), :func:`stride_serial` its
  single-threaded twin;
* :func:`run_batch` up to ``n`` strides per hopper with fixed controls, stopping at the
  first failure (``prange`` over hoppers, no Python per stride), with the exact
  flat-ground shortcut (below); :func:`run_serial` its single-threaded twin.

Which of a pair runs is decided in one place, :func:`.api.launch` (numba's workqueue
layer aborts on a ``prange`` launch from a second Python thread or a forked child).

Units: dimensionless (paper Table 1).  Bit-identity contract: every batch and run calls
the per-hopper :func:`stride_into`, so a hopper gets the same bits from one stride, a
parallel or serial batch, or a run; terrain heights and touchdown times are the Python
maps' bits, stance values agree with the scalar maps to rounding.

**Exact shortcut.**  On flat ground the stride does not depend on ``y`` (the heights
are one constant), so the map acts on ``(z, ydot)`` alone.  If an apex ``(z, ydot)``
equals, bit for bit, one of the last :data:`CYCLE_MAX` apexes, the hopper is on a
cycle of the map (a fixed point is a cycle of length 1) and every later apex is known:
the remaining strides are skipped and the final ``(z, ydot)`` and failure code are those
of the full run, bit for bit.  ``y`` and the elapsed time are continued along the cycle
(``y_n = y_m + q (y_m - y_{m-p}) + ...``), i.e. to rounding, not bit for bit.
"""
from __future__ import annotations

import math

import numpy as np
from numba import prange

from . import ode_stance as _ode
from . import slip_stance as _slip
from .contact import TOE_SLIP, ode_samples, ode_slips, slope_at
from .flight import (
    BODY_HIT_GROUND,
    CLEARANCE_SAMPLES,
    F_DAMP,
    F_HIP,
    F_LEG,
    F_POS,
    F_R,
    F_RD,
    F_RD_TD,
    F_TD,
    F_TH,
    F_THD,
    F_THD_TD,
    F_TST,
    F_TUP,
    F_UNLOAD,
    F_Y,
    F_YD,
    F_YTOE,
    F_Z,
    F_ZTOE,
    FIELDS,
    NFIELD,
    NONE,
    SKIP_MARGIN,
    ascend,
    linspace_at,
    touchdown_into,
)
from .jit import kernel
from .mdslip import mdslip_into
from .terrain import FLAT, height

MDSLIP, ODE = 0, 1  #: model codes
CYCLE_MAX = 16  #: longest cycle the flat-ground shortcut looks for

__all__ = ["MDSLIP", "ODE", "CYCLE_MAX", "FIELDS", "NFIELD", "stride_into", "stride_batch",
           "stride_serial", "run_batch", "run_serial", "F_Z", "F_YD", "F_Y", "F_TST", "F_TD",
           "F_TUP"]


@kernel
def _body_hits_ode(k, c, rd_td, theta_td, thd_td, tau0, t_f, t_lo, horizon, y_toe, z_toe,
                   kind, tp, tape):
    """``hopper._body_clearance`` for the integrated stance: the body at ``linspace(0,
    t_lo, 129)`` on the converged stance's dense output (``contact.ode_samples``)."""
    n = CLEARANCE_SAMPLES - 1
    ts = np.empty(CLEARANCE_SAMPLES)
    for j in range(CLEARANCE_SAMPLES):
        ts[j] = linspace_at(j, t_lo, n)
    xs = ode_samples(k, c, rd_td, theta_td, thd_td, tau0, t_f, horizon, tape, ts)
    zmax = tp[1]
    for j in range(CLEARANCE_SAMPLES):
        r = xs[j, 0]
        th = xs[j, 1]
        zb = z_toe + r * math.cos(th)
        if zb > zmax + SKIP_MARGIN:
            continue
        if zb <= height(kind, tp, y_toe - r * math.sin(th)):
            return True
    return False


@kernel
def _ode_into(z, ydot, y, theta_td, alpha, k, c, kind, tp, horizon, mu, row):
    """One SLIP / TD-SLIP stride into ``row``: ``TDSLIP(k, c).apex_map`` (alpha = 0:
    ``SLIP(k, c).apex_map``; ``|alpha / thetadot_td| > TAU0_MAX``: INVALID_CONTROL;
    ``mu >= 0``: the contact check of :mod:`.contact`); returns the failure code."""
    fail, rd_td, thd_td, y_toe, z_toe = touchdown_into(z, ydot, y, theta_td, kind, tp, row)
    if fail != NONE:
        return fail
    out = np.empty(_ode.NOUT)
    codes = np.empty(_ode.NCODE, np.int64)
    rough = not (kind == FLAT and tp[3] == 0.0)
    taped = rough or mu >= 0.0
    tape = np.empty((_ode.TAPE_STEPS if taped else 0, _ode.TAPE_ROWS, _ode.NSTATE))
    _slip.stance_into(k, c, 1.0, theta_td, rd_td, thd_td, alpha, horizon, _ode.RTOL,
                      _ode.ATOL, _ode.NWORK, _slip.TF_TOL, _slip.MAX_ITER, out, codes, tape)
    if codes[0] != NONE:
        return codes[0]
    t_lo = out[_ode.O_T]
    r, th, rd, thd = out[_ode.O_R], out[_ode.O_TH], out[_ode.O_RD], out[_ode.O_THD]
    row[F_TST] = t_lo
    row[F_R] = r
    row[F_TH] = th
    row[F_RD] = rd
    row[F_THD] = thd
    row[F_LEG] = 0.0
    row[F_HIP] = out[_ode.O_HIP]
    row[F_DAMP] = out[_ode.O_DAMP]
    row[F_UNLOAD] = out[_ode.O_UNLOAD]
    row[F_POS] = out[_ode.O_POS]
    tau0 = out[_ode.O_TAU0]
    t_f = out[_ode.O_TF] if tau0 != 0.0 else math.inf
    if mu >= 0.0 and ode_slips(k, c, rd_td, theta_td, thd_td, tau0, t_f, t_lo, horizon,
                               tape, mu, slope_at(kind, tp, y_toe)):
        return TOE_SLIP
    if rough:
        if _body_hits_ode(k, c, rd_td, theta_td, thd_td, tau0, t_f, t_lo, horizon, y_toe,
                          z_toe, kind, tp, tape):
            return BODY_HIT_GROUND
    return ascend(r, th, rd, thd, y_toe, z_toe, row)


@kernel
def stride_into(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, work,
                row):
    """One stride of ``model`` (:data:`MDSLIP`: u0, u1 = C0, C1; :data:`ODE`: u0 = alpha)
    from apex (z, ydot, y) into the record ``row`` (:data:`FIELDS`); the failure code.

    ``mu``: friction coefficient of the unilateral contact check (:mod:`.contact`);
    ``mu < 0`` (:data:`.contact.MU_OFF`) the paper's bilateral contact (no check).

    ``work``: fill the work terms (MD-SLIP computes them only when asked; the
    integrated models always integrate them)."""
    if model == MDSLIP:
        return mdslip_into(z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, work,
                           row)
    return _ode_into(z, ydot, y, theta_td, u0, k, c, kind, tp, horizon, mu, row)


@kernel(parallel=True)
def stride_batch(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, work,
                 out, fail):
    """:func:`stride_into` for every hopper i (prange): ``out[i]`` its record (n, NFIELD),
    ``fail[i]`` its failure code."""
    for i in prange(z.size):
        fail[i] = stride_into(model, z[i], ydot[i], y[i], theta_td[i], u0[i], u1[i], k[i],
                              c[i], kind, tp, horizon, mu, work, out[i])


@kernel
def stride_serial(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, work,
                  out, fail):
    """:func:`stride_batch` on the calling thread (threads, forked workers)."""
    for i in range(z.size):
        fail[i] = stride_into(model, z[i], ydot[i], y[i], theta_td[i], u0[i], u1[i], k[i],
                              c[i], kind, tp, horizon, mu, work, out[i])


@kernel
def _run_one(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, n_strides,
             shortcut, rec, i, row, hist):
    """Up to n_strides strides with fixed controls; stops at the first failure.

    Returns (z, ydot, y, failure, failed_stride, time, computed): the last apex reached,
    the failure code (0 if all strides succeeded), the index of the failing stride (-1 if
    none), the total time of the completed strides and the number of strides computed
    (less than n_strides when the flat-ground shortcut found a cycle).  If ``rec`` has
    rows, row i gets every apex reached (nan after a failure; no shortcut then).
    ``hist`` (CYCLE_MAX, 4) is scratch for the shortcut: the last apexes (z, ydot, y, time).
    """
    time = 0.0
    record = rec.shape[0] > 0
    cut = shortcut and kind == FLAT and not record
    if record:
        rec[i, 0, 0] = z
        rec[i, 0, 1] = ydot
        rec[i, 0, 2] = y
    if cut:
        hist[0, 0] = z
        hist[0, 1] = ydot
        hist[0, 2] = y
        hist[0, 3] = 0.0
    for j in range(n_strides):
        f = stride_into(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu,
                        False, row)
        if f != NONE:
            return z, ydot, y, f, j, time, j + 1
        z, ydot, y = row[F_Z], row[F_YD], row[F_Y]
        time += row[F_TD] + row[F_TST] + row[F_TUP]
        if record:
            rec[i, j + 1, 0] = z
            rec[i, j + 1, 1] = ydot
            rec[i, j + 1, 2] = y
        if cut:
            m = j + 1  # index of the apex just reached
            for p in range(1, min(m, CYCLE_MAX) + 1):
                q = (m - p) % CYCLE_MAX
                if hist[q, 0] == z and hist[q, 1] == ydot:
                    # apexes m - p .. m - 1 repeat forever: apex n is apex
                    # m - p + (n - m + p) mod p; y and time advance by a cycle each p
                    left = n_strides - m
                    cycles = left // p
                    rest = left % p
                    a = (m - p + rest) % CYCLE_MAX
                    dy = y - hist[q, 2]
                    dt = time - hist[q, 3]
                    return (hist[a, 0], hist[a, 1], hist[a, 2] + (cycles + 1) * dy, NONE,
                            -1, hist[a, 3] + (cycles + 1) * dt, m)
            q = m % CYCLE_MAX
            hist[q, 0] = z
            hist[q, 1] = ydot
            hist[q, 2] = y
            hist[q, 3] = time
    return z, ydot, y, NONE, -1, time, n_strides


@kernel
def _run_into(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, n_strides,
              shortcut, out, fail, rec, i, row, hist):
    """:func:`_run_one` of hopper i into column i of ``out`` and ``fail``."""
    r = _run_one(model, z[i], ydot[i], y[i], theta_td[i], u0[i], u1[i], k[i], c[i], kind, tp,
                 horizon, mu, n_strides, shortcut, rec, i, row, hist)
    out[0, i] = r[0]
    out[1, i] = r[1]
    out[2, i] = r[2]
    out[3, i] = r[5]
    fail[0, i] = r[3]
    fail[1, i] = r[4]
    fail[2, i] = r[6]


@kernel(parallel=True)
def run_batch(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, n_strides,
              shortcut, out, fail, rec):
    """:func:`_run_one` for every hopper (prange); ``out`` (4, n): z, ydot, y, time of the
    last apex reached; ``fail`` (3, n): failure code, failing stride index (-1: none),
    strides computed."""
    for i in prange(z.size):
        _run_into(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, n_strides,
                  shortcut, out, fail, rec, i, np.empty(NFIELD), np.empty((CYCLE_MAX, 4)))


@kernel
def run_serial(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, n_strides,
               shortcut, out, fail, rec):
    """:func:`run_batch` on the calling thread (threads, forked workers)."""
    row = np.empty(NFIELD)
    hist = np.empty((CYCLE_MAX, 4))
    for i in range(z.size):
        _run_into(model, z, ydot, y, theta_td, u0, u1, k, c, kind, tp, horizon, mu, n_strides,
                  shortcut, out, fail, rec, i, row, hist)


# the field indices are importable from here
_ = (F_HIP, F_LEG, F_DAMP, F_POS, F_UNLOAD, F_R, F_TH, F_RD, F_THD, F_RD_TD, F_THD_TD,
     F_YTOE, F_ZTOE, FIELDS)
