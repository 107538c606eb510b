"""Ground reaction and friction demand of MD-SLIP stances (mdslip_core.analysis.contact)."""
import math

import numpy as np
import pytest

from mdslip_core.analysis.contact import gait_friction, ground_reaction, stance_friction
from mdslip_core.models import paper_model
from mdslip_core.models.mdslip import touchdown_state
from mdslip_core.state import Apex

MODEL = paper_model("MD-SLIP")
APEX = Apex(1.5, 2.0)


def _law(C0, C1, theta_td=0.5):
    return MODEL.stance_law(touchdown_state(APEX, theta_td), C0=C0, C1=C1)


def _body(law, t):
    """Body position relative to the toe, p = r (-sin th, cos th) (package conventions)."""
    r, th, _, _ = law.predict(t)
    return np.stack([-r * np.sin(th), r * np.cos(th)])


@pytest.mark.parametrize("C0,C1", [(0.0, 0.0), (-0.1, -0.0126), (0.2, 0.05)])
def test_ground_force_is_newtons_law_on_the_closed_form_trajectory(C0, C1):
    """G = m (p'' + g): the body acceleration by 4th-order finite differences of the
    closed-form positions, against the leg force and hip torque mapped to (N, T)."""
    law = _law(C0, C1)
    t = np.linspace(0.05, 0.95, 19) * law.t_liftoff
    h = 1e-3
    acc = (-_body(law, t + 2 * h) + 16 * _body(law, t + h) - 30 * _body(law, t)
           + 16 * _body(law, t - h) - _body(law, t - 2 * h)) / (12 * h * h)
    n, tang = ground_reaction(law, t)
    assert np.max(np.abs(tang - acc[0])) < 1e-6
    assert np.max(np.abs(n - (acc[1] + 1.0))) < 1e-6
    assert np.all(n > 0.0)  # mid-stance the leg pushes


def test_symmetric_gait_has_no_liftoff_torque_and_a_mirror_symmetric_contact():
    """C0 = C1 = 0 and theta(t_b) = 0: tau is odd about mid-stance, so tau_lo = tau_td = 0,
    N is even and T odd about t_b, the demand at liftoff equals that at touchdown."""
    th = MODEL.symmetric_theta_td(APEX)
    law = _law(0.0, 0.0, th)
    d = stance_friction(law)
    assert abs(d.tau_liftoff) < 1e-12 and not d.tensile
    tb = MODEL.bottom_time(law.touchdown)
    s = np.linspace(0.01, 0.99, 25) * tb
    n_plus, t_plus = ground_reaction(law, tb + s)
    n_minus, t_minus = ground_reaction(law, tb - s)
    assert np.max(np.abs(n_plus - n_minus)) < 1e-9
    assert np.max(np.abs(t_plus + t_minus)) < 1e-9
    n0, t0 = ground_reaction(law, 1e-10 * law.t_liftoff)
    assert d.mu_liftoff == pytest.approx(abs(t0 / n0), rel=1e-5)
    assert d.mu_max == pytest.approx(d.mu_liftoff, rel=1e-3)


def test_liftoff_with_hip_torque_needs_cot_theta_and_may_pull_the_toe():
    """At liftoff F = 0 while tau != 0: N = -(tau/r) sin th, |T/N| = |cot th_lo|.  With
    theta_lo < 0 and tau_lo < 0 the normal force is negative (a tensile contact)."""
    law = _law(-0.1, -0.0126)
    d = stance_friction(law)
    r, th, _, _ = (float(x) for x in law.predict(law.t_liftoff))
    assert th < 0 and d.tau_liftoff < 0
    assert d.mu_liftoff == pytest.approx(abs(1.0 / math.tan(th)), rel=1e-5)
    assert d.n_liftoff == pytest.approx(-d.tau_liftoff / r * math.sin(th), rel=1e-5)
    assert d.tensile and d.n_min < 0 and math.isinf(d.mu_max)
    assert 0.0 < d.tensile_fraction < 0.5


def test_no_touchdown_or_no_liftoff_gives_none():
    assert gait_friction(MODEL, Apex(0.5, 1.0), 0.3) is None  # apex below cos(theta_td)
