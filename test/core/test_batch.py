"""The batch engine equals the scalar apex maps hopper by hopper (issue 3, section 5).

Agreement targets: <= 1e-8 for every model.  batch_apex_map runs the compiled engine
(one kernel per hopper); MD-SLIP and SLIP agree with the scalar maps to ~1e-14, TD-SLIP
to ~1e-9 (the scalar solve_ivp steps across the torque ramp's kink at t_f and loses up
to ~5e-9 there, the engine ends a step at t_f: see test_engine_ode.py).  Until the
engine, the integrated models were held to 1e-7 (a fixed-step numpy twin).  Failure
codes must be identical.  Samples are random apexes and controls wide enough to contain
failing strides, on flat, raised and rough ground; the Python ``Sine`` terrain cannot
be compiled and exercises the scalar fallback.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mdslip_core import MDSLIP, SLIP, TDSLIP, ActiveSLIP, Apex, Failure, Flat, Terrain
from mdslip_core.batch import batch_apex_map


class Sine(Terrain):
    """z = a sin(2 pi y / L): a small rough test terrain independent of terrains.py."""

    def __init__(self, a=0.12, wavelength=0.9):
        self.a, self.wavelength = a, wavelength
        self.zmin, self.zmax = -a, a
        self.resolution = wavelength / 8

    def height(self, y):
        return self.a * np.sin(2 * np.pi * np.asarray(y, float) / self.wavelength)


def _paper_terrain(n):
    terrains = pytest.importorskip("mdslip_core.terrain")
    if not hasattr(terrains, "paper_terrain"):
        pytest.skip("paper terrains not available")
    return terrains.paper_terrain(n)


def sample(model, n, seed, wide=True):
    """Random apexes (z, ydot, y), touchdown angles and the model's controls."""
    rng = np.random.default_rng(seed)
    s = {"z": rng.uniform(0.85 if wide else 1.01, 2.0, n),
         "ydot": rng.uniform(0.0, 3.2, n),
         "theta_td": rng.uniform(-0.1 if wide else 0.2, 1.1 if wide else 0.6, n),
         "y": rng.uniform(0.0, 4.0, n)}
    if isinstance(model, MDSLIP):
        s["C0"] = rng.uniform(-0.4, 0.4, n)
        s["C1"] = rng.uniform(-0.3, 0.3, n)
    if isinstance(model, TDSLIP):
        s["alpha"] = rng.uniform(-0.3, 0.8, n)
    return s


def compare(model, s, terrain, tol, work=False):
    """Assert batch == scalar for every hopper of the sample; return the failure codes."""
    ctrl = {k: s[k] for k in model.controls}
    b = batch_apex_map(model, s["z"], s["ydot"], s["theta_td"], terrain=terrain, y=s["y"],
                       work=work, **ctrl)
    codes = []
    for i in range(s["z"].size):
        r = model.apex_map_reference(Apex(s["z"][i], s["ydot"][i], s["y"][i]),
                                     theta_td=s["theta_td"][i], terrain=terrain,
                                     **{k: v[i] for k, v in ctrl.items()})
        codes.append(int(r.failure))
        assert b.failure[i] == int(r.failure), (i, r.failure, Failure(b.failure[i]))
        if r.ok:
            got = (b.z[i], b.ydot[i], b.y[i], b.t_stance[i], b.t_flight_down[i],
                   b.liftoff["r"][i], b.liftoff["theta"][i], b.liftoff["rdot"][i],
                   b.liftoff["thetadot"][i])
            ref = (r.apex.z, r.apex.ydot, r.apex.y, r.t_stance, r.t_flight_down,
                   *r.liftoff.as_array())
            np.testing.assert_allclose(got, ref, rtol=0, atol=tol, err_msg=f"hopper {i}")
            if work:
                for key in ("hip", "damping", "unload", "leg"):
                    assert abs(b.work[key][i] - r.work[key]) <= tol, (i, key)
        else:
            assert math.isnan(b.z[i]) and math.isnan(b.ydot[i])
    return np.array(codes)


@pytest.mark.parametrize("terrain", [Flat(), Flat(0.15), Sine()], ids=repr)
def test_mdslip_batch_equals_scalar(terrain):
    model = MDSLIP(36.0, 0.96)
    codes = compare(model, sample(model, 250, seed=1), terrain, 1e-8, work=True)
    assert np.sum(codes == 0) > 30 and len(set(codes) - {0}) >= 3  # successes and failures


@pytest.mark.parametrize("k", [15.0, 100.0])
def test_batch_equals_scalar_across_the_stiffness_sweep(k):
    """Grids and step sizes scale with sqrt(k): check the ends of the paper's k sweep."""
    for model, n, tol in ((MDSLIP(k, 0.96), 150, 1e-8), (SLIP(k, 0.5), 40, 1e-8)):
        codes = compare(model, sample(model, n, seed=11), Flat(), tol)
        assert np.any(codes == 0) and np.any(codes != 0)


def test_mdslip_batch_on_paper_terrain():
    model = MDSLIP(36.0, 0.96)
    codes = compare(model, sample(model, 150, seed=2), _paper_terrain(3), 1e-8)
    assert np.sum(codes == 0) > 20 and np.any(codes != 0)


def test_soft_slip_hard_landings_on_paper_terrain():
    """k = 15 with fast descents compresses the leg to r ~ 0.3, where th' ~ th'_td/r^2:
    the integrator's step must follow the swing at the deepest compression."""
    model = SLIP(15.0, 0.0)
    codes = compare(model, sample(model, 200, seed=40), _paper_terrain(4), 1e-8)
    assert np.sum(codes == 0) > 20 and np.any(codes != 0)


@pytest.mark.parametrize("model,n", [(MDSLIP(36.0, 0.96), 120), (SLIP(36.0, 0.0), 50),
                                     (TDSLIP(36.0, 0.96), 40)], ids=lambda m: str(m))
def test_body_hits_rough_ground(model, n):
    """Slow hops over a tall sine: toes fall into troughs with a crest under the body,
    so the body-clearance check fires; both maps must agree on which hoppers."""
    rng = np.random.default_rng(3)
    s = {"z": rng.uniform(1.0, 1.6, n), "ydot": rng.uniform(0.2, 1.5, n),
         "theta_td": rng.uniform(0.3, 0.6, n), "y": rng.uniform(0.0, 2.0, n),
         "C0": np.zeros(n), "C1": np.zeros(n), "alpha": np.full(n, 0.2)}
    tol = 1e-8
    codes = compare(model, s, Sine(a=0.35, wavelength=0.8), tol)
    assert np.any(codes == Failure.BODY_HIT_GROUND) and np.any(codes == 0)


@pytest.mark.parametrize("model,terrain,n", [
    (SLIP(36.0, 0.0), Flat(), 100), (SLIP(36.0, 0.96), Sine(), 60),
    (TDSLIP(36.0, 0.96), Flat(), 40), (TDSLIP(36.0, 0.96), Sine(), 25),
], ids=["SLIP-flat", "dSLIP-sine", "TDSLIP-flat", "TDSLIP-sine"])
def test_integrated_batch_equals_scalar(model, terrain, n):
    codes = compare(model, sample(model, n, seed=4), terrain, 1e-8, work=True)
    assert np.sum(codes == 0) >= n // 5 and np.any(codes != 0)


def test_batch_broadcasts_like_elementwise_calls():
    model = MDSLIP(36.0, 0.96)
    z = np.array([[1.2], [1.5], [1.8]])
    ydot = np.array([0.5, 1.0, 2.0, 2.5])
    b = batch_apex_map(model, z, ydot, 0.4, C0=0.02, C1=np.array([0.0, 0.01, 0.02, 0.03]))
    assert b.z.shape == b.failure.shape == b.liftoff["r"].shape == (3, 4)
    for i in range(3):
        for j in range(4):
            one = batch_apex_map(model, [z[i, 0]], [ydot[j]], [0.4], C0=[0.02],
                                 C1=[0.01 * j])
            assert one.z.shape == (1,)
            assert b.failure[i, j] == one.failure[0]
            np.testing.assert_equal(b.z[i, j], one.z[0])
    scalar = batch_apex_map(model, 1.5, 1.0, 0.4)
    assert scalar.z.shape == () and scalar.failure == 0


@pytest.mark.parametrize("kwargs,match", [
    ({"z": [1.2, np.nan]}, "z must be finite"),
    ({"ydot": [1.0, -0.1]}, "ydot must be in"),
    ({"theta_td": 1.7}, "theta_td must be in"),
    ({"z": [1.2, 1.3, 1.4], "ydot": [1.0, 2.0]}, "shapes do not broadcast"),
    ({"C2": 0.1}, "takes controls"),
    ({"C0": "abc"}, "C0 must be an array of real numbers"),
    ({"y": [np.inf, 0.0]}, "y must be finite"),
])
def test_bad_input_raises(kwargs, match):
    args = {"z": [1.2, 1.3], "ydot": [1.0, 2.0], "theta_td": 0.4}
    ctrl = {k: v for k, v in kwargs.items() if k not in args}
    args.update({k: v for k, v in kwargs.items() if k in args})
    with pytest.raises(ValueError, match=match):
        batch_apex_map(MDSLIP(36.0, 0.96), **args, **ctrl)


def test_unknown_control_and_model_raise():
    with pytest.raises(ValueError, match="takes controls"):
        batch_apex_map(SLIP(36.0), [1.2], [1.0], [0.4], alpha=[0.1])
    with pytest.raises(ValueError, match="supports SLIP, TDSLIP and MDSLIP"):
        batch_apex_map(ActiveSLIP(36.0, 0.96), [1.2], [1.0], [0.4])


def test_tdslip_tf_guess_is_deprecated_and_has_no_effect():
    """The engine solves t_f by Newton from its own start (no warm start): a guess, even
    a poor one, leaves every bit unchanged; it is still validated, and it warns."""
    model = TDSLIP(36.0, 0.96)
    s = sample(model, 20, seed=6, wide=False)
    plain = batch_apex_map(model, s["z"], s["ydot"], s["theta_td"], alpha=s["alpha"])
    assert plain.ok.sum() >= 10
    with pytest.warns(DeprecationWarning, match="tf_guess"):
        guessed = batch_apex_map(model, s["z"], s["ydot"], s["theta_td"], alpha=s["alpha"],
                                 tf_guess=np.where(plain.ok, 3.0 * plain.t_stance, np.nan))
    for f in ("z", "ydot", "y", "failure", "t_stance"):
        np.testing.assert_array_equal(getattr(guessed, f), getattr(plain, f))
    with pytest.raises(ValueError, match="TD-SLIP only"):
        batch_apex_map(MDSLIP(36.0, 0.96), [1.2], [1.0], [0.4], tf_guess=[0.5])
    with pytest.raises(ValueError, match="tf_guess must be in"):
        batch_apex_map(model, [1.2], [1.0], [0.4], alpha=[0.1], tf_guess=[-0.5])
