"""Unilateral Coulomb contact in the apex map (issue 19): mu on the map, batch and engine.

Checked against an independent integration: the body in Cartesian coordinates under the
MD-SLIP feedback law, on a ground that can only push and holds the toe only inside the
friction cone (scipy solve_ivp with terminal events), not the closed form, not the map's
sampled check."""
import math

import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, TDSLIP, Apex, Failure, paper_terrain
from mdslip_core.analysis.contact import stance_friction
from mdslip_core.batch import batch_apex_map
from mdslip_core.campaigns.common import simulate
from mdslip_core.models.mdslip import touchdown_state

from .reference import unilateral_stance

MODEL = MDSLIP(k=36.0, c=0.96)


def _cases():
    """(apex, theta_td, C0, C1): symmetric gaits and eq 43-like asymmetric ones."""
    out = []
    for z, yd in ((1.2, 1.5), (1.5, 2.0), (1.8, 0.8), (1.1, 2.6)):
        a = Apex(z, yd)
        th = MODEL.symmetric_theta_td(a)
        out.append((a, th, 0.0, 0.0))
        out.append((a, th, -0.05, -0.01))
        out.append((a, th, 0.05, 0.02))
    return out


@pytest.mark.parametrize("apex,theta,C0,C1", _cases())
def test_map_agrees_with_a_unilateral_contact_integration(apex, theta, C0, C1):
    """mu 5 % above / below the stance's friction demand: the map (engine and Python
    reference) reports TOE_SLIP exactly when the independent integration leaves the
    cone before the leg force returns to zero; a ground that would have to pull (N < 0)
    fails at every mu.  The cone is never left by N reaching 0 first (module
    models.contact: |T|/N diverges before N = 0), so no feasible stance unloads early."""
    law = MODEL.stance_law(touchdown_state(apex, theta), C0=C0, C1=C1)
    demand = stance_friction(law)
    assert MODEL.apex_map(apex, theta, C0=C0, C1=C1).ok
    mus = [0.9] if demand.tensile else [0.95 * demand.mu_max, 1.05 * demand.mu_max]
    for mu in mus:
        first, times = unilateral_stance(law, mu)
        assert first != "open"
        assert times[1] <= times[2] + 1e-9  # the cone goes before N does
        expect = Failure.TOE_SLIP if first == "slip" else Failure.NONE
        assert MODEL.apex_map(apex, theta, mu=mu, C0=C0, C1=C1).failure == expect
        assert MODEL.apex_map_reference(apex, theta, mu=mu, C0=C0, C1=C1).failure == expect
    if demand.tensile:
        assert first == "slip" and times[2] < times[0] - 1e-6  # N < 0 before liftoff


def test_passive_slip_cone_is_the_leg_angle():
    """Passive SLIP on flat ground: G = F u, so |T|/N = |tan theta| with F > 0: feasible
    iff mu >= max(|tan th_td|, |tan th_lo|) (theta sweeps monotonically)."""
    m = SLIP(k=36.0, c=0.0)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(40):
        a, th = Apex(rng.uniform(1.05, 2.0), rng.uniform(0.3, 3.0)), rng.uniform(0.1, 0.6)
        ref = m.apex_map(a, th)
        if not ref.ok:
            continue
        demand = max(abs(math.tan(th)), abs(math.tan(ref.liftoff.theta)))
        for mu in (0.98 * demand, 1.02 * demand):
            got = m.apex_map(a, th, mu=mu).failure
            assert got == (Failure.TOE_SLIP if mu < demand else Failure.NONE)
            assert m.apex_map_reference(a, th, mu=mu).failure == got
            checked += 1
    assert checked >= 40


@pytest.mark.parametrize("model,controls", [
    (MDSLIP(36.0, 0.96), {"C0": (-0.3, 0.3), "C1": (-0.1, 0.1)}),
    (SLIP(36.0, 0.5), {}),
    (TDSLIP(36.0, 0.5), {"alpha": (-0.3, 0.3)}),
])
@pytest.mark.parametrize("terrain", [None, 3, 5])
def test_engine_and_reference_give_the_same_codes_scalar_and_batch_the_same_bits(
        model, controls, terrain):
    rng = np.random.default_rng(19)
    n = 24 if model.name != "MD-SLIP" else 60
    z, yd, th = rng.uniform(1.05, 2.0, n), rng.uniform(0.3, 3.2, n), rng.uniform(0.05, 0.7, n)
    ctrl = {k: rng.uniform(*v, n) for k, v in controls.items()}
    terr = paper_terrain(terrain) if terrain else paper_terrain(1)
    for mu in (0.6, 1.0):
        b = batch_apex_map(model, z, yd, th, terrain=terr, mu=mu, **ctrl)
        for i in range(n):
            c = {k: float(v[i]) for k, v in ctrl.items()}
            s = model.apex_map(Apex(z[i], yd[i]), th[i], terrain=terr, mu=mu, **c)
            r = model.apex_map_reference(Apex(z[i], yd[i]), th[i], terrain=terr, mu=mu, **c)
            assert int(b.failure[i]) == int(s.failure) == int(r.failure), (i, mu)
            if s.ok:
                assert (b.z[i], b.ydot[i], b.y[i]) == (s.apex.z, s.apex.ydot, s.apex.y)
    assert np.any(b.failure == Failure.TOE_SLIP) or model.name == "SLIP"


def test_contact_check_changes_nothing_but_the_failure_code():
    """mu given: a stride that keeps the cone has the bits of mu=None; one that leaves it
    completed its stance under mu=None (it is ok there, or fails only a check made after
    the contact check: body clearance, the liftoff checks).  The check adds a failure,
    never moves a stride."""
    rng = np.random.default_rng(7)
    n = 300
    z, yd, th = rng.uniform(1.05, 2.0, n), rng.uniform(0.3, 3.2, n), rng.uniform(0.05, 0.7, n)
    c0, c1 = rng.uniform(-0.3, 0.3, n), rng.uniform(-0.1, 0.1, n)
    terr = paper_terrain(4)
    free = batch_apex_map(MODEL, z, yd, th, terrain=terr, C0=c0, C1=c1)
    for mu in (0.0, 0.8, 1e3):
        b = batch_apex_map(MODEL, z, yd, th, terrain=terr, mu=mu, C0=c0, C1=c1)
        slip = b.failure == Failure.TOE_SLIP
        later = [Failure.NONE, Failure.BODY_HIT_GROUND, Failure.FORWARD_REVERSAL,
                 Failure.NO_FLIGHT]
        assert np.all(np.isin(free.failure[slip], later)) and slip.any()
        same = ~slip
        assert np.array_equal(b.failure[same], free.failure[same])
        np.testing.assert_array_equal(b.z[same], free.z[same])
        np.testing.assert_array_equal(b.ydot[same], free.ydot[same])
    run_free = simulate(MODEL, terr, z, yd, np.zeros(n), th, {"C0": c0, "C1": c1}, 5)
    run_mu = simulate(MODEL, terr, z, yd, np.zeros(n), th, {"C0": c0, "C1": c1}, 5, mu=1e3)
    ok = run_mu[3] == 0
    np.testing.assert_array_equal(run_mu[0][ok], run_free[0][ok])


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf, -math.inf, 1e4])
def test_bad_mu_is_refused_with_the_range(bad):
    a = Apex(1.3, 1.0)
    calls = [lambda: MODEL.apex_map(a, 0.3, mu=bad),
             lambda: MODEL.apex_map_reference(a, 0.3, mu=bad),
             lambda: batch_apex_map(MODEL, [1.3], [1.0], [0.3], mu=bad),
             lambda: simulate(MODEL, paper_terrain(1), [1.3], [1.0], [0.0], [0.3], {}, 2,
                              mu=bad)]
    for call in calls:
        with pytest.raises(ValueError, match=r"mu.*\[0\.0, 1000\.0\]"):
            call()


def test_models_without_stance_forces_refuse_mu():
    """Active SLIP does not expose its stance forces: mu is refused, not ignored."""
    from mdslip_core import ActiveSLIP
    with pytest.raises(ValueError, match="mu: active SLIP"):
        ActiveSLIP(36.0, 0.5).apex_map(Apex(1.3, 1.0), 0.3, mu=0.8)
    assert ActiveSLIP(36.0, 0.5).apex_map(Apex(1.3, 1.0), 0.3).failure is not None
