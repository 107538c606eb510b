"""Building blocks of the Sect. 5 campaigns: the paper's constants, the IC grid, one
batched stride and multi-stride simulation, row grouping of task chunks."""
from __future__ import annotations

import math

import numpy as np

from mdslip_core.batch import batch_apex_map
from mdslip_core.models import PAPER_MODELS
from mdslip_core.models.bridge import model_run
from mdslip_core.models.contact import check_mu
from mdslip_core.state import Failure

MODELS = PAPER_MODELS
TERRAINS = tuple(range(1, 8))            #: Tables 4-6
DEADBEAT_TERRAINS = tuple(range(2, 8))   #: Table 7
Z_RANGE, YDOT_RANGE = (1.01, 2.0), (0.032, 3.2)
GAIT_TOL = 1e-4                          #: ||w_i - w_f|| threshold of Table 6
NO_FIXED_POINT = -1
APEX_OUTSIDE_BOX = -2  #: ablation only: an apex left the IC box (``simulate(box=...)``)
CONTROL_NAMES = ("theta_td", "alpha", "C0", "C1")


# -- building blocks ----------------------------------------------------------
def ic_grid(nz: int = 100, nydot: int = 100, z_range=Z_RANGE, ydot_range=YDOT_RANGE):
    """Flattened (z, ydot) arrays of the paper's linearly spaced IC grid (z major)."""
    for name, n in (("nz", nz), ("nydot", nydot)):
        if int(n) != n or n < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {n!r}")
    zz, yy = np.meshgrid(np.linspace(*z_range, int(nz)), np.linspace(*ydot_range, int(nydot)),
                         indexing="ij")
    return zz.ravel(), yy.ravel()


def apex_step(model, z, ydot, y, theta_td, terr, controls):
    """One stride for arrays of hoppers: (z, ydot, y, failure) via the batch engine.

    Rows with a non-finite input or theta_td outside [-pi/2, pi/2] fail with
    ``Failure.INVALID_CONTROL`` instead of reaching the engine.
    """
    z, ydot, y, theta_td = (np.asarray(a, float) for a in (z, ydot, y, theta_td))
    ctrl = {n: np.asarray(v, float) for n, v in controls.items()}
    ok = np.isfinite(z) & np.isfinite(ydot) & (ydot >= 0) & np.isfinite(y) & \
        np.isfinite(theta_td) & (np.abs(theta_td) <= math.pi / 2)
    for v in ctrl.values():
        ok &= np.isfinite(v)
    out = np.full((3,) + z.shape, np.nan)
    fail = np.full(z.shape, int(Failure.INVALID_CONTROL))
    if ok.any():
        res = batch_apex_map(model, z[ok], ydot[ok], theta_td[ok], terrain=terr, y=y[ok],
                             **{n: v[ok] for n, v in ctrl.items()})
        out[:, ok] = res.z, res.ydot, res.y
        fail[ok] = np.asarray(res.failure).astype(int)
    return out[0], out[1], out[2], fail


def model_controls(model, row_controls: dict) -> dict:
    """The subset of the campaign control columns that ``model`` takes."""
    return {n: row_controls[n] for n in model.controls}


def simulate(model, terr, z, ydot, y, theta_td, controls: dict, n_strides: int,
             shortcut: bool = True, threads=None, mu=None, box=None):
    """``n_strides`` open-loop strides with fixed controls per hopper, in compiled code
    (``models.bridge.model_run``: one kernel call, no Python per stride).

    Returns final (z, ydot, y) (nan where failed), the failure code and the index
    (1-based) of the failing stride (0 = none).  Rows with a non-finite input or
    theta_td outside [-pi/2, pi/2] fail at stride 1 with ``Failure.INVALID_CONTROL``.

    ``shortcut`` (flat ground only): a hopper whose apex (z, ydot) repeats bit for bit
    is on a cycle of the map and its remaining strides are skipped; z, ydot, the failure
    code and stride are those of the full run bit for bit, y is continued along the cycle
    (to rounding).  ``mu``: None (the paper's bilateral contact) or the friction
    coefficient of the unilateral contact (``Failure.TOE_SLIP``).  ``box`` (an ablation,
    never the paper's rule): ``(z_lo, z_hi, ydot_lo, ydot_hi, margin)``; the first apex
    outside the box by more than ``margin`` fails with :data:`APEX_OUTSIDE_BOX` (every
    apex is recorded, so the shortcut is off).
    """
    mu = check_mu(mu)
    z, ydot, y, theta_td = (np.array(a, float).ravel() for a in (z, ydot, y, theta_td))
    ctrl = {n: np.broadcast_to(np.asarray(v, float), z.shape).ravel()
            for n, v in controls.items()}
    ok = np.isfinite(z) & np.isfinite(ydot) & (ydot >= 0) & np.isfinite(y) & \
        np.isfinite(theta_td) & (np.abs(theta_td) <= math.pi / 2)
    for v in ctrl.values():
        ok &= np.isfinite(v)
    fail = np.zeros(z.shape, int)
    step = np.zeros(z.shape, int)
    out = np.full((3,) + z.shape, np.nan)
    if int(n_strides) > 0:
        fail[~ok], step[~ok] = int(Failure.INVALID_CONTROL), 1
    else:
        out[:, ~ok] = z[~ok], ydot[~ok], y[~ok]
    if ok.any():
        run = model_run(model, z[ok], ydot[ok], theta_td[ok], int(n_strides), terrain=terr,
                        y=y[ok], shortcut=shortcut, threads=threads, mu=mu,
                        record=box is not None, **{n: v[ok] for n, v in ctrl.items()})
        fail[ok] = run.failure
        step[ok] = run.failed_stride + 1
        out[:, ok] = run.z, run.ydot, run.y
        if box is not None:
            fail[ok], step[ok] = _box_cut(run.apexes, box, fail[ok], step[ok])
    failed = fail != 0
    out[:, failed] = np.nan
    return out[0], out[1], out[2], fail, step


def _box_cut(apexes, box, fail, step):
    """(failure, stride) with :data:`APEX_OUTSIDE_BOX` at the first recorded apex (strides
    1..n, before any engine failure) that leaves ``box`` by more than its margin."""
    z_lo, z_hi, yd_lo, yd_hi, margin = (float(v) for v in box)
    z, yd = apexes[:, 1:, 0], apexes[:, 1:, 1]
    out = (z < z_lo - margin) | (z > z_hi + margin) | (yd < yd_lo - margin) | \
        (yd > yd_hi + margin)  # nan (after a failure) compares False
    first = np.where(out.any(axis=1), out.argmax(axis=1) + 1, 0)
    hit = (first > 0) & ((fail == 0) | (first < step))
    return np.where(hit, APEX_OUTSIDE_BOX, fail), np.where(hit, first, step)


def zero_mean(terrain):
    """``terrain`` minus its exact mean height (same shape; flat ground unchanged)."""
    if not hasattr(terrain, "moments"):
        return terrain
    return terrain.affine(1.0, -terrain.moments()[0])


def campaign_terrain(number: int, realization: int = -1, seed: int = 0,
                     centred: bool = False):
    """Paper terrain ``number`` (realization < 0) or realization ``realization`` of its
    seeded Table 3 family (issue 9, :mod:`mdslip_core.terrain.family`); ``centred``: the
    paper terrain minus its mean (:func:`zero_mean`, an ablation)."""
    if realization < 0:
        from mdslip_core.terrain import paper_terrain
        terr = paper_terrain(int(number))
        return zero_mean(terr) if centred else terr
    from mdslip_core.terrain.family import family_realization
    return family_realization(int(number), int(realization), int(seed))


def _groups(chunk: dict, keys=("model", "terrain")):
    """Yield (key values, row indices) for the distinct (model, terrain) pairs of a chunk
    (and realization, if the chunk has that column: key values then end with it)."""
    if "realization" in chunk and "realization" not in keys:
        keys = tuple(keys) + ("realization",)
    cols = np.stack([np.asarray(chunk[k], int) for k in keys], axis=1)
    for key in np.unique(cols, axis=0):
        yield tuple(int(v) for v in key), np.flatnonzero(np.all(cols == key, axis=1))


def _row_controls(chunk: dict, idx) -> dict:
    return {n: np.asarray(chunk[n], float)[idx] for n in CONTROL_NAMES[1:]}
