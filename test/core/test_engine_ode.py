"""The compiled SLIP / TD-SLIP stance kernel (mdslip_core.engine.ode) against the scalar models.

The reference is the stable top-level API only: ``SLIP(k, c).apex_map_reference``,
``TDSLIP(k, c).apex_map_reference`` / ``.stance`` (the Python paths) on flat ground,
composed here with exact ballistic flight.  Random touchdowns come from the paper's box
(k in [15, 100], c in [0, 2], apex z in [1.01, 2], ydot in [0.032, 3.2], theta_td = the
symmetric angle +- 0.15, alpha in [-1, 1]).  ``MDSLIP_ODE_SAMPLES=<factor>`` scales the
sample counts (default 1: about 1,300 apex-map comparisons; the scalar TD-SLIP map costs
~20 ms each).
"""
import math
import os
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mdslip_core import MDSLIP, SLIP, TDSLIP, Apex, Failure, PolarState
from mdslip_core.engine.ode import batch_stance, stance

SCALE = float(os.environ.get("MDSLIP_ODE_SAMPLES", "1"))
N_SLIP = int(1000 * SCALE)
N_TD = int(250 * SCALE)


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


# --------------------------------------------------------------------------- flight (exact)
def touchdown(z, ydot, theta):
    """Flat-ground descent with the leg held at theta: polar touchdown (r = 1) or None."""
    s, c = math.sin(theta), math.cos(theta)
    gap = z - c
    if gap < 0.0:
        return None
    zd = -math.sqrt(2.0 * gap)
    return -ydot * s + zd * c, -ydot * c - zd * s  # rdot, thetadot


def touchdowns(z, ydot, theta):
    """:func:`touchdown` on arrays (every apex above its toe): (rdot, thetadot)."""
    s, co = np.sin(theta), np.cos(theta)
    zd = -np.sqrt(2.0 * (z - co))
    return -ydot * s + zd * co, -ydot * co - zd * s


def ascent(r, th, rd, thd):
    """Liftoff (toe at y = 0 on flat ground) -> next apex (z, ydot), or None if no flight."""
    s, c = math.sin(th), math.cos(th)
    yd, zd = -rd * s - r * c * thd, rd * c - r * s * thd
    if yd < 0.0 or zd <= 0.0:
        return None
    return r * c + 0.5 * zd * zd, yd


def paper_box(n, seed, td):
    rng = np.random.default_rng(seed)
    k = rng.uniform(15.0, 100.0, n)
    c = rng.uniform(0.0, 2.0, n)
    z = rng.uniform(1.01, 2.0, n)
    yd = rng.uniform(0.032, 3.2, n)
    sym = np.array([MDSLIP(k[i], c[i]).symmetric_theta_td(Apex(z[i], yd[i]), n_scan=40)
                    for i in range(n)])
    sym = np.where(np.isfinite(sym), sym, rng.uniform(0.05, 0.6, n))
    th = sym + rng.uniform(-0.15, 0.15, n)
    alpha = rng.uniform(-1.0, 1.0, n) if td else np.zeros(n)
    return k, c, z, yd, th, alpha


def compare_with_apex_map(n, seed, td):
    """Kernel + exact flight vs ``model.apex_map_reference`` hopper by hopper.

    Returns (errors (m, 11) on the hoppers both call successful, success indices, kernel batch,
    inputs) after asserting equal failure codes everywhere."""
    k, c, z, yd, th, alpha = paper_box(n, seed, td)
    tds = [touchdown(z[i], yd[i], th[i]) for i in range(n)]
    rd = np.array([t[0] if t else -1.0 for t in tds])
    thd = np.array([t[1] if t else -1.0 for t in tds])
    b = batch_stance(th, rd, thd, k, c, alpha)
    errs, ok = [], []
    for i in range(n):
        model = TDSLIP(k[i], c[i]) if td else SLIP(k[i], c[i])
        ctrl = {"alpha": alpha[i]} if td else {}
        res = model.apex_map_reference(Apex(z[i], yd[i]), th[i], **ctrl)
        if tds[i] is None:
            assert res.failure == Failure.APEX_BELOW_TOUCHDOWN
            continue
        assert res.touchdown.rdot == rd[i] and res.touchdown.thetadot == thd[i]
        assert int(res.failure) == int(b.map_failure[i]), (i, res.failure, b.map_failure[i])
        if res.failure:
            continue
        lo = res.liftoff
        mine = (b.r[i], b.theta[i], b.rdot[i], b.thetadot[i], b.t_lo[i], b.hip[i],
                b.damping[i], b.positive[i], b.unload[i])
        ref = (lo.r, lo.theta, lo.rdot, lo.thetadot, res.t_stance, res.work["hip"],
               res.work["damping"], res.work["positive"], res.work["unload"])
        apex = ascent(b.r[i], b.theta[i], b.rdot[i], b.thetadot[i])
        assert res.work["leg"] == 0.0 and apex is not None
        errs.append([abs(a - r) for a, r in zip(mine, ref, strict=True)]
                    + [abs(apex[0] - res.apex.z), abs(apex[1] - res.apex.ydot)])
        ok.append(i)
    return np.array(errs), np.array(ok), b, (k, c, z, yd, th, alpha, rd, thd)


# --------------------------------------------------------------------------- reference
def tight_stance(k, c, x0, tau0=0.0, t_f=math.inf):
    """Independent tight solution (scipy DOP853 at its rtol floor, integration split at
    the ramp end t_f so no step straddles the kink): (t_lo, liftoff state)."""
    def rhs(on):
        def f(t, x):
            r, th, rd, thd = x
            tau = tau0 * (1.0 - t / t_f) if on else 0.0
            return [rd, thd, r * thd * thd + k * (1.0 - r) - math.cos(th) - c * rd,
                    (math.sin(th) - 2.0 * rd * thd) / r + tau / (r * r)]
        return f

    def lift(t, x):
        return k * (1.0 - x[0]) - c * x[2]

    lift.terminal, lift.direction = True, -1
    t0, y0 = 0.0, list(x0)
    segments = [(t_f, True), (20.0, False)] if tau0 != 0.0 else [(20.0, False)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "rtol too small": scipy uses its floor 100 eps
        for t1, on in segments:
            sol = solve_ivp(rhs(on), (t0, t1), y0, method="DOP853", rtol=1e-14, atol=1e-16,
                            events=lift)
            if sol.t_events[0].size:
                return float(sol.t_events[0][0]), sol.y_events[0][0]
            t0, y0 = sol.t[-1], sol.y[:, -1]
    raise AssertionError("no liftoff in the reference")


# --------------------------------------------------------------------------- agreement
def test_slip_matches_scalar_apex_map():
    """Passive SLIP (c in [0, 2]): same failure codes; liftoff state, stance time, work
    terms and next apex to 1e-9 -- in fact to 1e-11: the kernel takes the scalar model's
    steps, so they differ by rounding only (max 1.2e-14 over 4,000 touchdowns)."""
    err, ok, b, _ = compare_with_apex_map(N_SLIP, 1, td=False)
    assert ok.size > 0.8 * N_SLIP
    assert np.all(np.isnan(b.t_f[ok])) and np.all(b.iterations[ok] == 0)
    assert err.max() < 1e-11, err.max(axis=0)
    assert np.median(err.max(axis=1)) < 1e-13


def test_tdslip_matches_scalar_apex_map_and_kernel_is_the_accurate_side():
    """TD-SLIP (alpha in [-1, 1]): same failure codes; r, theta, rdot, t_lo to 1e-9.

    theta' (and the hip work, the apex speed) differ by up to a few 1e-9: the scalar
    model's DOP853 steps straddle the ramp end t_f ~ t_lo, where tau' jumps; the kernel
    ends a step at t_f.  The largest disagreements are settled by an independent tight
    solution at the kernel's own t_f: the kernel is within 1e-11 of it, and its t_f is
    consistent (T_lo(t_f) = t_f) to 1e-11."""
    err, ok, b, inp = compare_with_apex_map(N_TD, 2, td=True)
    k, c, _, _, th, alpha, rd, thd = inp
    assert ok.size > 0.8 * N_TD
    assert np.all(b.iterations[ok] >= 1) and np.all(b.iterations[ok] <= 60)
    assert err[:, [0, 1, 2, 4, 6, 8]].max() < 1e-9, err.max(axis=0)
    assert err.max() < 2e-8, err.max(axis=0)
    assert np.median(err.max(axis=1)) < 1e-11
    for j in np.argsort(err.max(axis=1))[-4:]:
        i = ok[j]
        t_ref, x_ref = tight_stance(k[i], c[i], (1.0, th[i], rd[i], thd[i]), b.tau0[i],
                                    b.t_f[i])
        mine = np.array([b.r[i], b.theta[i], b.rdot[i], b.thetadot[i]])
        assert abs(t_ref - b.t_f[i]) < 1e-11
        assert abs(t_ref - b.t_lo[i]) < 1e-11
        assert np.abs(mine - x_ref).max() < 1e-11, (i, err[j].max(), mine - x_ref)


def test_liftoff_event_located_to_1e13_against_tight_reference():
    """Passive stances: liftoff time and state within 1e-12 of an independent tight
    solution (rtol 2.2e-14), leg force at the returned liftoff state ~0."""
    rng = np.random.default_rng(4)
    n = 40
    k, c = rng.uniform(15.0, 100.0, n), rng.uniform(0.0, 2.0, n)
    th, rd, thd = rng.uniform(0.1, 0.5, n), rng.uniform(-3.0, -0.3, n), rng.uniform(-4, -0.5, n)
    b = batch_stance(th, rd, thd, k, c)
    assert np.all(b.failure == 0)
    force = k * (1.0 - b.r) - c * b.rdot
    assert np.abs(force).max() < 1e-12 * k.max()
    for i in range(n):
        t_ref, x_ref = tight_stance(k[i], c[i], (1.0, th[i], rd[i], thd[i]))
        assert abs(b.t_lo[i] - t_ref) < 1e-12
        assert np.abs(b.liftoff[i] - x_ref).max() < 1e-11


# --------------------------------------------------------------------------- failure codes
def wide_box(n, seed):
    """Touchdown states well outside the gaits: every stance failure code occurs."""
    rng = np.random.default_rng(seed)
    k = rng.choice([1.5, 4.0, 20.0, 60.0], n)
    c = rng.choice([0.0, 0.5, 3.0, 12.0], n)
    th = rng.uniform(-1.4, 1.4, n)
    rd = rng.uniform(-7.0, 0.6, n)
    thd = np.where(rng.random(n) < 0.08, 0.0, rng.uniform(-6.0, 6.0, n))
    alpha = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(-2.0, 2.0, n))
    # a soft leg hit radially: it collapses (r = 0, BODY_HIT_GROUND), nearly radially too
    extra = np.array([[1.5, 0.0, 0.0, -7.0, 0.0, 0.0], [1.5, 0.2, 0.01, -7.0, 0.0, 0.0],
                      [4.0, 0.0, -0.02, -9.0, 0.01, 0.0], [4.0, 0.0, 0.02, -9.0, -0.01, 0.5]])
    k, c, th, rd, thd, alpha = (np.r_[v, e] for v, e in zip((k, c, th, rd, thd, alpha), extra.T,
                                                          strict=True))
    return k, c, th, rd, thd, alpha


def test_failure_codes_match_scalar_stance_everywhere():
    """Outside the gaits (every code: NO_FLIGHT, LEG_HORIZONTAL, BODY_HIT_GROUND,
    NO_LIFTOFF, INVALID_CONTROL, and TD-SLIP's NO_LIFTOFF for a leg that does not
    compress), ``TDSLIP(k, c).stance`` and the kernel give the same code, except where
    the scalar secant finds no root and the kernel's Newton a far one (one such draw)."""
    k, c, th, rd, thd, alpha = wide_box(int(160 * SCALE), 9)
    b = batch_stance(th, rd, thd, k, c, alpha)
    seen = set()
    far = 0
    for i in range(th.size):
        model, td = TDSLIP(k[i], c[i]), PolarState(1.0, th[i], rd[i], thd[i])
        out = model.stance(td, alpha=alpha[i])
        if out.failure == Failure.NO_LIFTOFF and b.failure[i] == 0:
            far += _secant_misses_a_root(model, td, alpha[i], b.t_f[i])
            continue
        assert int(out.failure) == int(b.failure[i]), (i, out.failure, b.failure[i])
        seen.add(int(out.failure))
        if not out.failure:
            assert abs(out.t_lo - b.t_lo[i]) < 1e-8
    assert {0, 2, 3, 5, 6, 7} <= seen, seen
    assert far <= 1, far


def _secant_misses_a_root(model, td, alpha, t_f):
    """The one documented kind of code mismatch: no root of g near the secant's start
    (it wanders its 60 rounds, NO_LIFTOFF), Newton reaches a far one.  Asserts that the
    engine's t_f is a genuine root for the scalar integrator and the secant never got
    near it; returns 1."""
    tau0 = alpha / td.thetadot
    assert abs(model._g(td, tau0, t_f)) < 1e-8
    seen = []
    g = model._g
    model._g = lambda td_, tau0_, x: seen.append(x) or g(td_, tau0_, x)
    assert model._consistent_tf(td, tau0) is None
    assert len(seen) == model.max_iter + 1 and min(abs(np.array(seen) - t_f)) > 0.1
    return 1


def test_leg_lifting_at_once_gives_no_liftoff_in_both():
    """c = 0 and a fast swing: the passive leg force is 0 at touchdown and negative
    right after, so the passive liftoff time is 0.  TD-SLIP's secant would start at
    t_f = 0: the scalar model refuses that start (NO_LIFTOFF; it used to divide by it,
    issue 12); the kernel's ramp gives nan there, and a nan step ends the integration
    with NO_LIFTOFF, promptly."""
    td = PolarState(1.0, -0.7606285050643418, -0.15099204931226762, 5.301065476196353)
    passive = SLIP(4.0, 0.0).stance(td)
    assert passive.failure == Failure.NONE and passive.t_lo == 0.0
    assert TDSLIP(4.0, 0.0).stance(td, alpha=-1.611871380146726).failure == Failure.NO_LIFTOFF
    s = stance(td.theta, td.rdot, td.thetadot, k=4.0, c=0.0)
    assert s.failure == Failure.NONE and s.t_lo == 0.0
    s = stance(td.theta, td.rdot, td.thetadot, k=4.0, c=0.0, alpha=-1.611871380146726)
    assert s.failure == Failure.NO_LIFTOFF and s.steps < 100


def test_stance_horizon_gives_no_liftoff():
    """A stance longer than the horizon is NO_LIFTOFF, as the scalar model with the same
    ``stance_horizon``."""
    model = SLIP(36.0, 0.5)
    model.stance_horizon = 0.2
    td = PolarState(1.0, 0.3, -1.2, -2.0)
    assert model.stance(td).failure == Failure.NO_LIFTOFF
    assert stance(0.3, -1.2, -2.0, k=36.0, c=0.5, horizon=0.2).failure == Failure.NO_LIFTOFF
    assert stance(0.3, -1.2, -2.0, k=36.0, c=0.5).failure == Failure.NONE


def test_map_failure_adds_the_liftoff_checks_of_apex_map():
    """FORWARD_REVERSAL (y' < 0) and NO_FLIGHT (z' <= 0) at liftoff are the apex map's,
    on top of a successful stance."""
    found = {}
    rng = np.random.default_rng(3)
    for _ in range(400):
        k, c = rng.uniform(10.0, 40.0), rng.uniform(0.0, 3.0)
        z, yd, th = rng.uniform(1.0, 1.4), rng.uniform(0.0, 0.6), rng.uniform(0.2, 0.9)
        tdv = touchdown(z, yd, th)
        if tdv is None:
            continue
        s = stance(th, tdv[0], tdv[1], k=k, c=c)
        if s.failure == 0 and s.map_failure in (4, 6) and s.map_failure not in found:
            found[s.map_failure] = (k, c, z, yd, th, s)
    assert set(found) == {4, 6}
    for code, (k, c, z, yd, th, s) in found.items():
        assert SLIP(k, c).apex_map_reference(Apex(z, yd), th).failure == code
        assert math.isfinite(s.t_lo) and ascent(s.r, s.theta, s.rdot, s.thetadot) is None


# --------------------------------------------------------------------------- scalar == batch
def test_scalar_equals_batch_bit_for_bit():
    """Every field of every hopper, successes and failures, one and several threads."""
    k, c, th, rd, thd, alpha = wide_box(56, 11)
    k2, c2, z, yd, th2, al2 = paper_box(40, 12, td=True)
    rd2, thd2 = touchdowns(z, yd, th2)
    k, c, alpha = np.r_[k, k2], np.r_[c, c2], np.r_[alpha, al2]
    th, rd, thd = np.r_[th, th2], np.r_[rd, rd2], np.r_[thd, thd2]
    b = batch_stance(th, rd, thd, k, c, alpha)
    b1 = batch_stance(th, rd, thd, k, c, alpha, threads=1)
    names = list(b.__dataclass_fields__)
    assert len(set(b.failure.tolist())) >= 4
    for name in names:
        assert np.array_equal(bits(getattr(b, name)), bits(getattr(b1, name))), name
    for i in range(th.size):
        one = stance(th[i], rd[i], thd[i], k=k[i], c=c[i], alpha=alpha[i])
        for name in names:
            assert bits(getattr(one, name)) == bits(getattr(b, name)[i]), (i, name)
    g = batch_stance(th.reshape(10, 10), rd.reshape(10, 10), thd.reshape(10, 10),
                     k.reshape(10, 10), c.reshape(10, 10), alpha.reshape(10, 10))
    assert g.r.shape == (10, 10) and np.array_equal(bits(g.r.ravel()), bits(b.r))


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize("kwargs, match", [
    ({"k": 0.0}, r"k must be finite and > 0"),
    ({"k": -3.0}, r"k must be finite and > 0"),
    ({"c": -0.1}, r"c must be finite and >= 0"),
    ({"c": math.nan}, r"c must be finite"),
    ({"theta": 1.6}, r"theta must be finite and in \[-1.57"),
    ({"rdot": math.inf}, r"rdot must be finite"),
    ({"thetadot": "x"}, r"thetadot must be real"),
    ({"alpha": True}, r"alpha must be real"),
    ({"r": 0.0}, r"r must be finite and > 0"),
    ({"horizon": 0.0}, r"horizon must be finite and in \(0, inf\)"),
    ({"rtol": 1e-16}, r"rtol must be finite and in \[2.2"),
    ({"atol": 0.0}, r"atol must be finite and in \(0, inf\)"),
    ({"tf_tol": -1.0}, r"tf_tol must be"),
    ({"max_iter": 0}, r"max_iter must be an integer in \[1, 100000\]"),
    ({"max_iter": 2.5}, r"max_iter must be an integer"),
])
def test_invalid_inputs_name_field_and_range(kwargs, match):
    args = {"theta": 0.3, "rdot": -1.0, "thetadot": -2.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        stance(**args)
    with pytest.raises(ValueError, match=match):
        batch_stance(**args)


def test_batch_validation_names_index_shapes_and_threads():
    with pytest.raises(ValueError, match=r"c must be finite and >= 0 \(valid: \[0, 1000\]\), "
                                         r"got -1.0 \(at index \[2\]\)"):
        batch_stance(np.full(3, 0.3), -1.0, -2.0, c=np.array([0.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="do not broadcast"):
        batch_stance(np.full(3, 0.3), np.full(2, -1.0), -2.0)
    with pytest.raises(ValueError, match="threads must be an integer"):
        batch_stance(0.3, -1.0, -2.0, threads=0)
    with pytest.raises(ValueError, match="use batch_stance"):
        stance(np.full(2, 0.3), -1.0, -2.0)
