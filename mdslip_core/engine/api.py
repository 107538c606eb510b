"""Python wrappers of the compiled stride kernels: validation, broadcasting, results.

Holds the MD-SLIP entry points (:func:`mdslip_stride`, :func:`batch_mdslip`,
:func:`run_strides`, validated), their result records, and :func:`launch`, the one place
that decides between a ``prange`` kernel and its serial twin (:func:`parallel_ok`).  The
every-model entry points (model objects in, kernel calls out) live one floor up, in
:mod:`mdslip_core.models.bridge`.

Units: dimensionless (paper Table 1).  Bit-identity contract: every entry point runs
the per-hopper kernel :func:`.hopper.stride_into`, so a hopper gets the same bits from
a single stride, a batch (parallel or serial, any thread count) or a run; terrain heights
and touchdown times are the scalar map's bits, stance values agree with the Python
reference ``model.apex_map_reference`` to rounding (MD-SLIP ~1e-14, SLIP ~1e-12,
TD-SLIP ~1e-8).  ``model.apex_map`` itself runs ``models.bridge.stride_result`` (this
engine) wherever the engine can run the stride, so it gives a batch's bits.
"""
from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from . import hopper as _h
from .contact import MU_OFF
from .flight import STANCE_HORIZON
from .inputs import (
    ANGLE,
    APEX_Y,
    APEX_YDOT,
    APEX_Z,
    C0_RANGE,
    C1_RANGE,
    DAMPING,
    OK,
    STIFFNESS,
    broadcast,
    check_count,
    check_horizon,
    check_option,
    check_real,
)
from .mdslip import stride as _mdslip_stride
from .terrain import as_encoded
from .terrain import flat_code as _flat

__all__ = ["EngineStride", "EngineBatch", "EngineRun", "mdslip_stride", "batch_mdslip",
           "run_strides", "as_encoded", "launch", "parallel_ok"]


class EngineStride(NamedTuple):
    """One stride: next apex (nan on failure), failure code (``Failure`` int), durations."""

    z: float
    ydot: float
    y: float
    failure: int
    t_stance: float
    t_flight_down: float
    t_flight_up: float

    ok = OK


@dataclass
class EngineBatch:
    """:func:`batch_mdslip` output, every array of the broadcast input shape."""

    z: np.ndarray
    ydot: np.ndarray
    y: np.ndarray
    failure: np.ndarray
    t_stance: np.ndarray
    t_flight_down: np.ndarray
    t_flight_up: np.ndarray

    ok = OK


@dataclass
class EngineRun:
    """:func:`run_strides` output: the last apex each hopper reached, its failure code
    (0 = all strides done), the failing stride index (-1 = none), the elapsed time of
    the completed strides and, with ``record=True``, every apex ``(..., S + 1, 3)``
    as ``(z, ydot, y)`` (nan after a failure)."""

    z: np.ndarray
    ydot: np.ndarray
    y: np.ndarray
    failure: np.ndarray
    failed_stride: np.ndarray
    time: np.ndarray
    n_strides: int = 0
    apexes: np.ndarray | None = None

    @property
    def strides_done(self) -> np.ndarray:
        """Strides completed per hopper."""
        return np.where(self.failed_stride < 0, self.n_strides, self.failed_stride)


# --------------------------------------------------------------------------- validation
_RANGES = {"z": APEX_Z, "ydot": APEX_YDOT, "y": APEX_Y, "theta_td": ANGLE, "k": STIFFNESS,
           "c": DAMPING, "C0": C0_RANGE, "C1": C1_RANGE}


def _scalar(name, value):
    return check_real(name, value, _RANGES[name], "mdslip_stride", "batch_mdslip")


def _inputs(z, ydot, theta_td, k, c, C0, C1, y):
    return broadcast(_RANGES, {"z": z, "ydot": ydot, "theta_td": theta_td, "k": k, "c": c,
                               "C0": C0, "C1": C1, "y": y})


# --------------------------------------------------------------------------- threads
SERIAL = False  #: set in campaign pool workers: one engine thread per process
_PARALLEL_PID = None


def parallel_ok() -> bool:
    """Whether this call may use the ``prange`` kernels.

    numba's default (workqueue) threading layer is neither thread-safe nor fork-safe: a
    second Python thread launching a parallel kernel, or a child forked after the parent
    launched one, aborts the process.  So parallel kernels run only from the main thread
    of the process that first used them; elsewhere (thread pools, forked pool workers,
    :data:`SERIAL`) the serial twins run the same per-hopper kernel, with the same bits.
    """
    global _PARALLEL_PID
    if SERIAL or threading.current_thread() is not threading.main_thread():
        return False
    pid = os.getpid()
    if _PARALLEL_PID is None:
        _PARALLEL_PID = pid
    return pid == _PARALLEL_PID


def launch(parallel, serial, threads, *args):
    """Run a batch kernel: ``parallel(*args)`` (``prange``) where :func:`parallel_ok`,
    with ``threads`` numba threads for the call (None: numba's current setting), else its
    serial twin ``serial(*args)`` on the calling thread (same per-hopper kernel, same
    bits).  ``threads`` is validated either way."""
    top = numba.config.NUMBA_NUM_THREADS
    if threads is not None:
        threads = check_option("threads", threads, 1, top, f"an integer in [1, {top}]",
                               integer=True)
    if not parallel_ok():
        serial(*args)
        return
    if threads is None:
        parallel(*args)
        return
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        parallel(*args)
    finally:
        numba.set_num_threads(old)


# --------------------------------------------------------------------------- MD-SLIP
def mdslip_stride(z, ydot, theta_td, k=36.0, c=0.0, C0=0.0, C1=0.0, y=0.0, terrain=None,
                  horizon=STANCE_HORIZON) -> EngineStride:
    """One MD-SLIP stride from apex ``(z, ydot, y)``: plain floats and an int failure code.

    Same result as ``MDSLIP(k, c).apex_map(Apex(z, ydot, y), theta_td, terrain, C0=C0,
    C1=C1)`` (bit for bit; the Python reference ``apex_map_reference`` to rounding).
    ``terrain``: a terrain object (default flat ground) or an encoded ``(kind, params)``
    pair from :func:`mdslip_core.engine.encode`.
    """
    z = _scalar("z", z)
    ydot = _scalar("ydot", ydot)
    theta_td = _scalar("theta_td", theta_td)
    k = _scalar("k", k)
    c = _scalar("c", c)
    C0 = _scalar("C0", C0)
    C1 = _scalar("C1", C1)
    y = _scalar("y", y)
    kind, params = _flat() if terrain is None else as_encoded(terrain)
    h = horizon if horizon == STANCE_HORIZON else check_horizon(horizon)
    r = _mdslip_stride(z, ydot, y, theta_td, C0, C1, k, c, kind, params, h)
    return EngineStride(float(r[0]), float(r[1]), float(r[2]), int(r[3]), float(r[4]),
                        float(r[5]), float(r[6]))


def batch_mdslip(z, ydot, theta_td, k=36.0, c=0.0, C0=0.0, C1=0.0, y=0.0, terrain=None,
                 horizon=STANCE_HORIZON, threads=None) -> EngineBatch:
    """One stride of every hopper (inputs broadcast; prange over hoppers).

    Hopper ``i`` gets exactly the bits :func:`mdslip_stride` gives for its inputs.
    ``threads``: numba threads for this call (default: numba's current setting).
    """
    a, shape = _inputs(z, ydot, theta_td, k, c, C0, C1, y)
    kind, params = as_encoded(_flat() if terrain is None else terrain)
    h = check_horizon(horizon)
    n = a["z"].size
    out = np.empty((n, _h.NFIELD))
    fail = np.empty(n, np.int64)
    launch(_h.stride_batch, _h.stride_serial, threads, _h.MDSLIP, a["z"], a["ydot"], a["y"],
           a["theta_td"], a["C0"], a["C1"], a["k"], a["c"], kind, params, h, MU_OFF, False, out,
           fail)

    def col(f):
        return np.ascontiguousarray(out[:, f]).reshape(shape)

    return EngineBatch(col(_h.F_Z), col(_h.F_YD), col(_h.F_Y), fail.reshape(shape),
                       col(_h.F_TST), col(_h.F_TD), col(_h.F_TUP))


def apex_record(n: int, n_strides: int, record: bool) -> np.ndarray:
    """The kernels' apex record: (n, n_strides + 1, 3) of nan, or an empty (0, 1, 3)."""
    return np.full((n, n_strides + 1, 3), np.nan) if record else np.empty((0, 1, 3))


def run_strides(z, ydot, theta_td, n_strides, k=36.0, c=0.0, C0=0.0, C1=0.0, y=0.0,
                terrain=None, horizon=STANCE_HORIZON, record=False,
                threads=None) -> EngineRun:
    """Up to ``n_strides`` strides per hopper with fixed controls, all in compiled code.

    A hopper stops at its first failure; the result holds the last apex it reached
    (the start of the failing stride), the failure code and the failing stride index.
    """
    n_strides = check_count("n_strides", n_strides)
    a, shape = _inputs(z, ydot, theta_td, k, c, C0, C1, y)
    kind, params = as_encoded(_flat() if terrain is None else terrain)
    h = check_horizon(horizon)
    n = a["z"].size
    out = np.empty((4, n))
    fail = np.empty((3, n), np.int64)
    rec = apex_record(n, n_strides, record)
    launch(_h.run_batch, _h.run_serial, threads, _h.MDSLIP, a["z"], a["ydot"], a["y"],
           a["theta_td"], a["C0"], a["C1"], a["k"], a["c"], kind, params, h, MU_OFF,
           n_strides, False, out, fail, rec)
    return EngineRun(*(v.reshape(shape) for v in out[:3]), fail[0].reshape(shape),
                     fail[1].reshape(shape), out[3].reshape(shape), n_strides,
                     rec.reshape(shape + rec.shape[1:]) if record else None)
