"""Batch apex-to-apex map: one stride of N hoppers at once on numpy arrays.

:func:`batch_apex_map` is the array face of ``model.apex_map`` (eq 31) with the same
failure codes, terrain contact rule and body-clearance check.  It is a thin wrapper of
the compiled stride engine (:mod:`mdslip_core.engine.hopper`): inputs are validated and
broadcast here, every hopper runs the engine's per-hopper kernel in a ``prange`` loop,
so hopper ``i`` gets exactly the bits of a one-hopper call with its inputs, and of
``model.apex_map`` (which runs the same kernel).

Terrains the engine cannot encode (a user's own :class:`Terrain` subclass) and
subclasses of the models (which may override the stance) fall back to the Python
reference ``model.apex_map_reference`` hopper by hopper (what ``model.apex_map`` runs
for them too; Python speed).

All arrays broadcast; every output has the broadcast shape.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from mdslip_core.engine import hopper as _h
from mdslip_core.engine.terrain import encode
from mdslip_core.models.bridge import model_batch, model_code
from mdslip_core.models.contact import check_mu
from mdslip_core.models.hopper import (
    APEX_Y_RANGE,
    APEX_YDOT_RANGE,
    APEX_Z_RANGE,
    THETA_RANGE,
    HopperModel,
)
from mdslip_core.models.mdslip import MDSLIP
from mdslip_core.models.slip import SLIP, TDSLIP
from mdslip_core.state import Apex
from mdslip_core.terrain import FLAT, Terrain
from mdslip_core.validate import check_array, quiet

WORK_KEYS = ("leg", "hip", "damping", "unload", "positive")


@dataclass
class BatchResult:
    """Next apex of every hopper (nan where ``failure != 0``) and the stride's details.

    ``touchdown`` / ``liftoff`` hold polar arrays ``r, theta, rdot, thetadot``; ``toe``
    the toe ``(y, z)``; ``work`` the stance energy terms of :class:`StrideResult`
    (only when asked for, else empty).
    """

    z: np.ndarray
    ydot: np.ndarray
    y: np.ndarray
    failure: np.ndarray
    t_stance: np.ndarray
    t_flight_down: np.ndarray
    t_flight_up: np.ndarray
    touchdown: dict
    liftoff: dict
    toe: tuple
    work: dict = field(default_factory=dict)

    @property
    def ok(self) -> np.ndarray:
        return self.failure == 0


def _as_arrays(model: HopperModel, z, ydot, theta_td, y, controls):
    """Validate and broadcast the inputs; flat float arrays and the output shape."""
    if not isinstance(model, (MDSLIP, SLIP, TDSLIP)):
        raise ValueError(f"batch_apex_map supports SLIP, TDSLIP and MDSLIP, got {model!r}")
    unknown = set(controls) - set(model.controls)
    if unknown:
        raise ValueError(f"{model.name} takes controls {model.controls}, got {sorted(unknown)}")
    names = ["z", "ydot", "theta_td", "y", *model.controls]
    values = [z, ydot, theta_td, 0.0 if y is None else y,
              *(controls.get(n, 0.0) for n in model.controls)]
    arrays = []
    for name, v in zip(names, values, strict=True):
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be an array of real numbers, got {v!r}") from None
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite (no NaN or inf)")
        arrays.append(a)
    try:
        arrays = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrays, strict=True))
        raise ValueError(f"input shapes do not broadcast: {shapes}") from None
    out = dict(zip(names, (np.array(a, dtype=np.float64, order="C").ravel() for a in arrays),
                   strict=True))
    if out["z"].size > 2**26:
        raise ValueError(f"at most {2**26} hoppers per call, got {out['z'].size}")
    # the ranges of model.apex_map (issue 12)
    check_array("z", out["z"], *APEX_Z_RANGE)
    check_array("ydot", out["ydot"], *APEX_YDOT_RANGE)
    check_array("y", out["y"], *APEX_Y_RANGE)
    check_array("theta_td", out["theta_td"], *THETA_RANGE, lo_open=True, hi_open=True)
    for n in model.controls:
        check_array(n, out[n], *model.control_bounds.get(n, (-math.inf, math.inf)))
    return out, arrays[0].shape


def batch_apex_map(model: HopperModel, z, ydot, theta_td, terrain: Terrain = FLAT, y=None,
                   *, work: bool = False, tf_guess=None, threads=None, mu=None,
                   **controls) -> BatchResult:
    """One stride of every hopper from apex ``(z, ydot, y)`` with touchdown angle ``theta_td``.

    ``controls`` are the model's (``C0``, ``C1`` for MD-SLIP, ``alpha`` for TD-SLIP,
    none for SLIP), arrays or scalars, default 0.  ``work=True`` also returns the
    stance energy terms.  Hopper by hopper the bits of ``model.apex_map``; the Python
    reference ``model.apex_map_reference`` to ~1e-14 for MD-SLIP, ~1e-12 for SLIP and
    ~1e-8 for TD-SLIP (the engine solves t_f by Newton, the reference by a secant; see
    :mod:`mdslip_core.engine.ode`).

    Valid inputs (ValueError naming the field outside): the ranges of
    ``model.apex_map`` (z in [-1e3, 1e3], ydot in [0, 100], y in [-1e6, 1e6], theta_td
    in (-pi/2, pi/2), controls in ``model.control_bounds``), at most 2^26 hoppers.  A
    hopper is ``ok`` only if every number of its stride is finite (else NO_LIFTOFF).

    ``tf_guess`` is deprecated (DeprecationWarning; to be removed): it has no effect,
    the engine solves for t_f (Newton) from its own start.  It is still validated
    (TD-SLIP only, in (0, inf) or nan).  ``threads``: numba threads
    for this call (default: numba's setting).  ``mu``: as ``model.apex_map`` (None: the
    paper's bilateral contact; else unilateral with friction, ``Failure.TOE_SLIP``).
    """
    a, shape = _as_arrays(model, z, ydot, theta_td, y, controls)
    mu = check_mu(mu)
    _tf_guess(model, tf_guess, shape)
    try:
        code = encode(terrain)
        model_code(model)
    except ValueError:
        rec, fail = _scalar_fallback(model, a, terrain, work, mu)
    else:
        with quiet():
            rec, fail = model_batch(model, a["z"], a["ydot"], a["theta_td"], code, a["y"],
                                    work, threads, mu, **{n: a[n] for n in model.controls})
    _ok_finite(rec, fail, work)

    def out(j):
        return rec[:, j].reshape(shape)

    ok_td = np.isfinite(rec[:, _h.F_TD])
    r_td = np.where(ok_td, 1.0, np.nan)
    return BatchResult(
        z=out(_h.F_Z), ydot=out(_h.F_YD), y=out(_h.F_Y), failure=fail.reshape(shape),
        t_stance=out(_h.F_TST), t_flight_down=out(_h.F_TD), t_flight_up=out(_h.F_TUP),
        touchdown={"r": r_td.reshape(shape), "theta": a["theta_td"].reshape(shape).copy(),
                   "rdot": out(_h.F_RD_TD), "thetadot": out(_h.F_THD_TD)},
        liftoff={"r": out(_h.F_R), "theta": out(_h.F_TH), "rdot": out(_h.F_RD),
                 "thetadot": out(_h.F_THD)},
        toe=(out(_h.F_YTOE), out(_h.F_ZTOE)),
        work={key: out(_h.FIELDS.index(key)) for key in WORK_KEYS} if work else {})


def _ok_finite(rec, fail, work):
    """No hopper is ok unless every number of its stride is finite (else NO_LIFTOFF)."""
    cols = [_h.F_Z, _h.F_YD, _h.F_Y, _h.F_TST, _h.F_TD, _h.F_TUP, _h.F_RD_TD, _h.F_THD_TD,
            _h.F_R, _h.F_TH, _h.F_RD, _h.F_THD, _h.F_YTOE, _h.F_ZTOE]
    if work:
        cols += [_h.FIELDS.index(key) for key in WORK_KEYS]
    bad = (fail == 0) & ~np.all(np.isfinite(rec[:, cols]), axis=1)
    if np.any(bad):
        fail[bad] = 5  # Failure.NO_LIFTOFF
        rec[np.ix_(bad, [_h.F_Z, _h.F_YD, _h.F_Y, _h.F_TUP])] = np.nan


def _scalar_fallback(model, a, terrain, work, mu=None):
    """Records and failure codes from the Python reference per hopper (unencodable
    terrain or a model subclass)."""
    n = a["z"].size
    rec = np.full((n, _h.NFIELD), np.nan)
    fail = np.empty(n, np.int64)
    for i in range(n):
        r = model.apex_map_reference(Apex(a["z"][i], a["ydot"][i], a["y"][i]),
                                     a["theta_td"][i], terrain=terrain, mu=mu,
                                     **{k: a[k][i] for k in model.controls})
        fail[i] = int(r.failure)
        row = rec[i]
        row[_h.F_TD] = r.t_flight_down
        if r.touchdown is not None:
            row[_h.F_RD_TD], row[_h.F_THD_TD] = r.touchdown.rdot, r.touchdown.thetadot
            row[_h.F_YTOE], row[_h.F_ZTOE] = r.toe
        if r.liftoff is not None:
            row[_h.F_TST] = r.t_stance
            row[_h.F_R:_h.F_THD + 1] = r.liftoff.as_array()
            if work:
                for key in WORK_KEYS:
                    row[_h.FIELDS.index(key)] = r.work[key]
        if r.ok:
            row[_h.F_Z], row[_h.F_YD], row[_h.F_Y] = r.apex.z, r.apex.ydot, r.apex.y
            row[_h.F_TUP] = r.t_flight_up
    return rec, fail


def _tf_guess(model, tf_guess, shape):
    """Validate the deprecated TD-SLIP t_f guesses, and warn (see batch_apex_map)."""
    if tf_guess is None:
        return None
    if not isinstance(model, TDSLIP):
        raise ValueError(f"tf_guess applies to TD-SLIP only, not {model.name}")
    try:
        g = np.broadcast_to(np.asarray(tf_guess, dtype=float), shape)
    except ValueError:
        raise ValueError(f"tf_guess{np.shape(tf_guess)} does not broadcast to {shape}") from None
    if np.any(g <= 0.0) or np.any(np.isinf(g)):
        raise ValueError("tf_guess must be in (0, inf) or nan (no guess)")
    warnings.warn("batch_apex_map(tf_guess=...) is deprecated and has no effect (the engine "
                  "solves t_f by Newton from its own start)", DeprecationWarning, stacklevel=3)
    return g
