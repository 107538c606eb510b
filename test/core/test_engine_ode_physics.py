"""Physics invariants of the compiled SLIP / TD-SLIP stance (mdslip_core.engine.ode):
energy conserved without damping and balanced with it, the TD-SLIP torque zero at
liftoff, alpha = 0 the passive SLIP bit for bit, the states-only integration."""

import numpy as np

from mdslip_core.engine.ode import batch_stance, stance

from .test_engine_ode import ascent, bits, paper_box, touchdowns, wide_box


# --------------------------------------------------------------------------- physics
def test_conservative_slip_conserves_energy():
    """c = 0, alpha = 0: the liftoff leg is at rest length and the mechanical energy
    (rd^2 + r^2 th'^2)/2 + k (1 - r)^2 / 2 + r cos th equals the touchdown one to 1e-10."""
    rng = np.random.default_rng(5)
    n = 400
    k = rng.uniform(15.0, 100.0, n)
    th, rd, thd = rng.uniform(0.05, 0.6, n), rng.uniform(-4.0, -0.1, n), rng.uniform(-5, -0.2, n)
    b = batch_stance(th, rd, thd, k, 0.0)
    ok = b.failure == 0
    assert ok.mean() > 0.9

    def energy(r, t, r_, t_):
        return 0.5 * (r_ * r_ + r * r * t_ * t_) + 0.5 * k * (1.0 - r) ** 2 + r * np.cos(t)

    e0 = energy(1.0, th, rd, thd)
    e1 = energy(b.r, b.theta, b.rdot, b.thetadot)
    assert np.abs(e1 - e0)[ok].max() < 1e-10
    assert np.abs(b.r - 1.0)[ok].max() < 1e-13
    assert np.all(b.damping[ok] == 0.0) and np.all(b.hip[ok] == 0.0)


def test_energy_balance_with_damping_and_hip_torque():
    """E_lo (with the spring energy still stored = unload) = E_td + hip - damping, 1e-10."""
    k, c, z, yd, th, alpha = paper_box(300, 6, td=True)
    rd, thd = touchdowns(z, yd, th)
    co = np.cos(th)
    b = batch_stance(th, rd, thd, k, c, alpha)
    ok = b.failure == 0
    assert ok.mean() > 0.8
    e_td = 0.5 * (rd * rd + thd * thd) + co
    e_lo = 0.5 * (b.rdot**2 + (b.r * b.thetadot) ** 2) + 0.5 * k * (1 - b.r) ** 2 \
        + b.r * np.cos(b.theta)
    assert np.abs(e_lo - (e_td + b.hip - b.damping))[ok].max() < 1e-10
    assert np.abs(0.5 * k * (1 - b.r) ** 2 - b.unload)[ok].max() < 1e-12
    assert np.all(b.damping[ok] >= 0.0) and np.all(b.positive[ok] >= np.maximum(b.hip[ok], 0))
    # z + ydot^2/2 of the next apex = E_td + hip - damping - unload (paper: energy at apex)
    i = np.flatnonzero(ok & (b.map_failure == 0))
    apex = np.array([ascent(b.r[j], b.theta[j], b.rdot[j], b.thetadot[j]) for j in i])
    e_apex = apex[:, 0] + 0.5 * apex[:, 1] ** 2
    assert np.abs(e_apex - (e_td + b.hip - b.damping - b.unload)[i]).max() < 1e-10


def test_tdslip_torque_is_zero_at_liftoff():
    """The consistent ramp ends at liftoff: |t_f - t_lo| < 1e-12, so tau(t_lo) = 0 to
    1e-10 relative to the ramp height tau0 = alpha / th'_td (which reaches ~1e2 for slow
    touchdowns, th'_td ~ 1e-2: the secant's 1e-12 is on t_f, as in the scalar model)."""
    k, c, z, yd, th, alpha = paper_box(300, 7, td=True)
    rd, thd = touchdowns(z, yd, th)
    b = batch_stance(th, rd, thd, k, c, alpha)
    ok = b.failure == 0
    assert ok.mean() > 0.8
    assert np.array_equal(b.tau0, alpha / thd)  # eq 10: tau0 = alpha / th'_td
    assert np.abs(b.t_f - b.t_lo)[ok].max() < 1e-12
    tau_lo = b.tau0 * (1.0 - b.t_lo / b.t_f)
    assert np.abs(tau_lo / np.maximum(1.0, np.abs(b.tau0)))[ok].max() < 1e-10
    # the ramp does work: tau th' = alpha (th' / th'_td) (1 - t/t_f), so the hip work has
    # alpha's sign where th' keeps its touchdown sign (slow hops can swing back)
    big = ok & (np.abs(alpha) > 0.1) & (np.sign(b.thetadot) == np.sign(thd))
    assert big.sum() > 100 and np.all(np.sign(b.hip[big]) == np.sign(alpha[big]))


def test_alpha_zero_is_passive_slip_bit_for_bit():
    k, c, th, rd, thd, _ = wide_box(100, 10)
    a = batch_stance(th, rd, thd, k, c, 0.0)
    p = [stance(th[i], rd[i], thd[i], k=k[i], c=c[i]) for i in range(10)]
    assert all(bits(a.t_lo[i]) == bits(p[i].t_lo) for i in range(10))
    assert np.all(a.iterations == 0) and np.all(np.isnan(a.t_f))


def test_work_false_integrates_states_only():
    """work=False: same outcome to the tolerance, work integrals nan, unload kept."""
    k, c, z, yd, th, alpha = paper_box(60, 8, td=True)
    rd, thd = touchdowns(z, yd, th)
    a = batch_stance(th, rd, thd, k, c, alpha)
    w = batch_stance(th, rd, thd, k, c, alpha, work=False)
    assert np.array_equal(a.failure, w.failure)
    ok = a.ok
    assert np.abs(a.liftoff - w.liftoff)[ok].max() < 1e-9
    assert np.all(np.isnan(w.hip[ok])) and np.all(np.isfinite(w.unload[ok]))
