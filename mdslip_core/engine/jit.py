"""The one numba decorator of the engine: every kernel's options stated once.

``@kernel`` is ``@njit(cache=True, error_model="numpy")``: compiled once per source
state into the keyed disk cache (:func:`mdslip_core.engine._use_keyed_cache`), with
numpy's float semantics (a division by zero gives inf/nan, as the Python reference
does, instead of raising).  No ``fastmath``: results are IEEE bit for bit the
operations written, which the bit-identity tests rely on.  ``@kernel(parallel=True)``
(``prange`` batches) and ``@kernel(inline="always")`` / ``inline="never"`` add options.
"""
from numba import njit

OPTIONS = {"cache": True, "error_model": "numpy"}  #: every kernel's njit options


def kernel(fn=None, **extra):
    """``@kernel`` or ``@kernel(**extra)``: :func:`numba.njit` with :data:`OPTIONS`."""
    if fn is None:
        return njit(**OPTIONS, **extra)
    return njit(**OPTIONS)(fn)
