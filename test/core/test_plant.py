"""The sampled hybrid plant against the core's continuous-time apex maps."""
import math

import pytest

from mdslip_core import MDSLIP, SLIP, TDSLIP, Apex, Failure
from mdslip_core.plant import Event, Limits, Phase, Plant
from mdslip_core.state import Command
from mdslip_core.terrain import paper_terrain

K, C = 36.0, 0.5
APEX = Apex(1.2, 1.0)


def run_stride(plant, make_law, theta, dt, apex=APEX):
    """One apex-to-apex stride with a sampled controller: the law's command is
    recomputed at every tick and event and held in between (zero-order hold)."""
    plant.reset(apex)
    cmd, law, t0, tick = Command(0.0, 0.0, theta), None, 0.0, 0
    while True:
        ev = plant.advance((tick + 1) * dt, cmd)
        if ev == Event.NONE:
            tick += 1
        elif ev == Event.TOUCHDOWN:
            law, t0 = make_law(plant.event_state), plant.t
        elif ev in (Event.APEX, Event.FALL):
            return ev
        if plant.phase == Phase.STANCE:
            dr, tau = law(plant.t - t0, plant.x)
            cmd = Command(float(dr), float(tau), theta)
        else:
            cmd = Command(0.0, 0.0, theta)


@pytest.mark.parametrize("terrain_n", [1, 2, 4])
def test_passive_slip_matches_core_exactly(terrain_n):
    """Constant (zero) commands: ZOH is exact, so only integration error remains."""
    terrain = paper_terrain(terrain_n)
    slip = SLIP(K, C)
    theta = MDSLIP(K, C).symmetric_theta_td(APEX)
    ref = slip.apex_map(APEX, theta, terrain=terrain)
    assert ref.ok
    plant = Plant(K, C, terrain=terrain)
    assert run_stride(plant, lambda td: slip.stance_law(td), theta, 0.01) == Event.APEX
    got = plant.apex
    for a, b in ((got.z, ref.apex.z), (got.ydot, ref.apex.ydot), (got.y, ref.apex.y)):
        assert a == pytest.approx(b, abs=1e-9)


def test_conservative_slip_conserves_energy_over_strides():
    slip = SLIP(K, 0.0)
    plant = Plant(K, 0.0)
    theta = 0.24
    apex = APEX
    for _ in range(5):
        assert run_stride(plant, lambda td: slip.stance_law(td), theta, 0.01, apex) == Event.APEX
        apex = plant.apex
        assert apex.energy == pytest.approx(APEX.energy, abs=1e-10)


def test_touchdown_event_is_exact_on_flat_ground():
    plant = Plant(K, C)
    plant.reset(APEX)
    theta = 0.3
    t = 0.0
    while plant.advance(t + 0.01, Command(0, 0, theta)) == Event.NONE:
        t += 0.01
    assert plant.t == pytest.approx(math.sqrt(2 * (APEX.z - math.cos(theta))), abs=1e-14)
    assert plant.toe[1] == pytest.approx(0.0, abs=1e-14)
    assert plant.leg_state().r == 1.0 and plant.leg_state().theta == theta


def test_mdslip_zero_order_hold_converges_first_order():
    """ZOH of the feedback law deviates O(dt) from the continuous law (closed form)."""
    m = MDSLIP(K, C)
    theta = m.symmetric_theta_td(APEX)
    ref = m.apex_map(APEX, theta, C0=0.1, C1=0.05).apex
    errs = []
    for dt in (4e-3, 1e-3):
        plant = Plant(K, C)
        run_stride(plant, lambda td: m.stance_law(td, 0.1, 0.05), theta, dt)
        errs.append(max(abs(plant.apex.z - ref.z), abs(plant.apex.ydot - ref.ydot)))
    assert 3.0 < errs[0] / errs[1] < 5.0
    assert errs[1] < 1e-3


def test_tdslip_torque_profile_converges():
    td = TDSLIP(K, C)
    theta = 0.25
    ref = td.apex_map(APEX, theta, alpha=0.3).apex
    plant = Plant(K, C)
    run_stride(plant, lambda x: td.stance_law(x, 0.3), theta, 2.5e-4)
    assert plant.apex.ydot == pytest.approx(ref.ydot, abs=2e-4)
    assert plant.apex.z == pytest.approx(ref.z, abs=2e-4)


def test_substep_size_does_not_matter():
    """RK4 error is negligible at the default sub-step (independent step sizes agree)."""
    m = MDSLIP(K, C)
    theta = m.symmetric_theta_td(APEX)
    out = []
    for step in (1e-3, 2.5e-4):
        plant = Plant(K, C, max_step=step)
        run_stride(plant, lambda td: m.stance_law(td), theta, 5e-3)
        out.append(plant.apex)
    assert out[0].z == pytest.approx(out[1].z, abs=1e-10)
    assert out[0].ydot == pytest.approx(out[1].ydot, abs=1e-10)


def test_actuator_limits_saturate_and_flag():
    lim = Limits(-0.01, 0.02, 0.5)
    cmd, dr_sat, tau_sat = lim.apply(Command(0.05, -2.0, 0.1))
    assert (cmd.dr_act, cmd.tau, cmd.theta, dr_sat, tau_sat) == (0.02, -0.5, 0.1, True, True)
    cmd, dr_sat, tau_sat = lim.apply(Command(0.0, 0.1, 0.1))
    assert (cmd.dr_act, cmd.tau, dr_sat, tau_sat) == (0.0, 0.1, False, False)
    with pytest.raises(ValueError, match="dr_min < dr_max"):
        Limits(0.1, 0.0)


def test_saturated_plant_applies_the_limit():
    """A torque beyond the limit acts like the limit itself (same trajectory)."""
    out = []
    for tau, limit in ((5.0, 0.2), (0.2, math.inf)):
        plant = Plant(K, C, limits=Limits(tau_max=limit))
        plant.reset(APEX)
        t = 0.0
        while plant.phase != Phase.STANCE:
            plant.advance(t + 0.01, Command(0, 0, 0.25))
            t += 0.01
        for _ in range(10):
            plant.advance(plant.t + 0.01, Command(0.0, tau, 0.25))
        out.append((plant.x, plant.saturated))
    assert out[0][0] == pytest.approx(out[1][0], abs=1e-15)
    assert out[0][1] == (False, True) and out[1][1] == (False, False)


def test_falls_match_core_failures():
    slip = SLIP(K, C)
    low = Apex(0.9, 1.0)  # toe below ground at theta = 0.2 (cos 0.2 = 0.98)
    plant = Plant(K, C)
    assert run_stride(plant, lambda td: slip.stance_law(td), 0.2, 0.01, low) == Event.FALL
    assert plant.failure == Failure.APEX_BELOW_TOUCHDOWN
    assert slip.apex_map(low, 0.2).failure == Failure.APEX_BELOW_TOUCHDOWN
    steep = Apex(1.05, 0.2)
    ref = slip.apex_map(steep, 1.2)
    assert not ref.ok
    assert run_stride(plant, lambda td: slip.stance_law(td), 1.2, 0.01, steep) == Event.FALL
    assert plant.failure == ref.failure
    assert plant.advance(plant.t + 1.0, Command()) == Event.FALL  # stays fallen


def test_bad_command_raises_naming_the_field():
    plant = Plant(K, C)
    with pytest.raises(ValueError, match="cmd.tau"):
        plant.advance(0.1, Command(0.0, math.nan, 0.2))


def test_compiled_and_python_rk4_steps_agree_bit_for_bit():
    """The stance sub-steps run compiled (``_rk4``), the event refinement in Python
    (``rk4_step``): one written-out step, so both give the same bits."""
    import numpy as np

    from mdslip_core.plant import _rk4, rk4_step

    rng = np.random.default_rng(3)
    for _ in range(200):
        x = (rng.uniform(0.6, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-3, 3),
             rng.uniform(-5, 5))
        h, k, c, dr, tau = (rng.uniform(1e-5, 1e-2), rng.uniform(10, 100), rng.uniform(0, 2),
                            rng.uniform(-0.1, 0.1), rng.uniform(-1, 1))
        assert _rk4(*x, h, k, c, dr, tau) == rk4_step(x, h, k, c, dr, tau)
