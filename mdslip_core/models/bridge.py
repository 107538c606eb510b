"""The model-object bridge to the compiled stride engine: model objects in, kernel calls out.

Every model names its kernel with a class attribute ``kernel`` (``"MDSLIP"`` or ``"ODE"``,
a model code of :mod:`mdslip_core.engine.hopper`), read from the class itself only: a
subclass may override the stance, so it takes the Python path (``apex_map_reference``)
unless it names a kernel of its own.  The kernel's two control slots ``u0, u1`` hold
the model's ``controls`` in order.

Entry points used inside the library (inputs validated by their callers):
:func:`model_stride`, :func:`model_batch`, :func:`model_run`, :func:`next_apex` and
:func:`stride_result` (the body of ``model.apex_map``; its fallback calls
``apex_map_reference``, never ``apex_map``).

Units: dimensionless (paper Table 1).  Bit-identity contract: every entry point runs
the per-hopper kernel ``engine.hopper.stride_into``, so a hopper gets the same bits from
a single stride, a batch (parallel or serial, any thread count) or a run; stance values
agree with ``model.apex_map_reference`` to rounding (MD-SLIP ~1e-14, SLIP ~1e-12,
TD-SLIP ~1e-8).
"""
from __future__ import annotations

import math

import numpy as np

from mdslip_core.engine import hopper as _h
from mdslip_core.engine.api import EngineRun, apex_record, launch
from mdslip_core.engine.contact import MU_OFF
from mdslip_core.engine.inputs import check_count
from mdslip_core.engine.terrain import as_encoded, encode_or_none
from mdslip_core.engine.terrain import flat_code as _flat
from mdslip_core.state import Apex, Failure, PolarState, StrideResult

__all__ = ["model_code", "supports", "model_stride", "model_batch", "model_run", "next_apex",
           "stride_result"]


def model_code(model):
    """(kernel model code, the model's control names in kernel order ``u0, u1``).

    MD-SLIP: ``(MDSLIP, ("C0", "C1"))``; TD-SLIP: ``(ODE, ("alpha",))``; SLIP:
    ``(ODE, ())`` (passive: alpha = 0).  ValueError for models that name no kernel
    (their class's own ``kernel`` attribute; subclasses do not inherit it).
    """
    cls = type(model)
    name = cls.__dict__.get("kernel")
    if name is None:
        raise ValueError("the stride engine supports SLIP, TDSLIP and MDSLIP, got "
                         f"{model!r}")
    return getattr(_h, name), tuple(cls.controls)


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
    rec = apex_record(n, n_strides, record)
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
    if code is None or not supports(model):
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
    m, names = model_code(model)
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
