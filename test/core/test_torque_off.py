"""Sect. 3.4's torque-off option (mdslip_core.models.torque_off, analysis.torque_off)."""
import math

import numpy as np
import pytest

from mdslip_core.analysis.fixed_points import mdslip_fixed_point
from mdslip_core.models import paper_model
from mdslip_core.models.mdslip import state, touchdown_state
from mdslip_core.models.torque_off import MDSLIPTorqueOff, _rates
from mdslip_core.state import Apex

PAPER = paper_model("MD-SLIP")
OFF = MDSLIPTorqueOff(PAPER.k, PAPER.c)
APEX = Apex(1.5, 2.0)
GAIT = {"theta_td": 0.5269, "C0": -0.0997, "C1": -0.0126}  # near the eq 43 gait


def _stance():
    td = touchdown_state(APEX, GAIT["theta_td"])
    ctrl = {"C0": GAIT["C0"], "C1": GAIT["C1"]}
    return td, OFF.stance_law(td, **ctrl), OFF.stance(td, **ctrl), ctrl


def test_the_hip_never_does_negative_work_where_the_paper_law_would():
    td, law, st, ctrl = _stance()
    t = np.linspace(0.0, st.t_lo, 801)
    x = np.array(st.sample(t))
    power = [_rates(ti, xi, law, OFF.k, OFF.c)[3] * xi[3] for ti, xi in zip(t, x.T, strict=True)]
    assert min(power) >= 0.0 and st.work["hip"] > 0.0
    paper = PAPER.stance_law(td, **ctrl)
    p_hip = paper.power(np.linspace(0.0, paper.t_liftoff, 801))[1]
    assert p_hip.min() < -0.5  # the paper's law brakes the sweep early in stance


def test_radial_motion_keeps_the_closed_form_of_eq_19():
    """Eq 13 is state feedback: r'' + k r = k (1 - A0 + C0 t) whatever theta does."""
    td, law, st, ctrl = _stance()
    t = np.linspace(0.0, st.t_lo, 50)
    r_num = np.array(st.sample(t))[0]
    r_cf = state(t, td.theta, law.coef, OFF.k, **ctrl)[0]
    assert np.max(np.abs(r_num - r_cf)) < 1e-9
    theta_cf = state(t, td.theta, law.coef, OFF.k, **ctrl)[1]
    assert np.max(np.abs(np.array(st.sample(t))[1] - theta_cf)) > 1e-3  # the angle is not


def test_stride_energy_balance():
    """leg + hip - damping - unload = E(next apex) - E(apex), E = z + ydot^2 / 2."""
    res = OFF.apex_map(APEX, GAIT["theta_td"], C0=GAIT["C0"], C1=GAIT["C1"])
    w = res.work
    assert res.ok
    assert w["leg"] + w["hip"] - w["damping"] - w["unload"] == pytest.approx(
        res.apex.energy - APEX.energy, abs=1e-9)
    assert w["positive"] >= w["hip"] > 0


def test_a_torque_off_gait_is_a_fixed_point_of_its_own_map():
    fp = mdslip_fixed_point(OFF, APEX, theta_td=GAIT["theta_td"],
                            guess={"C0": GAIT["C0"], "C1": GAIT["C1"]})
    assert fp.ok and fp.residual < 1e-9
    res = OFF.apex_map(APEX, fp.theta_td, **fp.controls)
    assert math.hypot(res.apex.z - APEX.z, res.apex.ydot - APEX.ydot) < 1e-8
    paper = PAPER.apex_map(APEX, fp.theta_td, **fp.controls)
    assert abs(paper.apex.z - APEX.z) > 1e-3  # not a gait of the paper's law


@pytest.mark.slow
def test_comparison_rows_are_consistent():
    from mdslip_core.analysis.torque_off import compare_torque_off
    out = compare_torque_off(Apex(1.2, 1.0), PAPER.k, PAPER.c, n=2)
    assert out["paper"]["hip_negative"] < 0.0
    for key in ("off_same_theta", "off_best"):
        g = out[key]
        assert g["hip_negative"] == 0.0 and g["cot"] == g["positive"] / g["stride"]
    assert out["off_same_theta"]["theta_td"] == out["paper"]["theta_td"]
    assert out["off_best"]["rho"] <= out["off_same_theta"]["rho"]
