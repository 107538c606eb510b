"""Internals of the compiled stance (mdslip_core.engine.ode_stance / slip_stance): the
variational equation behind TD-SLIP's Newton on t_f, its rounds and the secant fallback,
the recorded step tape and the skipped zero work terms, bit for bit."""
import math

import numpy as np
import pytest

from mdslip_core import TDSLIP, Failure, PolarState
from mdslip_core.engine.ode import batch_stance, stance

from .test_engine_ode import bits, paper_box, touchdown


# --------------------------------------------------------------------------- Newton on t_f
def _lo(td, k, c, tau0, t_f, rtol=1e-12, atol=1e-13, sens=True):
    """Liftoff (t_lo, state (4,), sensitivity s(t_lo) (4,), dT/dt_f) of ``integrate``."""
    from mdslip_core.engine import slip_stance as o
    from mdslip_core.engine.dop853 import W_ROWS

    W, res = np.empty((W_ROWS, o.NMAX)), np.full(o.NMAX, np.nan)
    n = o.NSTATE
    t_lo, dT, _ = o._t_lo(k, c, *td, tau0, t_f, 20.0, rtol, atol, n, 2 * n if sens else n,
                          W, res, np.empty((0, o.TAPE_ROWS, n)))
    return t_lo, res[:n].copy(), res[n:2 * n].copy(), dT


@pytest.mark.parametrize("td, k, c, tau0", [
    ((1.0, 0.3, -1.5, -2.5), 36.0, 0.96, -0.8),   # a gait-like stance, ramp ends at liftoff
    ((1.0, -0.2, -0.9, -3.1), 20.0, 0.3, 1.2),    # forward torque, soft leg
    ((1.0, 0.5, -2.0, -1.0), 60.0, 0.0, -2.0),    # c = 0, large ramp
])
def test_variational_equation_matches_finite_differences(td, k, c, tau0):
    """The sensitivity s = dx/dt_f (stance_rhs: s' = J s + df/dt_f) and the liftoff
    time's derivative dT/dt_f = -(k s_r + c s_r') / (k r' + c r'') equal central
    differences of the integrated stance in t_f (step 1e-5, to ~1e-7): d x(T)/dt_f =
    s(T) + x'(T) dT/dt_f.  Checked with the ramp ending before, at and after liftoff."""
    t_lo0, *_ = _lo(td, k, c, 0.0, math.inf, sens=False)
    for t_f in (0.8 * t_lo0, t_lo0, 1.3 * t_lo0):
        t_lo, x, s, dT = _lo(td, k, c, tau0, t_f)
        h = 1e-5
        tp, xp, _, _ = _lo(td, k, c, tau0, t_f + h, sens=False)
        tm, xm, _, _ = _lo(td, k, c, tau0, t_f - h, sens=False)
        assert abs(dT - (tp - tm) / (2 * h)) < 1e-7 * max(1.0, abs(dT)), (t_f, dT)
        r, th, rd, thd = x
        tau = tau0 * (1 - t_lo / t_f) if t_lo <= t_f else 0.0
        f = np.array([rd, thd, r * thd ** 2 + k * (1 - r) - math.cos(th) - c * rd,
                      (math.sin(th) - 2 * rd * thd) / r + tau / r ** 2])
        np.testing.assert_allclose(s + f * dT, (xp - xm) / (2 * h), rtol=0, atol=1e-6)
        # and the sensitivity leaves the states' bits alone
        assert bits(_lo(td, k, c, tau0, t_f, sens=False)[1]).tolist() == bits(x).tolist()


def test_newton_rounds_and_cost_on_paper_box_stances():
    """Newton on t_f: few rounds on the paper box's stances, and fewer integrator steps
    than the secant it replaced took (5-6 full-accuracy integrations of ~20 steps: a mean
    over 100 steps per stance); the returned run is consistent to tf_tol."""
    k, c, z, yd, th, alpha = paper_box(200, 4, td=True)
    tds = [touchdown(z[i], yd[i], th[i]) or (-1.0, -1.0) for i in range(z.size)]
    rd, thd = np.array(tds).T
    b = batch_stance(th, rd, thd, k, c, alpha)
    ok = (b.failure == 0) & (alpha != 0)
    assert ok.sum() > 100
    assert b.iterations[ok].max() <= 8, np.bincount(b.iterations[ok])
    assert np.abs(b.t_f - b.t_lo)[ok].max() < 1e-12
    assert b.steps[ok].mean() < 80, b.steps[ok].mean()


def _run(td, k, c, tau0, t_f, n, m, ts=None, tape_steps=0):
    """``integrate`` from ``td``: (failure, t, steps, event state (m,), samples, tape)."""
    from mdslip_core.engine import ode_stance as o
    from mdslip_core.engine.dop853 import W_ROWS
    from mdslip_core.engine.stance_rhs import NMAX

    ts = np.empty(0) if ts is None else ts
    xs = np.full((ts.size, 4), np.nan)
    tape = np.empty((tape_steps, o.TAPE_ROWS, o.NSTATE))
    W, res = np.empty((W_ROWS, NMAX)), np.full(NMAX, np.nan)
    f, t, st = o.integrate(k, c, *td, tau0, t_f, 20.0, 1e-12, 1e-13, n, m, W, res, ts, xs,
                           tape)
    return f, t, st, res[:m].copy(), xs, tape


@pytest.mark.parametrize("c, tau0", [(0.0, 0.0), (0.7, 0.0), (0.96, -0.8)])
def test_recorded_steps_give_the_rerun_samples_bit_for_bit(c, tau0):
    """The body-clearance samples from the tape (``sample_tape``) equal those of a second
    integration sampling its dense output (what the kernel did before), bit for bit."""
    from mdslip_core.engine.ode_stance import TAPE_STEPS, sample_tape

    td, k = (1.0, 0.3, -1.5, -2.5), 36.0
    t_f = 0.4 if tau0 else math.inf
    f, t_lo, steps, _, _, tape = _run(td, k, c, tau0, t_f, 7, 7, tape_steps=TAPE_STEPS)
    assert f == 0 and 5 < steps < TAPE_STEPS
    ts = np.linspace(0.0, t_lo, 129)
    rerun = _run(td, k, c, tau0, t_f, 7, 7, ts=ts)[4]
    xs = np.full((129, 4), np.nan)
    assert sample_tape(tape, k, c, tau0, t_f, ts, xs)
    assert bits(xs).tolist() == bits(rerun).tolist()
    assert not sample_tape(tape[:steps // 2].copy(), k, c, tau0, t_f, ts, xs)  # ends first


def test_conservative_passive_stance_skips_the_zero_work_terms_bit_for_bit():
    """c = 0, no torque: integrating the 4 states with the 7-component error norm (m = 4,
    n = 7) takes the same steps and gives the same bits as all 7 components."""
    for td in ((1.0, 0.3, -1.5, -2.5), (1.0, -0.4, -0.3, -4.0), (1.0, 0.1, -3.0, -0.5)):
        a = _run(td, 36.0, 0.0, 0.0, math.inf, 7, 7)
        b = _run(td, 36.0, 0.0, 0.0, math.inf, 7, 4)
        assert a[:3] == b[:3]
        assert bits(a[3][:4]).tolist() == bits(b[3]).tolist()
        assert np.all(a[3][4:] == 0.0)


@pytest.mark.parametrize("k, td, alpha", [
    (20.0, (1.0, -1.285666726815914, -1.4686502342122862, 0.32554794029878753),
     0.8736880186753826),
    (60.0, (1.0, 0.1920967680341421, -1.44257438595859, 0.3546444649394127),
     -0.7023287051349385),
])
def test_where_newton_fails_the_secant_gives_the_scalar_outcome(k, td, alpha):
    """c = 12: T_lo(t_f) is far from monotone and Newton steps to t_f <= 0 or cycles;
    the scalar secant converges.  The kernel then runs the secant too: same outcome (these
    were NO_LIFTOFF before the fallback)."""
    ref = TDSLIP(k, 12.0).stance(PolarState(*td), alpha=alpha)
    s = stance(td[1], td[2], td[3], k=k, c=12.0, alpha=alpha)
    assert ref.failure == Failure.NONE and s.failure == 0
    assert abs(s.t_lo - ref.t_lo) < 1e-9 and abs(s.t_f - s.t_lo) < 1e-12
