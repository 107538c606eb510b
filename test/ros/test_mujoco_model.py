"""The MuJoCo hopper model: URDF, masses, the paper's leg force, the height field (issue 21)."""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen, headless (before mujoco is imported)
mujoco = pytest.importorskip("mujoco")

from mdslip_core.terrain import paper_terrain  # noqa: E402
from mdslip_core.units import RobotParams  # noqa: E402
from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros.mujoco_model import (  # noqa: E402
    HopperSpec,
    build_model,
    ground_heights,
)

URDF = Path(__file__).resolve().parents[2] / "urdf" / "hopper.urdf"


def urdf_masses() -> dict:
    root = ET.parse(URDF).getroot()
    return {link.get("name"): float(link.find("inertial/mass").get("value"))
            for link in root.iter("link")}


def test_urdf_compiles_with_the_contract_joints_and_the_stated_masses():
    stated = urdf_masses()
    leg = stated["leg_link"] + stated["toe_link"] + stated["actuator_link"]
    assert leg == pytest.approx(0.05 * stated["base_link"])       # the URDF states 5 %
    plain = mujoco.MjSpec.from_file(str(URDF)).compile()          # MuJoCo's URDF import alone
    names = {plain.joint(i).name for i in range(plain.njnt)}
    assert names == {"leg", "hip", "leg_actuator"}
    for link in ("leg_link", "toe_link", "actuator_link"):
        assert plain.body(link).mass[0] == pytest.approx(stated[link])
    m = build_model()
    assert {m.joint(i).name for i in range(m.njnt)} == names | {"base_x", "base_z"}
    for link, mass in stated.items():
        assert m.body(link).mass[0] == pytest.approx(mass)
    light = build_model(HopperSpec(leg_mass_fraction=0.02))       # rescaled together
    below_hip = sum(light.body(n).mass[0] for n in ("leg_link", "toe_link", "actuator_link"))
    assert below_hip == pytest.approx(0.02 * stated["base_link"])
    assert light.body("toe_link").mass[0] / below_hip == pytest.approx(stated["toe_link"] / leg)


def test_leg_force_is_the_papers_formula():
    """F = k (r0 + dr_act - r) - c rdot (eq 33, SI): MuJoCo's passive force on the leg at
    random states, and Newton's law on everything above the spring and the damper (body,
    upper leg, actuator) with MuJoCo's own accelerations, leg vertical."""
    p = RobotParams()
    spec = HopperSpec(mass=p.mass, rest_length=p.rest_length, stiffness=p.stiffness,
                      damping=p.damping, gravity=p.gravity)
    m = build_model(spec)
    d = mujoco.MjData(m)
    q = {n: m.jnt_qposadr[m.joint(n).id] for n in ("base_z", "hip", "leg", "leg_actuator")}
    v = {n: m.jnt_dofadr[m.joint(n).id] for n in q}
    rng = np.random.default_rng(21)
    for _ in range(20):
        r, dr, rd, drd = rng.uniform(0.7, 1.1), rng.uniform(-0.1, 0.1), rng.normal(), rng.normal()
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qpos[q["base_z"]], d.qpos[q["leg"]], d.qpos[q["leg_actuator"]] = 3.0, r, dr
        d.qvel[v["leg"]], d.qvel[v["leg_actuator"]] = rd, drd
        d.ctrl[:] = [dr, 0.0]
        mujoco.mj_forward(m, d)
        F = p.stiffness * (p.rest_length + dr - r) - p.damping * rd
        assert d.qfrc_passive[v["leg"]] == pytest.approx(F, rel=1e-12, abs=1e-9)
        upper = sum(m.body(n).mass[0] for n in ("base_link", "leg_link", "actuator_link"))
        m_act = m.body("actuator_link").mass[0]
        newton = upper * (d.qacc[v["base_z"]] + p.gravity) - m_act * d.qacc[v["leg_actuator"]]
        assert newton == pytest.approx(F, rel=1e-9, abs=1e-6)


def test_height_field_matches_the_terrain_profile():
    """The compiled height field holds the profile's samples (float32), and MuJoCo's own ray
    cast finds the ground there and linearly in between."""
    p = RobotParams()
    terrain = paper_terrain(3)
    y = np.arange(-2.0, 30.0 + 1e-9, 0.02)
    msg = cv.profile_msg(y, terrain.height(y), 0, p)                 # as terrain/profile
    ys, zs = cv.profile_from_msg(msg, p)
    x, z = ys * p.rest_length, zs * p.rest_length
    m = build_model(HopperSpec(), (x, z))
    gx, gz = ground_heights(m)
    assert gx.size == x.size                                         # the profile's resolution
    np.testing.assert_allclose(gx, x, atol=1e-9)
    span = z.max() - z.min()
    np.testing.assert_allclose(gz, z, atol=2e-7 * span + 1e-9)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    geomid = np.zeros(1, dtype=np.int32)
    down = np.array([0.0, 0.0, -1.0])
    for xi in np.linspace(x[0] + 0.05, x[-1] - 0.05, 37):
        dist = mujoco.mj_ray(m, d, np.array([xi, 0.0, 5.0]), down, None, 1, -1, geomid)
        assert geomid[0] == m.geom("ground").id
        assert 5.0 - dist == pytest.approx(np.interp(xi, x, z), abs=1e-5)
    before = mujoco.mj_ray(m, d, np.array([x[0] - 3.0, 0, 5.0]), down, None, 1, -1, geomid)
    assert 5.0 - before == pytest.approx(z[0], abs=1e-9)            # held level beyond the end
    assert math.isfinite(before)


def test_debounced_touchdown_is_late_by_the_debounce_and_its_state_is_the_bodys():
    """A 5 ms debounce detects the touchdown 5 ms (20 physics steps) late; stamped at the
    contact (event_stamp contact) it carries the true instant and the state there, the same as
    without debounce; stamped at the detection, the detection's time.  The touchdown state is
    the body's motion about the toe (the paper's polar state: r = r0, rdot = the body's
    approach speed), not the leg encoder's rate, which reads near zero at impact."""
    from mdslip_ros.mujoco_plant import FALL, TOUCHDOWN, MujocoHopper

    def touchdown(debounce, stamp):
        h = MujocoHopper(HopperSpec(), 1e-3, debounce=debounce, event_stamp=stamp)
        h.reset(1.3, 2.0, 0.2)
        while (event := h.advance()) != TOUCHDOWN:
            assert event != FALL, h.failure
        return h.event, h.t_ns, h.joints()
    (ns0, state0), now0, enc0 = touchdown(0.0, "contact")
    (ns1, state1), now1, _ = touchdown(0.005, "contact")
    (ns2, state2), now2, _ = touchdown(0.005, "detection")
    assert ns0 == now0                                   # no debounce: detected at contact
    assert ns1 == ns0 and state1 == state0               # the true instant, bit for bit
    assert now1 == ns0 + 5_000_000 and ns2 == now2 == now1  # detected 5 ms late
    assert state2 != state0
    r, theta, rdot, _, _, _ = state0
    assert r == pytest.approx(1.0, abs=2e-3) and theta == pytest.approx(0.2, abs=5e-3)
    z_fall = math.sqrt(2 * 9.81 * (1.3 - math.cos(0.2)))  # vertical speed at touchdown
    assert rdot == pytest.approx(-(z_fall * math.cos(0.2) + 2.0 * math.sin(0.2)), rel=0.02)
    assert abs(enc0[2]) < 0.2 * abs(rdot)                # the encoder: near zero at impact


def test_the_driver_names_the_plants_events():
    """mujoco_driver_node names the plant's events without importing MuJoCo (its SPECS serve
    the params-file checks on machines without it)."""
    from mdslip_ros import mujoco_driver_node as node_mod
    from mdslip_ros import mujoco_plant
    for name in ("TOUCHDOWN", "LIFTOFF", "APEX", "FALL", "STANCE"):
        assert getattr(node_mod, name) == getattr(mujoco_plant, name)
