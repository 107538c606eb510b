"""Vectorised SLIP / TD-SLIP stance (eqs 5-6, 10): fixed-step DOP853 with refined events.

Every hopper is advanced with the 12-stage, 8th-order Dormand-Prince tableau of
:class:`scipy.integrate.DOP853` at its own fixed step ``h = STEP / rate``, ``rate =
max(sqrt(k), 1.5 max(|th'_td|, sqrt|tau0|) / r_min^2)`` (spring, swing and torque
time scales, the swing at the expected deepest compression r_min);
cos th and sin th ride along as states.  After each step the three terminal events
of :func:`mdslip_core.models.slip.integrate_stance` are tested for a downward sign change
(as ``solve_ivp`` does): leg force ``k(1 - r) - c r'`` (liftoff), ``cos th`` (leg
horizontal) and ``r`` (collapse).
A crossing is located by Newton on the length ``s`` of a genuine DOP853 step from
the step start (so the event state has the integrator's own accuracy), started
from a cubic Hermite estimate; the earliest event wins.

TD-SLIP's self-consistent ramp end ``t_f = T_lo(t_f)`` is the scalar model's secant
iteration run on arrays (same start, same update, same stopping rules).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import DOP853

from mdslip_core.batch.roots import hermite_root, illinois
from mdslip_core.models.slip import TDSLIP
from mdslip_core.state import Failure, PolarState

STEP = 0.3  #: fixed step x rate (0.4 already gives ~7e-8 against the scalar map)
_A, _B, _C = DOP853.A, DOP853.B, DOP853.C


# Stage storage order: K1, K2, K0, K3, ..., K11.  Every DOP853 row then uses one
# contiguous slice of stored stages (zeros of the tableau inside it cost a few flops),
# so each stage combination is a single einsum (numpy's own single-threaded loop;
# OpenBLAS ``@`` goes multi-threaded for these shapes and costs ~10x more CPU on a
# shared 2-core machine).
_ORDER = np.array([1, 2, 0] + list(range(3, _B.size)))  #: stage held at each stored row
_POS = np.argsort(_ORDER)  #: stored row of each stage
_A_PERM = _A[:, _ORDER] * (_ORDER[None, :] < np.arange(_B.size)[:, None])
_B_PERM = _B[_ORDER]


def _slice(coefs):
    nz = np.flatnonzero(coefs)
    return (int(nz[0]), int(nz[-1]) + 1) if nz.size else (0, 0)


_A_SLICE = [_slice(row) for row in _A_PERM]
_B_SLICE = _slice(_B_PERM)
TAIL_ITER, TAIL_SIZE = 12, 8  #: after this many secant rounds, <= this many go scalar
EVENT_TOL = 1e-6  #: last Newton step on an event time; error after it ~ (w/2) 1e-12
LIFTOFF, HORIZONTAL, COLLAPSE = 0, 1, 2
COS, SIN, NSTATE = 4, 5, 6  #: state rows: r, th, r', th', cos th, sin th
HIP, DAMP, POS = 6, 7, 8  #: optional rows: hip work, damping loss, positive work


def initial_state(x0, work):
    """Full integration state from the touchdown polar state x0 (4, n)."""
    x = np.zeros((NSTATE + 3 * bool(work), x0.shape[1]))
    x[:4] = x0
    x[COS], x[SIN] = np.cos(x0[1]), np.sin(x0[1])
    return x


class _Stance:
    """Stance ODE of N hoppers: leg stiffness ``k``, damping ``c``, torque ramps."""

    def __init__(self, k, c, tau0, t_f, work):
        self.k, self.c = k, c
        self.tau0 = tau0  # (n,) ramp heights; 0 means passive
        with np.errstate(divide="ignore"):
            self.inv_tf = 1.0 / t_f  # (n,) ramp ends (inf: never)
        self.passive = not np.any(tau0)
        self.work = work  # also integrate hip work, damping loss, positive work

    def torque(self, t, i):
        """TD-SLIP ramp tau0 (1 - t/t_f) for t <= t_f, else 0 (eq 10), hoppers i."""
        if self.passive:
            return 0.0
        return self.tau0[i] * np.maximum(1.0 - t * self.inv_tf[i], 0.0)

    def rhs(self, t, x, i):
        """Right-hand side for hoppers i (see :meth:`_rhs`)."""
        ramp = None if self.passive else (self.tau0[i], self.inv_tf[i])
        return self._rhs(t, x, ramp)

    def _rhs(self, t, x, ramp):
        """Time derivative of x = (r, th, r', th', cos th, sin th[, work terms]) for hoppers i.

        r'' = r th'^2 + k (1 - r) - cos th - c r',  th'' = (sin th - 2 r' th')/r + tau/r^2
        (eqs 5-6 with the hip torque of eq 10), evaluated in place.  cos th and sin th
        are carried as states ((cos th)' = -sin th th', (sin th)' = cos th th'): a
        numpy cos costs ~25 multiplications.
        """
        r, rd, thd, cos_th, sin_th = x[0], x[2], x[3], x[COS], x[SIN]
        out = np.empty_like(x)
        out[0], out[1] = rd, thd
        rdd, thdd = out[2], out[3]
        tmp = np.empty_like(r)
        np.multiply(thd, thd, out=rdd)
        rdd -= self.k
        rdd *= r
        rdd += self.k
        rdd -= cos_th
        rdd -= np.multiply(rd, self.c, out=tmp)
        np.multiply(rd, thd, out=thdd)
        thdd *= -2.0
        thdd += sin_th
        thdd /= r
        np.multiply(sin_th, thd, out=out[COS])
        out[COS] *= -1.0
        np.multiply(cos_th, thd, out=out[SIN])
        if ramp is not None:  # tau = tau0 (1 - t/t_f)^+
            tau = ramp[0] * np.maximum(1.0 - t * ramp[1], 0.0)
            thdd += tau / (r * r)
        else:
            tau = 0.0
        if self.work:
            p = tau * thd
            out[HIP], out[DAMP], out[POS] = p, self.c * rd * rd, np.maximum(p, 0.0)
        return out

    def step(self, t, x, s, i):
        """One DOP853 step of length s (array) from (t, x) for hoppers i; (x_new, f(t, x))."""
        ramp = None if self.passive else (self.tau0[i], self.inv_tf[i])
        K = np.zeros((_B.size,) + x.shape)  # stage j stored at row _POS[j]
        K[_POS[0]] = self._rhs(t, x, ramp)
        for j in range(1, _B.size):
            a, b = _A_SLICE[j]
            xj = np.einsum("j,j...->...", _A_PERM[j, a:b], K[a:b])
            xj *= s
            xj += x
            K[_POS[j]] = self._rhs(t + _C[j] * s, xj, ramp)
        a, b = _B_SLICE
        x_new = np.einsum("j,j...->...", _B_PERM[a:b], K[a:b])
        x_new *= s
        x_new += x
        return x_new, K[_POS[0]]

    def events(self, x):
        """(3, n) event values: leg force, cos th, r."""
        return np.array([self.k * (1.0 - x[0]) - self.c * x[2], x[COS], x[0]])

    def event_rates(self, x, f):
        """(3, n) time derivatives of the event values along the flow f."""
        return np.array([-self.k * f[0] - self.c * f[2], f[COS], f[0]])


def step_sizes(k, rd, thd, tau0):
    """Per-hopper fixed step: STEP over the fastest rate of spring, swing and torque.

    The swing rate is taken at the deepest compression, r_min ~ 1 - |r'_td|/w - 1/k
    (angular momentum: th' ~ th'_td / r^2), so hard landings get finer steps.
    """
    w = math.sqrt(k)
    r_min = np.clip(1.0 - np.abs(rd) / w - 1.0 / k, 0.2, 1.0)
    swing = np.maximum(np.abs(thd), np.sqrt(np.abs(tau0))) / (r_min * r_min)
    return STEP / np.maximum(w, 1.5 * swing)


def integrate(k, c, x0, tau0, t_f, horizon, work=False, bound=True):
    """Integrate every stance from x0 (4, n) to its first event or the horizon.

    Returns ``(failure, t_event, x_event (4 or 7, n), node_lb)`` where ``node_lb`` is
    a lower bound of the body height above the toe along the stance (-inf unless
    ``bound``; only rough terrain needs it).
    """
    n = x0.shape[1]
    ode = _Stance(k, c, tau0, t_f, work)
    x = initial_state(x0, work)
    h = step_sizes(k, x0[2], x0[3], tau0)
    fail = np.full(n, int(Failure.NO_LIFTOFF))
    t_ev = np.full(n, np.nan)
    x_ev = np.full(x.shape, np.nan)
    lb = np.full(n, np.inf if bound else -np.inf)
    no_comp = x0[2] >= 0.0  # the leg would not compress: no stance (as the scalar map)
    fail[no_comp] = Failure.NO_FLIGHT
    act = np.flatnonzero(~no_comp)
    x, h = x[:, act], h[act]
    t = np.zeros(act.size)
    g = ode.events(x)
    while act.size:
        s = np.minimum(h, horizon - t)
        x_new, f = ode.step(t, x, s, act)
        g_new = ode.events(x_new)
        if bound:
            lb[act] = np.minimum(lb[act], _height_lb(ode, x, x_new, s, act))
        hit = np.any((g >= 0.0) & (g_new <= 0.0), axis=0)  # downward crossing (solve_ivp)
        if hit.any():
            hi = np.flatnonzero(hit)
            kind, s_ev, x_e = _locate(ode, t[hi], x[:, hi], x_new[:, hi], g[:, hi],
                                      g_new[:, hi], s[hi], act[hi])
            ia = act[hi]
            fail[ia] = np.where(kind == LIFTOFF, Failure.NONE,
                                np.where(kind == HORIZONTAL, Failure.LEG_HORIZONTAL,
                                         Failure.BODY_HIT_GROUND))
            t_ev[ia], x_ev[:, ia] = t[hi] + s_ev, x_e
        t = t + s
        keep = ~hit & (t < horizon)
        act, x, g, t, h = act[keep], x_new[:, keep], g_new[:, keep], t[keep], h[keep]
    return fail, t_ev, x_ev, lb


def _height_lb(ode, x, x_new, s, i):
    """Lower bound of the body height r cos th above the toe over one step.

    min >= min(end values) - M s^2/8 with M bounding the body's vertical acceleration,
    |leg force| + |tau|/r + 1, taken as twice its largest end value (conservative).
    """
    def acc(y):
        return np.abs(ode.k * (1.0 - y[0]) - ode.c * y[2]) + np.abs(ode.tau0[i]) / y[0] + 1.0

    ends = np.minimum(x[0] * x[COS], x_new[0] * x_new[COS])
    return ends - 0.25 * s * s * np.maximum(acc(x), acc(x_new))


def _locate(ode, t, x, x_new, g, g_new, s, i):
    """Earliest event inside the step of each hopper: (kind, s_event, x_event)."""
    f = ode.rhs(t, x, i)
    f_new = ode.rhs(t + s, x_new, i)
    d0, d1 = ode.event_rates(x, f), ode.event_rates(x_new, f_new)
    m = x.shape[1]
    s_best = np.full(m, np.inf)
    kind = np.zeros(m, int)
    for e in (LIFTOFF, HORIZONTAL, COLLAPSE):
        on = np.flatnonzero((g[e] >= 0.0) & (g_new[e] <= 0.0))
        if on.size == 0:
            continue
        s_e = _event_time(ode, t[on], x[:, on], g[e, on], g_new[e, on], d0[e, on],
                          d1[e, on], s[on], i[on], e)
        better = s_e < s_best[on]
        s_best[on[better]], kind[on[better]] = s_e[better], e
    x_e, _ = ode.step(t, x, s_best, i)
    return kind, s_best, x_e


def _event_time(ode, t, x, g0, g1, d0, d1, s, i, e):
    """Root in (0, s] of event e along a DOP853 step of variable length."""
    sig = np.where(g1 == 0.0, s, hermite_root(s, g0, g1, d0, d1) * s)
    act = np.flatnonzero(g1 != 0.0)
    done = g1 == 0.0
    for _ in range(8):
        if act.size == 0:
            break
        xs, _ = ode.step(t[act], x[:, act], sig[act], i[act])
        fs = ode.rhs(t[act] + sig[act], xs, i[act])
        val = ode.events(xs)[e]
        rate = ode.event_rates(xs, fs)[e]
        with np.errstate(invalid="ignore", divide="ignore"):
            new = sig[act] - val / rate
        conv = np.abs(new - sig[act]) <= EVENT_TOL
        inside = (new >= 0.0) & (new <= s[act])
        sig[act] = np.where(inside, new, sig[act])
        done[act[conv & inside]] = True
        act = act[~conv & inside]
    bad = np.flatnonzero(~done)
    if bad.size:
        def fun(sv, j):
            return ode.events(ode.step(t[bad[j]], x[:, bad[j]], sv, i[bad[j]])[0])[e]

        sig[bad] = illinois(fun, np.zeros(bad.size), s[bad], g0[bad], g1[bad],
                            ftol=1e-15 * max(ode.k, 1.0))
    return sig


def stance(model, rd, th, thd, alpha, want_work, bound=True, tf_guess=None):
    """Batch stance of a SLIP or TD-SLIP model from touchdown (r = 1, th, rd, thd).

    ``tf_guess`` (TD-SLIP, optional, nan = none) starts the t_f secant there instead
    of at the passive liftoff time.  Returns ``(failure, t_lo, liftoff (4, n), work or
    None, sample, clear_lb)`` as expected by :func:`mdslip_core.batch._stance`.
    """
    k, c, horizon = model.k, model.c, model.stance_horizon
    n = th.size
    x0 = np.array([np.ones(n), th, rd, thd])
    zero = np.zeros(n)
    guess = np.full(n, np.nan) if tf_guess is None else tf_guess
    need = ~((alpha != 0.0) & np.isfinite(guess)) if isinstance(model, TDSLIP) else \
        np.ones(n, bool)  # hoppers whose outcome or secant start is the passive stance
    res = _passive(k, c, x0, need, horizon, want_work, bound)
    tau0, t_f = zero.copy(), np.full(n, np.inf)
    if isinstance(model, TDSLIP):
        res, tau0, t_f = _tdslip(model, x0, alpha, res, want_work, bound, guess)
    fail, t_lo, x_lo, lb = res
    ok = fail == 0
    t_lo = np.where(ok, t_lo, np.nan)
    x_lo = np.where(ok, x_lo, np.nan)
    work = None
    if want_work:
        nan = np.where(ok, 0.0, np.nan)
        work = {"leg": zero + nan, "hip": x_lo[HIP] + nan, "damping": x_lo[DAMP] + nan,
                "unload": (c * x_lo[2]) ** 2 / (2.0 * k) + nan, "positive": x_lo[POS] + nan}

    def sample(i, t):
        return _resample(k, c, x0[:, i], tau0[i], t_f[i], t)

    return fail, t_lo, x_lo[:4], work, sample, lb


def _passive(k, c, x0, need, horizon, want_work, bound):
    """Passive stances of the hoppers ``need`` (others: NO_LIFTOFF placeholders)."""
    n = x0.shape[1]
    fail = np.full(n, int(Failure.NO_LIFTOFF))
    t_ev = np.full(n, np.nan)
    x_ev = np.full((NSTATE + 3 * want_work, n), np.nan)
    lb = np.full(n, np.inf if bound else -np.inf)
    i = np.flatnonzero(need)
    if i.size:
        fail[i], t_ev[i], x_ev[:, i], lb[i] = integrate(
            k, c, x0[:, i], np.zeros(i.size), np.full(i.size, np.inf), horizon, want_work, bound)
    return fail, t_ev, x_ev, lb


def _tdslip(model: TDSLIP, x0, alpha, passive, want_work, bound, guess):
    """Secant on g(t_f) = T_lo(t_f) - t_f on arrays, as ``TDSLIP._consistent_tf``.

    Starts at the passive liftoff time (pi / w if none), or at ``guess`` where finite.
    """
    k, c, horizon = model.k, model.c, model.stance_horizon
    n = x0.shape[1]
    fail, t_ev, x_ev, lb = (np.copy(v) for v in passive)
    thd = x0[3]
    tau0 = np.zeros(n)
    t_f = np.full(n, np.inf)
    invalid = (alpha != 0.0) & (thd == 0.0)
    fail[invalid] = Failure.INVALID_CONTROL
    idx = np.flatnonzero((alpha != 0.0) & ~invalid)
    if idx.size == 0:
        return (fail, t_ev, x_ev, lb), tau0, t_f
    with np.errstate(divide="ignore"):
        tau0[idx] = alpha[idx] / thd[idx]
    t_p = np.where(np.isfinite(t_ev[idx]) & (passive[0][idx] == 0), t_ev[idx], np.nan)

    def g(i, tf):  # T_lo(t_f) - t_f and the run, for hoppers idx[i]
        j = idx[i]
        r = integrate(k, c, x0[:, j], tau0[j], tf, horizon, want_work, bound)
        t_lo = np.where(r[0] == 0, r[1], np.nan)
        return t_lo - tf, r

    x0_ = np.where(np.isfinite(guess[idx]), guess[idx],
                   np.where(np.isfinite(t_p), t_p, math.pi / model.omega))
    all_i = np.arange(idx.size)
    g0, _ = g(all_i, x0_)
    x1 = np.where(np.isfinite(g0), x0_ + g0, 0.9 * x0_)
    fail[idx] = Failure.NO_LIFTOFF  # until converged
    act = all_i
    xa, ga, xb = x0_, g0, x1
    for it in range(model.max_iter):
        if act.size == 0:
            break
        if it >= TAIL_ITER and act.size <= TAIL_SIZE:  # a few slow ones: scalar model
            _scalar_tail(model, x0, alpha, idx[act], (fail, t_ev, x_ev, lb), tau0, t_f)
            break
        g1, run = g(act, xb)
        j = idx[act]
        conv = np.abs(g1) < 1e-12
        fin = np.isfinite(g1)
        jc = j[conv]
        fail[jc], t_ev[jc], lb[jc] = run[0][conv], run[1][conv], run[3][conv]
        x_ev[:, jc] = run[2][:, conv]
        t_f[jc] = xb[conv]
        with np.errstate(invalid="ignore", divide="ignore"):
            nxt = np.where(g1 != ga, xb - g1 * (xb - xa) / (g1 - ga), xb + g1)
        cont = fin & ~conv & (nxt > 0.0)
        act, xa, ga, xb = act[cont], xb[cont], g1[cont], nxt[cont]
    return (fail, t_ev, x_ev, lb), tau0, t_f


def _scalar_tail(model: TDSLIP, x0, alpha, hoppers, res, tau0, t_f):
    """Finish ``hoppers`` with the scalar TD-SLIP law (its own secant from the start).

    A vectorised secant round on one or two hoppers costs as much Python dispatch as
    on thousands; the scalar model gives exactly the scalar map's outcome instead.
    """
    fail, t_ev, x_ev, lb = res
    for h in hoppers:
        law = model.stance_law(PolarState(*(float(v) for v in x0[:, h])), float(alpha[h]))
        out = law.outcome
        fail[h], lb[h] = int(out.failure), -np.inf  # -inf: check body clearance by sampling
        tau0[h], t_f[h] = law.tau0, np.inf if law.t_f is None else law.t_f
        if out.failure:
            continue
        t_ev[h] = out.t_lo
        x_ev[:4, h] = out.liftoff.as_array()
        if x_ev.shape[0] > NSTATE:
            x_ev[HIP, h], x_ev[DAMP, h] = out.work["hip"], out.work["damping"]
            x_ev[POS, h] = out.work["positive"]


def _resample(k, c, x0, tau0, t_f, t):
    """Stance states at times t (m, n_s) by DOP853 steps of t[:, j+1] - t[:, j]."""
    ode = _Stance(k, c, tau0, t_f, False)
    i = np.arange(x0.shape[1])
    out = np.empty((4,) + t.shape)
    x = initial_state(x0, False)
    out[:, :, 0] = x[:4]
    for j in range(1, t.shape[1]):
        x, _ = ode.step(t[:, j - 1], x, t[:, j] - t[:, j - 1], i)
        out[:, :, j] = x[:4]
    return out[0], out[1], out[2], out[3]
