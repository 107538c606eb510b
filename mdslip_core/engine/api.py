"""Python wrappers of the compiled stride kernels: validation, broadcasting, results."""
from __future__ import annotations

import math
import numbers
import os
import threading
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import stride as _k
from .terrain import encode

__all__ = ["EngineStride", "EngineBatch", "EngineRun", "mdslip_stride", "batch_mdslip",
           "run_strides", "as_encoded"]


class EngineStride(NamedTuple):
    """One stride: next apex (nan on failure), failure code (``Failure`` int), durations."""

    z: float
    ydot: float
    y: float
    failure: int
    t_stance: float
    t_flight_down: float
    t_flight_up: float

    @property
    def ok(self) -> bool:
        return self.failure == 0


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

    @property
    def ok(self) -> np.ndarray:
        return self.failure == 0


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
_RANGES = {  # name: (lo, hi, lo_open, text)
    "z": (-math.inf, math.inf, False, "finite"),
    "ydot": (0.0, math.inf, False, "finite and in [0, inf)"),
    "y": (-math.inf, math.inf, False, "finite"),
    "theta_td": (-math.pi / 2, math.pi / 2, False,
                 f"finite and in [{-math.pi / 2}, {math.pi / 2}] rad"),
    "k": (0.0, math.inf, True, "finite and > 0"),
    "c": (0.0, math.inf, False, "finite and >= 0"),
    "C0": (-math.inf, math.inf, False, "finite"),
    "C1": (-math.inf, math.inf, False, "finite"),
}


def _check_scalar(name, value):
    """Fast path of :func:`_check_array` for one real number."""
    lo, hi, lo_open, text = _RANGES[name]
    tv = type(value)
    if tv is float or tv is np.float64:
        v = float(value)
        if math.isfinite(v) and (lo < v <= hi or (v == lo and not lo_open)):
            return v
        raise ValueError(f"{name} must be {text}, got {value!r}")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating,
                                                                     np.integer)):
        if np.ndim(value) == 0:
            return float(_check_array(name, value))
        raise ValueError(f"mdslip_stride takes scalars; {name} has shape {np.shape(value)} "
                         "(use batch_mdslip for arrays)")
    v = float(value)
    if not (math.isfinite(v) and lo <= v <= hi) or (lo_open and v == lo):
        raise ValueError(f"{name} must be {text}, got {value!r}")
    return v


def _check_array(name, value):
    lo, hi, lo_open, text = _RANGES[name]
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number ({text}), got {value!r}")
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real number(s) ({text}), got {value!r}") from None
    bad = ~np.isfinite(a) | (a < lo) | (a > hi)
    if lo_open:
        bad |= a == lo
    if np.any(bad):
        first = a[bad].flat[0] if a.ndim else float(a)
        raise ValueError(f"{name} must be {text}, got {first!r}"
                         + (f" (at index {np.argwhere(bad)[0].tolist()})" if a.ndim else ""))
    return a


def _check_horizon(horizon):
    try:
        h = float(horizon)
    except (TypeError, ValueError):
        raise ValueError(f"horizon must be a real number in (0, inf), got {horizon!r}") from None
    if not (math.isfinite(h) and h > 0.0):
        raise ValueError(f"horizon must be finite and in (0, inf), got {horizon!r}")
    return h


def as_encoded(terrain):
    """A terrain object, or an already encoded ``(kind, params)`` pair, as that pair."""
    if isinstance(terrain, tuple):
        if len(terrain) == 2 and type(terrain[0]) is int and type(terrain[1]) is np.ndarray \
                and terrain[1].dtype == np.float64 and terrain[1].ndim == 1 \
                and terrain[1].flags.c_contiguous and 0 <= terrain[0] <= 5 \
                and terrain[1].size >= 6:
            return terrain  # as returned by encode()
        if len(terrain) != 2:
            raise ValueError("an encoded terrain is a (kind, params) pair")
        kind, params = terrain
        if isinstance(kind, bool) or not isinstance(kind, numbers.Integral) \
                or int(kind) not in range(6):
            raise ValueError(f"terrain kind must be an integer 0..5, got {kind!r}")
        params = np.ascontiguousarray(params, dtype=np.float64)
        if params.ndim != 1 or params.size < 6:
            raise ValueError("terrain params must be a 1-D float array (see engine.terrain)")
        return int(kind), params
    return encode(terrain)


def _inputs(z, ydot, theta_td, k, c, C0, C1, y):
    names = ("z", "ydot", "theta_td", "k", "c", "C0", "C1", "y")
    arrays = [_check_array(n, v) for n, v in zip(names, (z, ydot, theta_td, k, c, C0, C1, y),
                                                  strict=True)]
    try:
        b = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrays, strict=True))
        raise ValueError(f"input shapes do not broadcast: {shapes}") from None
    shape = b[0].shape
    flat = {n: np.ascontiguousarray(a, dtype=np.float64).ravel()
            for n, a in zip(names, b, strict=True)}
    return flat, shape


class _threads:
    """Temporarily set numba's thread count (None: leave it)."""

    def __init__(self, n):
        self.n = n

    def __enter__(self):
        if self.n is not None:
            import numba

            if isinstance(self.n, bool) or not isinstance(self.n, numbers.Integral) \
                    or not 1 <= self.n <= numba.config.NUMBA_NUM_THREADS:
                raise ValueError(f"threads must be an integer in [1, "
                                 f"{numba.config.NUMBA_NUM_THREADS}], got {self.n!r}")
            self.old = numba.get_num_threads()
            numba.set_num_threads(int(self.n))
        return self

    def __exit__(self, *exc):
        if self.n is not None:
            import numba

            numba.set_num_threads(self.old)


# --------------------------------------------------------------------------- wrappers
def mdslip_stride(z, ydot, theta_td, k=36.0, c=0.0, C0=0.0, C1=0.0, y=0.0, terrain=None,
                  horizon=_k.STANCE_HORIZON) -> EngineStride:
    """One MD-SLIP stride from apex ``(z, ydot, y)``: plain floats and an int failure code.

    Same result as ``MDSLIP(k, c).apex_map(Apex(z, ydot, y), theta_td, terrain, C0=C0,
    C1=C1)`` to rounding.  ``terrain``: a terrain object (default flat ground) or an
    encoded ``(kind, params)`` pair from :func:`mdslip_core.engine.encode`.
    """
    z = _check_scalar("z", z)
    ydot = _check_scalar("ydot", ydot)
    theta_td = _check_scalar("theta_td", theta_td)
    k = _check_scalar("k", k)
    c = _check_scalar("c", c)
    C0 = _check_scalar("C0", C0)
    C1 = _check_scalar("C1", C1)
    y = _check_scalar("y", y)
    kind, params = _flat() if terrain is None else as_encoded(terrain)
    h = horizon if horizon == _k.STANCE_HORIZON else _check_horizon(horizon)
    r = _k.stride(z, ydot, y, theta_td, C0, C1, k, c, kind, params, h)
    return EngineStride(float(r[0]), float(r[1]), float(r[2]), int(r[3]), float(r[4]),
                        float(r[5]), float(r[6]))


def batch_mdslip(z, ydot, theta_td, k=36.0, c=0.0, C0=0.0, C1=0.0, y=0.0, terrain=None,
                 horizon=_k.STANCE_HORIZON, threads=None) -> EngineBatch:
    """One stride of every hopper (inputs broadcast; prange over hoppers).

    Hopper ``i`` gets exactly the bits :func:`mdslip_stride` gives for its inputs.
    ``threads``: numba threads for this call (default: numba's current setting).
    """
    a, shape = _inputs(z, ydot, theta_td, k, c, C0, C1, y)
    kind, params = as_encoded(_flat() if terrain is None else terrain)
    h = _check_horizon(horizon)
    n = a["z"].size
    out = np.empty((6, n))
    fail = np.empty(n, np.int64)
    with _threads(threads):
        _k.stride_batch(a["z"], a["ydot"], a["y"], a["theta_td"], a["C0"], a["C1"], a["k"],
                        a["c"], kind, params, h, out, fail)
    return EngineBatch(*(v.reshape(shape) for v in out[:3]), fail.reshape(shape),
                       *(v.reshape(shape) for v in out[3:]))


def run_strides(z, ydot, theta_td, n_strides, k=36.0, c=0.0, C0=0.0, C1=0.0, y=0.0,
                terrain=None, horizon=_k.STANCE_HORIZON, record=False,
                threads=None) -> EngineRun:
    """Up to ``n_strides`` strides per hopper with fixed controls, all in compiled code.

    A hopper stops at its first failure; the result holds the last apex it reached
    (the start of the failing stride), the failure code and the failing stride index.
    """
    if isinstance(n_strides, bool) or not isinstance(n_strides, numbers.Integral) \
            or n_strides < 0:
        raise ValueError(f"n_strides must be an integer >= 0, got {n_strides!r}")
    a, shape = _inputs(z, ydot, theta_td, k, c, C0, C1, y)
    kind, params = as_encoded(_flat() if terrain is None else terrain)
    h = _check_horizon(horizon)
    n = a["z"].size
    out = np.empty((4, n))
    fail = np.empty((2, n), np.int64)
    rec = np.full((n, int(n_strides) + 1, 3), np.nan) if record else np.empty((0, 1, 3))
    with _threads(threads):
        _k.run_batch(a["z"], a["ydot"], a["y"], a["theta_td"], a["C0"], a["C1"], a["k"],
                     a["c"], kind, params, h, int(n_strides), out, fail, rec)
    res = EngineRun(*(v.reshape(shape) for v in out[:3]), fail[0].reshape(shape),
                    fail[1].reshape(shape), out[3].reshape(shape), int(n_strides),
                    rec.reshape(shape + rec.shape[1:]) if record else None)
    return res


_FLAT_CODE = None


def _flat():
    global _FLAT_CODE
    if _FLAT_CODE is None:
        from mdslip_core import Flat

        _FLAT_CODE = encode(Flat())
    return _FLAT_CODE


# --------------------------------------------------------------------------- every model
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


_CODES: dict = {}  #: model class -> (kernel code, control names); filled by model_code
def model_code(model):
    """(kernel model code, the model's control names in kernel order ``u0, u1``).

    MD-SLIP: ``(MDSLIP, ("C0", "C1"))``; TD-SLIP: ``(ODE, ("alpha",))``; SLIP:
    ``(ODE, ())`` (passive: alpha = 0).  ValueError for other models.
    """
    from mdslip_core.models.mdslip import MDSLIP
    from mdslip_core.models.slip import SLIP, TDSLIP

    from . import hopper as _h

    if not _CODES:
        _CODES.update({MDSLIP: (_h.MDSLIP, ("C0", "C1")), TDSLIP: (_h.ODE, ("alpha",)),
                       SLIP: (_h.ODE, ())})
    if type(model) in _CODES:
        return _CODES[type(model)]
    raise ValueError(f"the stride engine supports SLIP, TDSLIP and MDSLIP, got {model!r}")


def _model_controls(model, names, controls, n):
    u = [np.zeros(n), np.zeros(n)]
    for j, name in enumerate(names):
        u[j] = np.ascontiguousarray(np.broadcast_to(
            np.asarray(controls.get(name, 0.0), dtype=np.float64), (n,)))
    return u


def model_batch(model, z, ydot, theta_td, terrain=None, y=0.0, work=False, threads=None,
                **controls):
    """One stride of every hopper of ``model`` (flat float64 arrays of equal size n, or
    scalars; inputs are assumed validated, see ``batch_apex_map``).

    Returns ``(records (n, NFIELD), failure (n,))``; record fields ``hopper.FIELDS``.
    Hopper ``i`` gets the bits :func:`model_stride` gives for its inputs.
    """
    from . import hopper as _h

    code, names = model_code(model)
    z = np.ascontiguousarray(z, dtype=np.float64).ravel()
    n = z.size
    full = [np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)))
            for v in (ydot, y, theta_td, model.k, model.c)]
    u0, u1 = _model_controls(model, names, controls, n)
    kind, params = as_encoded(_flat() if terrain is None else terrain)
    out = np.empty((n, _h.NFIELD))
    fail = np.empty(n, np.int64)
    kernel = _h.stride_batch if parallel_ok() else _h.stride_serial
    with _threads(threads if kernel is _h.stride_batch else None):
        kernel(code, z, full[0], full[1], full[2], u0, u1, full[3], full[4], kind, params,
               float(model.stance_horizon), bool(work), out, fail)
    return out, fail


def model_stride(model, z, ydot, theta_td, terrain=None, y=0.0, work=False, **controls):
    """One stride of ``model`` from apex (z, ydot, y) with the compiled kernel: the full
    record (``hopper.FIELDS``, a float64 array) and the failure code.

    The fast scalar path of the planner and the inverse solvers: same result as
    ``model.apex_map`` to rounding (MD-SLIP ~1e-14, SLIP/TD-SLIP ~1e-12); inputs are
    not validated here beyond what the kernels need (callers validate).
    """
    from . import hopper as _h

    code, names = model_code(model)
    kind, params = _flat() if terrain is None else as_encoded(terrain)
    u0 = float(controls[names[0]]) if names else 0.0
    u1 = float(controls[names[1]]) if len(names) > 1 else 0.0
    row = np.empty(_h.NFIELD)
    fail = _h.stride_into(code, float(z), float(ydot), float(y), float(theta_td), u0, u1,
                          float(model.k), float(model.c), kind, params,
                          float(model.stance_horizon), bool(work), row)
    return row, int(fail)


def model_run(model, z, ydot, theta_td, n_strides, terrain=None, y=0.0, shortcut=True,
              threads=None, **controls) -> EngineRun:
    """Up to ``n_strides`` strides per hopper of ``model`` with fixed controls, all in
    compiled code (see :func:`run_strides`; flat float64 arrays of one size, or scalars).

    ``shortcut``: on flat ground stop a hopper whose apex (z, ydot) repeats bit for bit
    (``hopper`` module doc): final z, ydot and failure codes are the full run's bits;
    y and time continue along the cycle to rounding.  ``EngineRun.computed`` holds the
    strides actually computed per hopper.
    """
    from . import hopper as _h

    if isinstance(n_strides, bool) or not isinstance(n_strides, numbers.Integral) \
            or n_strides < 0:
        raise ValueError(f"n_strides must be an integer >= 0, got {n_strides!r}")
    code, names = model_code(model)
    z = np.ascontiguousarray(z, dtype=np.float64).ravel()
    n = z.size
    full = [np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)))
            for v in (ydot, y, theta_td, model.k, model.c)]
    u0, u1 = _model_controls(model, names, controls, n)
    kind, params = as_encoded(_flat() if terrain is None else terrain)
    out = np.empty((4, n))
    fail = np.empty((3, n), np.int64)
    rec = np.empty((0, 1, 3))
    kernel = _h.run_batch if parallel_ok() else _h.run_serial
    with _threads(threads if kernel is _h.run_batch else None):
        kernel(code, z, full[0], full[1], full[2], u0, u1, full[3], full[4], kind, params,
               float(model.stance_horizon), int(n_strides), bool(shortcut), out, fail, rec)
    res = EngineRun(out[0], out[1], out[2], fail[0], fail[1], out[3], int(n_strides))
    res.computed = fail[2]
    return res


def encode_or_none(terrain):
    """The engine encoding of ``terrain`` (None, or a flat ground at 0: the cached flat
    pair), or None if the engine cannot compile it."""
    if terrain is None:
        return _flat()
    if isinstance(terrain, tuple):
        return as_encoded(terrain)
    from mdslip_core.terrain import Flat

    if type(terrain) is Flat and terrain.h == 0.0:
        return _flat()
    try:
        return encode(terrain)
    except ValueError:
        return None


def _fast_inputs(model, apex, theta_td, terrain, controls):
    """The encoded terrain if the kernel can run this stride as ``model.apex_map`` would,
    else None (unsupported model or terrain, or inputs apex_map rejects or validates)."""
    code = encode_or_none(terrain) if not isinstance(terrain, tuple) else terrain
    if code is None or type(model) not in _CODES and not _supported(model):
        return None
    try:
        ok = all(math.isfinite(v) for v in (apex.z, apex.ydot, apex.y, theta_td,
                                            *controls.values())) \
            and apex.ydot >= 0.0 and abs(theta_td) <= math.pi / 2 \
            and set(controls) <= set(model.controls)
    except TypeError:
        return None
    return code if ok else None


def _supported(model):
    try:
        model_code(model)
    except ValueError:
        return False
    return True


def next_apex(model, apex, theta_td, terrain=None, **controls):
    """(z, ydot) of the next apex of ``model.apex_map(apex, theta_td, terrain, **controls)``
    on the compiled kernel, or None if the stride fails (the inverse solvers' residual)."""
    code = _fast_inputs(model, apex, theta_td, terrain, controls)
    if code is None:
        from mdslip_core.terrain import FLAT

        r = model.apex_map(apex, theta_td, terrain=FLAT if terrain is None else terrain,
                           **controls)
        return (r.apex.z, r.apex.ydot) if r.ok else None
    from . import hopper as _h

    m, names = _CODES[type(model)]
    row = np.empty(_h.NFIELD)
    kind, params = code
    fail = _h.stride_into(m, float(apex.z), float(apex.ydot), float(apex.y), float(theta_td),
                          float(controls[names[0]]) if names else 0.0,
                          float(controls[names[1]]) if len(names) > 1 else 0.0,
                          float(model.k), float(model.c), kind, params,
                          float(model.stance_horizon), False, row)
    return None if fail else (float(row[0]), float(row[1]))


def stride_result(model, apex, theta_td, terrain=None, work=True, **controls):
    """``model.apex_map(apex, theta_td, terrain, **controls)`` on the compiled kernel: a
    :class:`mdslip_core.state.StrideResult` (no trajectory).  ``terrain``: an object or
    an encoded pair.  Models or terrains the engine does not support, and inputs the
    scalar map would reject, go to ``model.apex_map`` itself (which validates)."""
    from mdslip_core.state import Apex, Failure, PolarState, StrideResult

    from . import hopper as _h

    code = _fast_inputs(model, apex, theta_td, terrain, controls)
    if code is None:
        from mdslip_core.terrain import FLAT

        t = FLAT if terrain is None else terrain
        return model.apex_map(apex, theta_td, terrain=t, **controls)
    row, fail = model_stride(model, apex.z, apex.ydot, theta_td, code, apex.y, work,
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
