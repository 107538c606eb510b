"""Compiled stride engine (numba): apex -> apex strides of SLIP, TD-SLIP and MD-SLIP.

Every stride runs the scalar map's algorithm (the Python reference
``model.apex_map_reference``) in compiled code, per hopper, so one kernel serves a single
stride (``model.apex_map`` itself), a ``prange`` batch and a multi-stride run, bit for
bit::

    from mdslip_core.engine import mdslip_stride, batch_mdslip, run_strides, encode
    r = mdslip_stride(z=1.3, ydot=1.0, theta_td=0.25, k=36.0, c=0.5, C0=0.0, C1=0.0)
    b = batch_mdslip(z_array, ydot_array, theta_array, k=36.0, terrain=paper_terrain(4))
    run = run_strides(z_array, ydot_array, theta_array, n_strides=100, k=36.0)

Units: dimensionless (paper Table 1).  Bit-identity contract: terrain heights
(:func:`height`) and touchdown times are the Python maps' bits; stance values agree
with the Python reference ``model.apex_map_reference`` to rounding (MD-SLIP ~1e-14,
SLIP ~1e-12, TD-SLIP ~1e-8); a hopper gets the same bits from ``model.apex_map``, a
single stride, a batch (parallel or serial) or a run.  Failure codes are
those of :class:`mdslip_core.Failure`.  Kernels are cached on disk (``cache=True``) in a
folder keyed by a hash of the engine's sources (:func:`_use_keyed_cache`): the first call
in a fresh environment compiles (tens of seconds), later processes load it.

Modules, bottom up:

* :mod:`.terrain` the terrain layout, compiled ``height`` (bit-identical to Python);
* :mod:`.flight` failure codes, stride record fields, brentq, descent and ascent;
* :mod:`.closed_form` MD-SLIP closed-form stance (eqs 13-27), symmetric angle (eqs 34-36);
* :mod:`.contact` the unilateral contact check (``|T| <= mu N``, ``Failure.TOE_SLIP``);
* :mod:`.mdslip` MD-SLIP liftoff search, body clearance, work, the MD-SLIP stride;
* :mod:`.stance_rhs` SLIP / TD-SLIP stance ODE (eqs 5-6, 10);
* :mod:`.dop853` scipy's DOP853 tableau, step, error norm and dense output;
* :mod:`.ode_stance` SLIP / TD-SLIP stance integration: DOP853 steps, events, tape;
* :mod:`.slip_stance` SLIP / TD-SLIP stance kernels, TD-SLIP's ramp end t_f (Newton);
* :mod:`.hopper` one stride / batch / run kernel set for every model;
* :mod:`.inputs` argument validation shared by the wrappers;
* :mod:`.api` validated MD-SLIP wrappers, parallel-or-serial launch;
* :mod:`.ode` stance wrappers (:func:`.ode.stance`, :func:`.ode.batch_stance`);
* :mod:`.inverse` the apex-map inverse's Gauss-Newton solve with its stride residual.

The engine knows numbers, kernels and thread policy only: model objects reach it through
:mod:`mdslip_core.models.bridge`, terrain objects through their ``engine_code()``
(:mod:`mdslip_core.terrain.encode`); ``benchmarks/agreement.py`` compares it with the
Python reference maps.
"""
import hashlib
import os
from pathlib import Path

import numba


def cache_key(sources) -> str:
    """16 hex digits of the SHA-256 of the given source files (sorted by name)."""
    h = hashlib.sha256()
    for path in sorted(Path(p) for p in sources):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _use_keyed_cache():
    """Point numba's disk cache at a folder named by the hash of every engine source.

    numba checks only the timestamp of a kernel's own file, not of the kernels it calls in
    other files, so an edited callee could leave a stale kernel in the cache; a new key per
    source state makes that impossible.  ``NUMBA_CACHE_DIR`` (if set) is the parent folder,
    else this package's ``__pycache__``.  Runs before any kernel module is imported."""
    here = Path(__file__).parent
    base = os.environ.get("NUMBA_CACHE_DIR") or str(here / "__pycache__")
    numba.config.CACHE_DIR = os.path.join(base, "numba-" + cache_key(here.glob("*.py")))


_use_keyed_cache()

from .api import (  # noqa: E402  (after the cache folder is set)
    EngineBatch,
    EngineRun,
    EngineStride,
    as_encoded,
    batch_mdslip,
    mdslip_stride,
    run_strides,
)
from .closed_form import symmetric_theta_td  # noqa: E402
from .terrain import encode, height, heights  # noqa: E402

__all__ = ["encode", "height", "heights", "mdslip_stride", "batch_mdslip", "run_strides",
           "EngineStride", "EngineBatch", "EngineRun", "as_encoded", "symmetric_theta_td"]
