"""The sign conventions stated in the mdslip_core docstring."""
import math

import numpy as np

from mdslip_core import MDSLIP, SLIP, Apex
from mdslip_core.models.slip import integrate_stance
from mdslip_core.state import cartesian_to_polar, polar_to_cartesian


def test_polar_cartesian_round_trip():
    rng = np.random.default_rng(1)
    x = np.c_[rng.uniform(0.5, 1, 20), rng.uniform(-1.4, 1.4, 20), rng.normal(size=(20, 2))]
    back = cartesian_to_polar(*polar_to_cartesian(*x.T))
    assert np.allclose(np.array(back).T, x, atol=1e-14)


def test_positive_theta_puts_the_toe_ahead_of_the_body():
    dy, dz, _, _ = polar_to_cartesian(1.0, 0.3, 0.0, 0.0)
    assert dy < 0 < dz  # body = toe + (dy, dz): behind and above the toe


def test_forward_hop_sweeps_theta_from_positive_to_negative():
    res = MDSLIP(36.0, 0.96).apex_map(Apex(1.2, 1.5), 0.35, trajectory=True)
    assert res.touchdown.theta > 0 > res.liftoff.theta
    assert res.touchdown.thetadot < 0 and res.liftoff.thetadot < 0
    y_toe = res.toe[0]
    st = res.trajectory["y"][res.trajectory["phase"] == 1]
    assert st[0] < y_toe < st[-1]  # the body passes over the toe moving in +y


def test_positive_torque_accelerates_theta_and_does_work_along_theta_dot():
    from mdslip_core.state import PolarState
    td = PolarState(1.0, 0.2, -1.0, -1.0)
    free = integrate_stance(36.0, 0.0, td)
    pushed = integrate_stance(36.0, 0.0, td, torque=lambda t: 0.5)
    t = 0.05
    assert pushed.sample(t)[3] > free.sample(t)[3]  # theta_dot more positive
    assert pushed.work["hip"] < 0  # tau > 0 against theta_dot < 0 removes energy


def test_gravity_tips_the_leg_away_from_vertical():
    from mdslip_core.state import PolarState
    out = integrate_stance(36.0, 0.0, PolarState(1.0, 0.1, -0.5, 0.0))
    assert out.sample(0.05)[3] > 0  # theta'' = sin(theta)/r > 0 for theta > 0 at rest
    assert math.isfinite(SLIP(36).apex_map(Apex(1.2, 0.0), 0.1).t_stance)
