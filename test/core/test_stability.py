"""Apex-map Jacobians (eqs 38-42), the neutral eigenvalue of gait families, eq 43."""
import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, Apex
from mdslip_core.analysis.fixed_points import mdslip_symmetric_fixed_point, slip_fixed_point
from mdslip_core.analysis.optimize import family_gait, max_stable_theta, optimise_gait
from mdslip_core.analysis.stability import gait_stability, jacobian, spectral_measure, stability_at

MD = MDSLIP(36.0, 0.96)
APEX = Apex(1.2, 2.0)


def test_forward_central_richardson_agree():
    fp = mdslip_symmetric_fixed_point(MD, APEX)
    jf, jc, jr = (jacobian(MD, APEX, fp.theta_td, fp.controls, m)
                  for m in ("forward", "central", "richardson"))
    assert np.max(np.abs(jf - jc)) < 1e-4   # O(h) error of eq 39 with h = 1e-5
    assert np.max(np.abs(jc - jr)) < 1e-7   # O(h^2) vs O(h^4)
    assert not np.allclose(jf, jc, atol=1e-9)  # forward really is less accurate


def test_symmetric_mdslip_has_unit_eigenvalue_along_the_gait_family():
    fp = mdslip_symmetric_fixed_point(MD, APEX)
    st = gait_stability(MD, fp, "richardson")
    lam = st.eigenvalues
    i = int(np.argmin(np.abs(lam - 1.0)))
    assert abs(lam[i] - 1.0) < 1e-6
    # why: apexes with the same symmetric angle are fixed points for that angle;
    # the eigenvector is tangent to that curve, i.e. orthogonal to grad theta_sym(w)
    h = 1e-6
    grad = np.array([(MD.symmetric_theta_td(Apex(APEX.z + h, APEX.ydot))
                      - MD.symmetric_theta_td(Apex(APEX.z - h, APEX.ydot))) / (2 * h),
                     (MD.symmetric_theta_td(Apex(APEX.z, APEX.ydot + h))
                      - MD.symmetric_theta_td(Apex(APEX.z, APEX.ydot - h))) / (2 * h)])
    v = np.real(np.linalg.eig(st.jacobian)[1][:, i])
    assert abs(v @ grad) / np.linalg.norm(grad) < 1e-5
    # and a neighbouring point of that curve is itself a fixed point for theta_td (up to
    # curvature), while a step along the other eigenvector is not
    vecs = np.real(np.linalg.eig(st.jacobian)[1])

    def drift(u):
        w = np.array([APEX.z, APEX.ydot]) + 1e-3 * u / np.linalg.norm(u)
        nxt = MD.apex_map(Apex(*w), fp.theta_td).apex
        return np.hypot(nxt.z - w[0], nxt.ydot - w[1])

    assert drift(vecs[:, i]) < 1e-2 * drift(vecs[:, 1 - i])
    assert st.rho == pytest.approx(abs(lam[1 - i]))


def test_conservative_slip_energy_is_a_left_eigenvector():
    model = SLIP(36.0, 0.0)
    fp = slip_fixed_point(model, APEX)
    st = gait_stability(model, fp, "central")
    grad_e = np.array([1.0, APEX.ydot])  # E = z + ydot^2/2
    assert np.allclose(grad_e @ st.jacobian, grad_e, atol=1e-7)
    assert np.min(np.abs(st.eigenvalues - 1.0)) < 1e-6


def test_spectral_measure_and_bad_method():
    assert spectral_measure([1.0, 0.5], neutral=True) == 0.5
    assert spectral_measure([1.0, 0.5], neutral=False) == 1.0
    with pytest.raises(ValueError, match="method"):
        jacobian(MD, APEX, 0.4, method="magic")
    assert stability_at(MD, Apex(0.5, 0.1)) is None  # no gait: the toe never lands


def test_family_below_symmetric_angle_is_unstable():
    theta_sym = MD.symmetric_theta_td(APEX)
    below = family_gait(MD, APEX, theta_sym - 0.02)
    above = family_gait(MD, APEX, theta_sym + 0.02)
    assert below.rho > 1.0 > above.rho


def test_eq43_optimum_is_a_stable_fixed_point():
    apex = Apex(1.02, 2.3)  # Fig 8
    best = optimise_gait(MD, apex)
    fp = best.stability.fixed_point
    assert fp.residual <= 1e-9
    assert np.all(np.abs(best.stability.eigenvalues) < 1.0)
    assert best.theta_td > MD.symmetric_theta_td(apex)
    for d in (-0.01, 0.01):  # a local minimum of max|lambda| along the family
        assert family_gait(MD, apex, best.theta_td + d, fp.controls).rho >= best.rho - 1e-6


def test_max_stable_theta_sits_on_the_unit_circle():
    apex = Apex(1.02, 2.3)
    g = max_stable_theta(MD, apex)
    assert abs(g.rho - 1.0) < 1e-6 and g.stability.fixed_point.ok
    assert family_gait(MD, apex, g.theta_td + 0.005, g.controls).rho > 1.0
    assert g.bisector > 0.0  # the stable asymmetric gait lifts off closer to vertical


def test_cli_fixed_points_and_stability_map(tmp_path, capsys):
    from mdslip_core.analysis.stability import stability_at
    from mdslip_core.cli import main
    out = str(tmp_path)
    assert main(["fixed-points", "--n", "3", "--model", "MD-SLIP", "--workers", "1",
                 "--out", out]) == 0
    data = np.load(tmp_path / "fig05_symmetric_theta.npz")
    assert data["theta_td"][1, 2] == MD.symmetric_theta_td(Apex(data["z"][1], data["ydot"][2]))
    assert (tmp_path / "fig05_symmetric_theta.png").stat().st_size > 1000
    assert "MD-SLIP" in capsys.readouterr().out
    assert main(["stability-map", "--n", "2", "--workers", "1", "--models", "SLIP", "MD-SLIP",
                 "--out", out]) == 0
    data = np.load(tmp_path / "stability_map_k36.npz")
    st = stability_at(MD, Apex(data["z"][1], data["ydot"][1]))
    assert data["rho_MD-SLIP"][1, 1] == pytest.approx(st.rho, abs=1e-12)
    assert (tmp_path / "fig06_slip_vs_mdslip.png").stat().st_size > 1000
    assert not (tmp_path / "fig07_tdslip_vs_mdslip.png").exists()  # TD-SLIP not mapped
    with pytest.raises(SystemExit):
        main(["optimize", "--z", "nan"])
