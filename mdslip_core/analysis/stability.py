"""Linear stability of apex fixed points: Jacobian of the apex map (eqs 38-42).

The Jacobian J = d(z1, ydot1)/d(z0, ydot0) is taken on flat ground with the
touchdown angle and the model controls *held fixed* (they are the gait's
parameters, not feedback).  Three finite-difference schemes:

* ``"forward"`` - the paper's eq 39 with step 1e-5 (error O(h) ~ 1e-5);
* ``"central"`` - O(h^2), step 1e-5 gives ~1e-10 truncation error;
* ``"richardson"`` - two central differences (h, h/2) combined, O(h^4).

Neutral eigenvalue.  A gait that sits inside a *family* of fixed points with the
same parameters has an eigenvalue exactly 1, the family tangent being its
eigenvector:

* MD-SLIP symmetric gait (C0 = C1 = 0): every apex whose symmetric angle
  (eqs 34-36) equals the given theta_td is itself a fixed point, and these apexes
  form a curve through w*; F is the identity along it.
* conservative SLIP (c = 0): energy E = z + ydot^2/2 is invariant, so
  grad E^T J = grad E^T (a left eigenvector with eigenvalue 1); the symmetric
  gaits of one theta_td form the curve again.

For such gaits stability is decided by the other eigenvalue (as in the paper,
Sect. 4.1); :func:`spectral_measure` drops the eigenvalue nearest 1 when ``neutral``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mdslip_core.analysis.fixed_points import FixedPoint, fixed_point
from mdslip_core.models import paper_model
from mdslip_core.models.bridge import next_apex
from mdslip_core.models.hopper import APEX_YDOT_RANGE, APEX_Z_RANGE, check_apex, check_theta
from mdslip_core.state import Apex, Failure
from mdslip_core.validate import check_array, check_finite, quiet

METHODS = ("forward", "central", "richardson")
PAPER_STEP = 1e-5
EIG_MAX = 1e150  #: largest |Re|, |Im| of an eigenvalue spectral_measure accepts (no overflow)


class StrideFailedError(ArithmeticError, ValueError):
    """A stride of a finite-difference stencil failed (``.failure`` tells why)."""

    def __init__(self, message, failure):
        super().__init__(message)
        self.failure = failure


def _next(model, z, ydot, theta_td, controls):
    """Next apex (z, ydot) of ``model.apex_map`` on flat ground (its kernel, its bits)."""
    try:
        nxt = next_apex(model, Apex(z, ydot), theta_td, **controls)
        if nxt is not None:
            return np.array(nxt)
        res = model.apex_map(Apex(z, ydot), theta_td, **controls)  # for the failure code
    except ValueError as e:  # a perturbed apex left the valid range
        raise StrideFailedError(f"stride refused at z={z}, ydot={ydot}: {e}",
                                Failure.NO_TOUCHDOWN) from None
    if not res.ok:
        raise StrideFailedError(f"stride failed at z={z}, ydot={ydot}: {res.failure.name}",
                                res.failure)
    return np.array([res.apex.z, res.apex.ydot])


def jacobian(model, apex: Apex, theta_td: float, controls: dict | None = None,
             method: str = "central", step: float = PAPER_STEP) -> np.ndarray:
    """2x2 Jacobian of the flat-ground apex map at ``apex`` (eqs 38-42), controls fixed.

    Valid inputs (ValueError naming the field outside): ``apex`` in the apex_map ranges
    (z in [-1e3, 1e3], ydot in [0, 100]), ``theta_td`` in (-pi/2, pi/2), controls in
    the model's ``control_bounds``, ``step`` in (0, 0.1].  Raises
    :class:`StrideFailedError` (an ArithmeticError and a ValueError) if a perturbed
    stride fails; the returned matrix is finite."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    step = check_finite("step", step, 0.0, 0.1, lo_open=True)
    apex = check_apex(apex)
    theta_td = check_theta("theta_td", theta_td)
    if not isinstance(controls, (dict, type(None))):
        raise ValueError(f"controls must be a dict, got {controls!r}")
    controls = model._controls(controls or {})
    with quiet():
        jac = _jacobian(model, apex, theta_td, controls, method, step)
    if not np.all(np.isfinite(jac)):
        raise StrideFailedError(f"non-finite Jacobian at {apex}", Failure.NO_LIFTOFF)
    return jac


def _jacobian(model, apex, theta_td, controls, method, step):
    w = np.array([apex.z, apex.ydot], float)
    f = lambda x: _next(model, x[0], x[1], theta_td, controls)  # noqa: E731
    if method == "forward":
        f0 = f(w)
        return np.column_stack([(f(w + step * e) - f0) / step for e in np.eye(2)])

    def central(h):
        return np.column_stack([(f(w + h * e) - f(w - h * e)) / (2 * h) for e in np.eye(2)])

    if method == "central":
        return central(step)
    return (4.0 * central(0.5 * step) - central(step)) / 3.0


@dataclass
class GaitStability:
    """Eigenvalues of a gait's Jacobian; ``rho`` = max|lambda| over the non-neutral ones."""

    fixed_point: FixedPoint
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    neutral: bool

    @property
    def rho(self) -> float:
        return spectral_measure(self.eigenvalues, self.neutral)

    @property
    def stable(self) -> bool:
        return bool(self.rho < 1.0)


def spectral_measure(eigenvalues, neutral: bool) -> float:
    """max|lambda|, leaving out the eigenvalue nearest 1 when ``neutral`` (a gait family).

    Valid: a 1-D array of finite real or complex eigenvalues, at least one (two when
    ``neutral``), ``|lambda| <= 1e150`` (ValueError naming ``eigenvalues`` otherwise).
    """
    lam = _eigenvalues(eigenvalues, 2 if neutral else 1)
    if neutral:
        lam = np.delete(lam, np.argmin(np.abs(lam - 1.0)))
    return float(np.max(np.abs(lam)))


def _eigenvalues(eigenvalues, n_min: int) -> np.ndarray:
    try:
        lam = np.asarray(eigenvalues, dtype=complex)
    except (TypeError, ValueError):
        raise ValueError(f"eigenvalues must be complex numbers, got {eigenvalues!r}") from None
    if lam.ndim != 1 or lam.size < n_min:
        raise ValueError(f"eigenvalues must be a 1-D array of >= {n_min} values, "
                         f"got shape {lam.shape}")
    check_array("eigenvalues (real parts)", lam.real, -EIG_MAX, EIG_MAX)
    check_array("eigenvalues (imaginary parts)", lam.imag, -EIG_MAX, EIG_MAX)
    return lam


def gait_stability(model, fp: FixedPoint, method: str = "central",
                   step: float = PAPER_STEP) -> GaitStability:
    """Jacobian and eigenvalues at the fixed point ``fp`` (must be ``fp.ok``)."""
    if not fp.ok:
        raise ValueError(f"fixed point not converged (residual {fp.residual}): {fp.message}")
    jac = jacobian(model, fp.apex, fp.theta_td, fp.controls, method, step)
    return GaitStability(fp, jac, np.linalg.eigvals(jac), fp.neutral)


def stability_at(model, apex: Apex, method: str = "central", **kwargs) -> GaitStability | None:
    """Fixed point of ``model`` through ``apex`` (see :func:`fixed_point`) and its stability;
    None if there is no fixed point or a perturbed stride fails.  Valid inputs: those
    of :func:`fixed_point` and :func:`jacobian` (ValueError outside)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    try:
        fp = fixed_point(model, apex, **kwargs)
        if not fp.ok:
            return None
        return gait_stability(model, fp, method)
    except StrideFailedError:
        return None
    except ArithmeticError:
        return None


# -- stability region maps (Figs 6, 7 and the k sweep) -------------------------------------
def _map_row(job) -> tuple[np.ndarray, np.ndarray]:
    """One row (fixed z) of a map: rho and theta_td for each ydot (nan = no gait)."""
    name, k, c, z, ydots, method = job
    model = paper_model(name, k, c)
    rho, theta = np.full(len(ydots), np.nan), np.full(len(ydots), np.nan)
    guess = None
    for j, yd in enumerate(ydots):
        kw = {"guess": guess} if (guess and name == "TD-SLIP") else {}
        st = stability_at(model, Apex(float(z), float(yd)), method, **kw)
        if st is None and kw:
            st = stability_at(model, Apex(float(z), float(yd)), method)
        if st is not None:
            rho[j], theta[j] = st.rho, st.fixed_point.theta_td
            guess = {"theta_td": st.fixed_point.theta_td, **st.fixed_point.controls}
    return rho, theta


def stability_map(name: str, z_values, ydot_values, k: float = 36.0, c: float = 0.96,
                  method: str = "central", workers: int = 1, progress=None) -> dict:
    """Stability measure ``rho`` (non-neutral max|lambda|) and gait ``theta_td`` on a grid.

    Arrays have shape (len(z_values), len(ydot_values)); stable where rho < 1.
    Valid: 1-D ``z_values`` in [0, 1e3], ``ydot_values`` in [0, 100] (ValueError naming
    the field).  Rows run on a ProcessPoolExecutor when ``workers > 1``.  ``progress``: a
    bar factory as in :func:`mdslip_core.campaigns.runner.run_chunked` (None = silent).
    """
    from concurrent.futures import ProcessPoolExecutor

    paper_model(name, k, c)  # validates the name and parameters early
    z_values = _grid("z_values", z_values, (0.0, APEX_Z_RANGE[1]))
    ydots = _grid("ydot_values", ydot_values, APEX_YDOT_RANGE).tolist()
    jobs = [(name, k, c, float(z), ydots, method) for z in z_values]
    bar = progress(total=len(jobs), initial=0, desc=f"{name} k={k:g}") if progress else None
    rows = []
    with ProcessPoolExecutor(workers) if workers > 1 else _InProcess() as pool:
        for row in pool.map(_map_row, jobs):
            rows.append(row)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return {"z": np.asarray(z_values, float), "ydot": np.asarray(ydots),
            "rho": np.array([r[0] for r in rows]), "theta_td": np.array([r[1] for r in rows])}


def _grid(name, values, rng) -> np.ndarray:
    a = check_array(name, values, *rng)
    if a.ndim != 1:
        raise ValueError(f"{name} must be a 1-D sequence, got shape {a.shape}")
    return a


class _InProcess:
    """``map`` in this process, with the context-manager face of an executor."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    @staticmethod
    def map(func, jobs):
        return map(func, jobs)
