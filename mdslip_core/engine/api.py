"""Python wrappers of the compiled stride kernels: validation, broadcasting, results.

Holds the MD-SLIP entry points (:func:`mdslip_stride`, :func:`batch_mdslip`,
:func:`run_strides`, validated), the every-model entry points used inside the library
(:func:`model_stride`, :func:`model_batch`, :func:`model_run`, :func:`next_apex`,
:func:`stride_result`; inputs validated by their callers), terrain encoding helpers, and
:func:`launch`, the one place that decides between a ``prange`` kernel and its serial
twin (:func:`parallel_ok`).

Units: dimensionless (paper Table 1).  Bit-identity contract: every entry point runs
the per-hopper kernel :func:`.hopper.stride_into`, so a hopper gets the same bits from
a single stride, a batch (parallel or serial, any thread count) or a run; terrain heights
and touchdown times are the scalar map's bits, stance values agree with the Python
reference ``model.apex_map_reference`` to rounding (MD-SLIP ~1e-14, SLIP ~1e-12,
TD-SLIP ~1e-8).  ``model.apex_map`` itself runs :func:`stride_result` (this engine)
wherever the engine can run the stride, so it gives a batch's bits.
"""
from __future__ import annotations

import math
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
from .terrain import as_encoded, encode_or_none
from .terrain import flat_code as _flat

__all__ = ["EngineStride", "EngineBatch", "EngineRun", "mdslip_stride", "batch_mdslip",
           "run_strides", "as_encoded", "encode_or_none", "launch", "parallel_ok",
           "supports"]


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


def _apex_record(n: int, n_strides: int, record: bool) -> np.ndarray:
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
    rec = _apex_record(n, n_strides, record)
    launch(_h.run_batch, _h.run_serial, threads, _h.MDSLIP, a["z"], a["ydot"], a["y"],
           a["theta_td"], a["C0"], a["C1"], a["k"], a["c"], kind, params, h, MU_OFF,
           n_strides, False, out, fail, rec)
    return EngineRun(*(v.reshape(shape) for v in out[:3]), fail[0].reshape(shape),
                     fail[1].reshape(shape), out[3].reshape(shape), n_strides,
                     rec.reshape(shape + rec.shape[1:]) if record else None)


# --------------------------------------------------------------------------- every model
_CODES: dict = {}  #: model class -> (kernel code, control names); filled by model_code


def model_code(model):
    """(kernel model code, the model's control names in kernel order ``u0, u1``).

    MD-SLIP: ``(MDSLIP, ("C0", "C1"))``; TD-SLIP: ``(ODE, ("alpha",))``; SLIP:
    ``(ODE, ())`` (passive: alpha = 0).  ValueError for other models.
    """
    from mdslip_core.models.mdslip import MDSLIP
    from mdslip_core.models.slip import SLIP, TDSLIP

    if not _CODES:
        _CODES.update({MDSLIP: (_h.MDSLIP, ("C0", "C1")), TDSLIP: (_h.ODE, ("alpha",)),
                       SLIP: (_h.ODE, ())})
    if type(model) in _CODES:
        return _CODES[type(model)]
    raise ValueError(f"the stride engine supports SLIP, TDSLIP and MDSLIP, got {model!r}")


def _model_arrays(model, z, ydot, y, theta_td, terrain, controls):
    """(code, z, ydot, y, theta_td, u0, u1, k, c, kind, params): flat float64 arrays of
    one size for a batch or run of ``model``."""
    code, names = model_code(model)
    z = np.ascontiguousarray(z, dtype=np.float64).ravel()
    n = z.size

    def full(v):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)))

    u = [np.zeros(n), np.zeros(n)]
    for j, name in enumerate(names):
        u[j] = full(controls.get(name, 0.0))
    kind, params = as_encoded(_flat() if terrain is None else terrain)
    return (code, z, full(ydot), full(y), full(theta_td), u[0], u[1], full(model.k),
            full(model.c), kind, params)


def model_batch(model, z, ydot, theta_td, terrain=None, y=0.0, work=False, threads=None,
                mu=None, **controls):
    """One stride of every hopper of ``model`` (flat float64 arrays of equal size n, or
    scalars; inputs are assumed validated, see ``batch_apex_map``; ``mu``: None or the
    friction coefficient of the contact check, :mod:`.contact`).

    Returns ``(records (n, NFIELD), failure (n,))``; record fields ``hopper.FIELDS``.
    Hopper ``i`` gets the bits :func:`model_stride` gives for its inputs.
    """
    args = _model_arrays(model, z, ydot, y, theta_td, terrain, controls)
    n = args[1].size
    out = np.empty((n, _h.NFIELD))
    fail = np.empty(n, np.int64)
    launch(_h.stride_batch, _h.stride_serial, threads, *args, float(model.stance_horizon),
           _mu(mu), bool(work), out, fail)
    return out, fail


def _mu(mu) -> float:
    """The kernels' ``mu``: :data:`.contact.MU_OFF` for None (validated by the callers)."""
    return MU_OFF if mu is None else float(mu)


def _stride_row(model, names, code, z, ydot, y, theta_td, kind, params, work, controls,
                mu=None):
    """One stride of ``model`` (kernel ``code``, controls ``names``) into a new record."""
    row = np.empty(_h.NFIELD)
    fail = _h.stride_into(code, float(z), float(ydot), float(y), float(theta_td),
                          float(controls[names[0]]) if names else 0.0,
                          float(controls[names[1]]) if len(names) > 1 else 0.0,
                          float(model.k), float(model.c), kind, params,
                          float(model.stance_horizon), _mu(mu), bool(work), row)
    return row, int(fail)


def model_stride(model, z, ydot, theta_td, terrain=None, y=0.0, work=False, mu=None,
                 **controls):
    """One stride of ``model`` from apex (z, ydot, y) with the compiled kernel: the full
    record (``hopper.FIELDS``, a float64 array) and the failure code.

    The kernel call behind ``model.apex_map``, the planner and the inverse solvers: same
    result as ``model.apex_map_reference`` to rounding (MD-SLIP ~1e-14, SLIP ~1e-12,
    TD-SLIP ~1e-8); inputs are not validated here beyond what the kernels need (callers
    validate).
    """
    code, names = model_code(model)
    kind, params = _flat() if terrain is None else as_encoded(terrain)
    return _stride_row(model, names, code, z, ydot, y, theta_td, kind, params, work,
                       controls, mu)


def model_run(model, z, ydot, theta_td, n_strides, terrain=None, y=0.0, shortcut=True,
              threads=None, mu=None, record=False, **controls) -> EngineRun:
    """Up to ``n_strides`` strides per hopper of ``model`` with fixed controls, all in
    compiled code (see :func:`run_strides`; flat float64 arrays of one size, or scalars).

    ``shortcut``: on flat ground stop a hopper whose apex (z, ydot) repeats bit for bit
    (``hopper`` module doc): final z, ydot and failure codes are the full run's bits;
    y and time continue along the cycle to rounding.  ``EngineRun.computed`` holds the
    strides actually computed per hopper.  ``record``: keep every apex in
    ``EngineRun.apexes`` (n, n_strides + 1, 3) (the shortcut is then off).
    """
    n_strides = check_count("n_strides", n_strides)
    args = _model_arrays(model, z, ydot, y, theta_td, terrain, controls)
    n = args[1].size
    out = np.empty((4, n))
    fail = np.empty((3, n), np.int64)
    rec = _apex_record(n, n_strides, record)
    launch(_h.run_batch, _h.run_serial, threads, *args, float(model.stance_horizon),
           _mu(mu), n_strides, bool(shortcut), out, fail, rec)
    res = EngineRun(out[0], out[1], out[2], fail[0], fail[1], out[3], n_strides,
                    rec if record else None)
    res.computed = fail[2]
    return res


def _fast_inputs(model, apex, theta_td, terrain, controls):
    """The encoded terrain if the kernel can run this stride as the reference
    ``model.apex_map_reference`` would, else None (unsupported model or terrain, or
    inputs the scalar map rejects or validates)."""
    code = encode_or_none(terrain) if not isinstance(terrain, tuple) else terrain
    if code is None or type(model) not in _CODES and not supports(model):
        return None
    try:
        ok = all(math.isfinite(v) for v in (apex.z, apex.ydot, apex.y, theta_td,
                                            *controls.values())) \
            and apex.ydot >= 0.0 and abs(theta_td) <= math.pi / 2 \
            and set(controls) <= set(model.controls)
    except TypeError:
        return None
    return code if ok else None


def supports(model) -> bool:
    """True if the kernels run ``model`` (SLIP, TDSLIP, MDSLIP themselves, not
    subclasses); other models take the Python map, with terrain objects, not pairs."""
    try:
        model_code(model)
    except ValueError:
        return False
    return True


def _scalar_map(model, apex, theta_td, terrain, controls, mu=None):
    """The Python reference ``model.apex_map_reference`` (terrain None: flat ground),
    which validates; never ``model.apex_map``, which calls :func:`stride_result`."""
    from mdslip_core.terrain import FLAT

    return model.apex_map_reference(
        apex, theta_td, terrain=FLAT if terrain is None else terrain, mu=mu, **controls)


def next_apex(model, apex, theta_td, terrain=None, mu=None, **controls):
    """(z, ydot) of the next apex of ``model.apex_map(apex, theta_td, terrain, **controls)``
    on the compiled kernel, or None if the stride fails (the inverse solvers' residual)."""
    code = _fast_inputs(model, apex, theta_td, terrain, controls)
    if code is None:
        r = _scalar_map(model, apex, theta_td, terrain, controls, mu)
        return (r.apex.z, r.apex.ydot) if r.ok else None
    m, names = _CODES[type(model)]
    row, fail = _stride_row(model, names, m, apex.z, apex.ydot, apex.y, theta_td, *code,
                            False, controls, mu)
    return None if fail else (float(row[0]), float(row[1]))


def stride_result(model, apex, theta_td, terrain=None, work=True, mu=None, **controls):
    """``model.apex_map(apex, theta_td, terrain, **controls)`` on the compiled kernel: a
    :class:`mdslip_core.state.StrideResult` (no trajectory).  ``terrain``: an object or
    an encoded pair.  Models or terrains the engine does not support, and inputs the
    scalar map would reject, go to the Python reference ``model.apex_map_reference``
    (which validates).  ``model.apex_map`` (no trajectory) is this function after its
    validation; ``work=False`` leaves ``work`` empty."""
    from mdslip_core.state import Apex, Failure, PolarState, StrideResult

    code = _fast_inputs(model, apex, theta_td, terrain, controls)
    if code is None:
        return _scalar_map(model, apex, theta_td, terrain, controls, mu)
    row, fail = model_stride(model, apex.z, apex.ydot, theta_td, code, apex.y, work, mu,
                             **{n: controls.get(n, 0.0) for n in model.controls})
    fail = Failure(fail)
    if math.isnan(row[_h.F_TD]):
        return StrideResult(False, fail)
    td = PolarState(1.0, float(theta_td), float(row[_h.F_RD_TD]), float(row[_h.F_THD_TD]))
    lo = None if math.isnan(row[_h.F_TST]) else PolarState(
        *(float(v) for v in row[_h.F_R:_h.F_THD + 1]))
    wk = {} if lo is None or not work else {
        key: float(row[_h.FIELDS.index(key)]) for key in ("leg", "hip", "damping", "unload",
                                                         "positive")}
    ok = fail == Failure.NONE
    return StrideResult(
        ok, fail, Apex(float(row[_h.F_Z]), float(row[_h.F_YD]), float(row[_h.F_Y]))
        if ok else None, td, lo, (float(row[_h.F_YTOE]), float(row[_h.F_ZTOE])),
        float(row[_h.F_TD]), float(row[_h.F_TST]), float(row[_h.F_TUP]), wk)
