"""Compiled stride engine (numba): MD-SLIP apex -> apex strides on any terrain.

Replaces the numpy batch engine for MD-SLIP.  Every stride runs the scalar map's
algorithm (``MDSLIP(k, c).apex_map``) in compiled code, per hopper, so one kernel
serves a single stride, a ``prange`` batch and a multi-stride run, bit for bit::

    from mdslip_core.engine import mdslip_stride, batch_mdslip, run_strides, encode
    r = mdslip_stride(z=1.3, ydot=1.0, theta_td=0.25, k=36.0, c=0.5, C0=0.0, C1=0.0)
    b = batch_mdslip(z_array, ydot_array, theta_array, k=36.0, terrain=paper_terrain(4))
    run = run_strides(z_array, ydot_array, theta_array, n_strides=100, k=36.0)

Terrains are passed as objects or as pre-encoded ``encode(terrain)`` pairs; the
compiled :func:`height` reproduces ``terrain.height`` bit for bit.  Failure codes
are those of :class:`mdslip_core.Failure`.  Kernels are cached on disk
(``cache=True``): the first call in a fresh environment compiles (tens of seconds),
later processes load the cache.

Modules: :mod:`.terrain` (encoding, ``height``), :mod:`.stride` (kernels),
:mod:`.api` (validated wrappers), :mod:`.agreement` (scalar-map comparison harness).
"""
from .api import (
    EngineBatch,
    EngineRun,
    EngineStride,
    as_encoded,
    batch_mdslip,
    mdslip_stride,
    run_strides,
)
from .terrain import encode, height, heights

__all__ = ["encode", "height", "heights", "mdslip_stride", "batch_mdslip", "run_strides",
           "EngineStride", "EngineBatch", "EngineRun", "as_encoded"]
