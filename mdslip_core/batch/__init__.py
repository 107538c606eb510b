"""Batch apex-to-apex map: one stride of N hoppers at once on numpy arrays.

:func:`batch_apex_map` is the array twin of ``model.apex_map`` (eq 31) with the same
failure codes, terrain contact rule and body-clearance check:

* flight: :mod:`batch_flight` (closed form on flat ground, first-root scan otherwise);
* stance: :mod:`batch_mdslip` (MD-SLIP, closed form) or :mod:`batch_ode`
  (SLIP and TD-SLIP, vectorised fixed-step DOP853 with refined events);
* clearance on rough terrain: the body at the scalar map's 129 stance samples.

All arrays broadcast; every output has the broadcast shape.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mdslip_core.batch import mdslip as batch_mdslip
from mdslip_core.batch import ode as batch_ode
from mdslip_core.batch.flight import touchdown
from mdslip_core.models.hopper import HopperModel
from mdslip_core.models.mdslip import MDSLIP, coefficients, state
from mdslip_core.models.slip import SLIP, TDSLIP
from mdslip_core.state import Failure, polar_to_cartesian
from mdslip_core.terrain import FLAT, Flat, Terrain

CLEARANCE_SAMPLES = 129  #: stance samples of the body-clearance check (as in hopper.py)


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
    out = dict(zip(names, (np.ascontiguousarray(a).ravel() for a in arrays), strict=True))
    if np.any(out["ydot"] < 0.0):
        raise ValueError("ydot must be in [0, inf) (forward hopping)")
    if np.any(np.abs(out["theta_td"]) > math.pi / 2):
        raise ValueError(f"theta_td must be in [{-math.pi / 2}, {math.pi / 2}] rad")
    return out, arrays[0].shape


def batch_apex_map(model: HopperModel, z, ydot, theta_td, terrain: Terrain = FLAT, y=None,
                   *, work: bool = False, tf_guess=None, **controls) -> BatchResult:
    """One stride of every hopper from apex ``(z, ydot, y)`` with touchdown angle ``theta_td``.

    ``controls`` are the model's (``C0``, ``C1`` for MD-SLIP, ``alpha`` for TD-SLIP,
    none for SLIP), arrays or scalars, default 0.  ``work=True`` also returns the
    stance energy terms.  Matches ``model.apex_map`` hopper by hopper.

    ``tf_guess`` (TD-SLIP only; array, nan = no guess) starts the self-consistent t_f
    secant there, e.g. at the previous stride's ``t_stance`` in a campaign: about half
    the stance integrations, the same converged t_f (|T_lo - t_f| < 1e-12), but an
    iteration path that differs from the scalar map's (failure codes can then differ
    in cases where the secant itself fails).
    """
    a, shape = _as_arrays(model, z, ydot, theta_td, y, controls)
    guess = _tf_guess(model, tf_guess, shape)
    n = a["z"].size
    th = a["theta_td"]
    t_d, fail = touchdown(a["z"], a["ydot"], a["y"], th, terrain)
    s, c = np.sin(th), np.cos(th)
    zd = -t_d
    rd_td, thd_td = -a["ydot"] * s + zd * c, -a["ydot"] * c - zd * s
    y_toe, z_toe = a["y"] + a["ydot"] * t_d + s, a["z"] - 0.5 * t_d * t_d - c
    go = np.flatnonzero(fail == 0)
    lo = np.full((4, n), np.nan)
    t_lo = np.full(n, np.nan)
    wk = {}
    sample = None
    if go.size:
        f_st, t_st, x_lo, wk_st, sample, lower = _stance(
            model, rd_td[go], th[go], thd_td[go], {k: a[k][go] for k in model.controls}, work,
            not isinstance(terrain, Flat), None if guess is None else guess[go])
        fail[go], t_lo[go], lo[:, go] = f_st, t_st, x_lo
        if work:
            wk = {key: np.full(n, np.nan) for key in wk_st}
            for key, v in wk_st.items():
                wk[key][go] = v
        if not isinstance(terrain, Flat):
            ok = np.flatnonzero(f_st == 0)
            hit = _body_hits(sample, ok, t_st[ok], y_toe[go[ok]], z_toe[go[ok]], lower[ok],
                             terrain)
            fail[go[ok[hit]]] = Failure.BODY_HIT_GROUND
    dy, dz, yd, zd_lo = polar_to_cartesian(*lo)
    stanced = fail == 0
    with np.errstate(invalid="ignore"):
        fail[stanced & (yd < 0.0)] = Failure.FORWARD_REVERSAL
        fail[stanced & (yd >= 0.0) & (zd_lo <= 0.0)] = Failure.NO_FLIGHT
    good = fail == 0
    nan = np.where(good, 0.0, np.nan)
    z_next = z_toe + dz + 0.5 * zd_lo * zd_lo + nan
    y_next = y_toe + dy + yd * zd_lo + nan

    def out(v):
        return np.asarray(v).reshape(shape)

    return BatchResult(
        z=out(z_next), ydot=out(yd + nan), y=out(y_next), failure=out(fail), t_stance=out(t_lo),
        t_flight_down=out(t_d), t_flight_up=out(zd_lo + nan),
        touchdown={"r": out(np.where(np.isfinite(t_d), 1.0, np.nan)), "theta": out(th + 0 * t_d),
                   "rdot": out(rd_td), "thetadot": out(thd_td)},
        liftoff=dict(zip(("r", "theta", "rdot", "thetadot"), (out(v) for v in lo), strict=True)),
        toe=(out(y_toe), out(z_toe)), work={k: out(v) for k, v in wk.items()})


def _tf_guess(model, tf_guess, shape):
    """The TD-SLIP t_f guesses as a flat array (nan = none), or None."""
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
    return np.ascontiguousarray(g).ravel()


def _stance(model, rd, th, thd, ctrl, want_work, rough, tf_guess=None):
    """The model's batch stance: (failure, t_lo, liftoff (4, n), work, sample, clear_lb).

    ``sample(i, t)`` gives the stance state of hoppers ``i`` at times ``t`` (n_i, m);
    ``clear_lb`` a lower bound of the body height above the toe during stance.
    """
    if isinstance(model, MDSLIP):
        C0, C1 = ctrl["C0"], ctrl["C1"]
        fail, t_lo, x_lo, wk = batch_mdslip.stance(model.k, model.c, rd, th, thd, C0, C1,
                                                   model.stance_horizon, want_work)

        def sample(i, t):
            coef = coefficients(rd[i], th[i], thd[i], model.k, C0[i], C1[i])
            col = [np.asarray(x)[:, None] for x in coef]
            return state(t, th[i, None], col, model.k, C0[i, None], C1[i, None])

        lb = (batch_mdslip.clearance_bound(model.k, rd, th, thd, C0, C1, t_lo, x_lo[1])
              if rough else None)
        return fail, t_lo, np.array(x_lo), wk, sample, lb
    if isinstance(model, (TDSLIP, SLIP)):
        alpha = ctrl.get("alpha", np.zeros_like(th))
        return batch_ode.stance(model, rd, th, thd, alpha, want_work, rough, tf_guess)
    raise ValueError(f"batch_apex_map supports SLIP, TDSLIP and MDSLIP, got {model!r}")


def _body_hits(sample, idx, t_lo, y_toe, z_toe, lower, terrain: Terrain):
    """Which hoppers ``idx`` put the body on/below the ground at a clearance sample.

    Hoppers whose body provably stays above ``terrain.zmax`` (``z_toe + lower``) are
    clear; the others are checked at the scalar map's samples.
    """
    hit = np.zeros(idx.size, bool)
    near = np.flatnonzero(~(z_toe + lower > terrain.zmax + 1e-12))
    if near.size:
        t = t_lo[near, None] * np.linspace(0.0, 1.0, CLEARANCE_SAMPLES)
        r, th, _, _ = sample(idx[near], t)
        yb = y_toe[near, None] - r * np.sin(th)
        zb = z_toe[near, None] + r * np.cos(th)
        hit[near] = np.any(zb <= terrain.height(yb), axis=1)
    return hit
