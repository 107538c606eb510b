"""The MuJoCo hopper: ``urdf/hopper.urdf`` compiled by MuJoCo and completed with MjSpec.

MuJoCo compiles the URDF's links and joints (``hip``, ``leg``, ``leg_actuator``; the root
link ``base_link`` is fused into the world by its URDF importer), and :func:`build_model`
puts that leg on a planar floating base and adds what a URDF cannot say:

* **planar base**: ``base_link`` (its URDF mass) on two slides, ``base_x`` (forward) and
  ``base_z`` (up).  The body does not pitch: the point mass of the paper, whose hip
  torque reacts on an attitude-stabilised body (the slides' constraint takes it);
* **leg** (paper eq 33): a fixed tendon ``leg_spring`` of length ``r - dr_act`` with
  stiffness k and spring length r0 is the spring in series with the actuator: force
  ``k (r0 + dr_act - r)`` on ``leg`` and its reaction on ``leg_actuator``; the damper c is
  the ``leg`` joint's damping, across the whole leg length (hip to toe).  The leg force
  that pushes the body away is ``F = k (r0 + dr_act - r) - c rdot``;
* **leg actuator**: a position servo on ``leg_actuator`` with reflected (armature) mass M
  and gains kp = M w^2, kv = 2 M w (critically damped, natural frequency w =
  2 pi ``servo_bandwidth``), stroke and force from the URDF limits;
* **hip**: a torque motor with the torque limit ``tau_max`` (ctrlrange);
* **toe**: the URDF's collision sphere with friction mu and MuJoCo's soft contact (solref
  time constant and damping ratio), a ``touch`` sensor around it;
* **ground**: a height field of the terrain profile at the profile's own resolution
  (nrow 2 x ncol samples, constant across y), held level beyond its ends (boxes), or a
  plane for level ground;
* **sensors**: jointpos / jointvel of every joint, the hip motor's force, the toe touch.

Leg masses: the URDF states them (5 % of the body); ``leg_mass_fraction`` rescales the three
leg links together (masses and inertias) to that fraction of the body mass, and lengths in
the leg (centres of mass, inertias) scale with the rest length.  Every value is SI.
"""
from __future__ import annotations

import math
import os
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

# offscreen rendering (the video) without a display: EGL unless the user chose (MuJoCo reads
# MUJOCO_GL when it is first imported)
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

URDF = Path(__file__).resolve().parent.parent / "urdf" / "hopper.urdf"
LEG_LINKS = ("leg_link", "actuator_link", "toe_link")
JOINTS = ("hip", "leg", "leg_actuator")
BASE_JOINTS = ("base_x", "base_z")
GROUND_GEOMS = ("ground", "ground_before", "ground_after")
#: relative spacing tolerance of a profile read as uniformly sampled
UNIFORM_TOL = 1e-6


@dataclass(frozen=True)
class HopperSpec:
    """Physical values of the MuJoCo hopper (SI)."""

    mass: float = 10.0               #: body mass [kg]
    rest_length: float = 1.0         #: r0 [m]
    stiffness: float = 3531.6        #: k_bar [N/m]
    damping: float = 30.06808275     #: c_bar [N s/m]
    gravity: float = 9.81            #: [m/s^2]
    leg_mass_fraction: float = 0.05  #: leg (below the hip) / body mass
    friction: float = 0.8            #: toe-ground Coulomb friction mu
    tau_max: float = 500.0           #: hip torque limit [N m]
    servo_bandwidth: float = 40.0    #: leg actuator servo natural frequency [Hz]
    reflected_mass: float = 5.0      #: leg actuator reflected (armature) mass [kg]
    timestep: float = 2.5e-4         #: physics step [s]
    contact_timeconst: float = 0.001  #: soft-contact time constant (solref[0]) [s]
    contact_dampratio: float = 1.0   #: soft-contact damping ratio (solref[1])
    urdf: str = str(URDF)


def urdf_inertials(path=URDF) -> dict:
    """{link: (mass kg, com xyz m, (ixx, iyy, izz) kg m^2)} as the URDF states them."""
    out = {}
    for link in ET.parse(path).getroot().iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        origin = inertial.find("origin")
        xyz = [float(v) for v in (origin.get("xyz") if origin is not None else "0 0 0").split()]
        i = inertial.find("inertia")
        out[link.get("name")] = (float(inertial.find("mass").get("value")), xyz,
                                 tuple(float(i.get(n)) for n in ("ixx", "iyy", "izz")))
    return out


def leg_mass(path=URDF) -> float:
    """Mass of everything below the hip in the URDF [kg]."""
    inertials = urdf_inertials(path)
    return sum(inertials[n][0] for n in LEG_LINKS)


def uniform_profile(x, z) -> tuple[float, float, np.ndarray]:
    """(x0, dx, heights) of a profile on a uniform grid: the profile itself when its samples
    are uniform (to UNIFORM_TOL), else resampled by linear interpolation at its median
    spacing (its resolution).  ``x`` strictly increasing [m]."""
    x, z = np.asarray(x, float), np.asarray(z, float)
    if x.size < 2 or np.any(np.diff(x) <= 0.0):
        raise ValueError("terrain profile: x must hold >= 2 strictly increasing samples")
    dx = float(np.median(np.diff(x)))
    n = int(round((x[-1] - x[0]) / dx)) + 1
    grid = x[0] + dx * np.arange(n)
    if n == x.size and np.allclose(grid, x, rtol=0.0, atol=UNIFORM_TOL * dx):
        return float(x[0]), dx, z.copy()
    return float(x[0]), dx, np.interp(grid, x, z)


def _planar_base(parent: mujoco.MjSpec, spec: HopperSpec, inertials: dict):
    mass, _, inertia = inertials["base_link"]
    base = parent.worldbody.add_body(name="base_link", mass=mass, inertia=list(inertia),
                                     pos=[0.0, 0.0, 0.0])  # slide positions = world x, z
    base.explicitinertial = True  # the URDF's mass, not the body geom's volume
    base.add_joint(name="base_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    base.add_joint(name="base_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    base.add_geom(name="body", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.075 * spec.rest_length,
                  0, 0], rgba=[0.9, 0.2, 0.2, 1.0])
    return base


def _leg(parent: mujoco.MjSpec, base, spec: HopperSpec, inertials: dict):
    """Attach the URDF's leg under ``base`` with the stated (rescaled) masses."""
    child = mujoco.MjSpec.from_file(spec.urdf)
    base.add_frame().attach_body(child.body("leg_link"), "", "")  # the URDF's own names
    scale = spec.leg_mass_fraction * inertials["base_link"][0] / leg_mass(spec.urdf)
    L = spec.rest_length
    for name in LEG_LINKS:
        m, com, inertia = inertials[name]
        body = parent.body(name)
        body.explicitinertial = True
        body.mass = m * scale
        body.ipos = [c * L for c in com]
        body.fullinertia = [*(v * scale * L * L for v in inertia), 0.0, 0.0, 0.0]
    parent.body("leg_link").add_geom(
        name="upper_leg", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, -0.5 * L],
        size=[0.02 * L, 0, 0], contype=0, conaffinity=0, rgba=[0.3, 0.3, 0.8, 1.0])
    toe = parent.body("toe_link")
    toe.add_geom(name="lower_leg", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                 fromto=[0, 0, 0.04 * L, 0, 0, 0.45 * L], size=[0.012 * L, 0, 0], contype=0,
                 conaffinity=0, rgba=[0.6, 0.6, 0.9, 1.0])
    foot = [g for g in parent.geoms if g.parent.name == "toe_link" and g.name == ""][0]
    foot.name = "toe"
    foot.friction = [spec.friction, 0.005, 1e-4]
    foot.solref = [spec.contact_timeconst, spec.contact_dampratio]
    foot.condim = 3
    toe.add_site(name="toe_touch", pos=list(foot.pos), size=[1.5 * foot.size[0], 0, 0])
    parent.add_exclude(bodyname1="base_link", bodyname2="toe_link")


def _spring_and_actuators(parent: mujoco.MjSpec, spec: HopperSpec):
    leg, act = parent.joint("leg"), parent.joint("leg_actuator")
    leg.damping = [spec.damping, 0.0, 0.0]  # linear damper across the whole leg length
    act.armature = spec.reflected_mass
    tendon = parent.add_tendon(name="leg_spring", stiffness=spec.stiffness,
                               springlength=[spec.rest_length, spec.rest_length])
    tendon.wrap_joint("leg", 1.0)
    tendon.wrap_joint("leg_actuator", -1.0)
    w = 2.0 * math.pi * spec.servo_bandwidth
    m_servo = spec.reflected_mass + parent.body("actuator_link").mass
    servo = parent.add_actuator(name="leg_actuator", target="leg_actuator",
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
    servo.set_to_position(kp=m_servo * w * w, kv=2.0 * m_servo * w)
    servo.ctrllimited, servo.ctrlrange = True, list(act.range)
    servo.forcelimited, servo.forcerange = True, [-act.actfrcrange[1] or -1e4,
                                                  act.actfrcrange[1] or 1e4]
    hip = parent.add_actuator(name="hip", target="hip", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    hip.set_to_motor()
    hip.ctrllimited, hip.ctrlrange = True, [-spec.tau_max, spec.tau_max]


def _sensors(parent: mujoco.MjSpec):
    J = mujoco.mjtObj.mjOBJ_JOINT
    for name in (*JOINTS, *BASE_JOINTS):
        parent.add_sensor(name=f"{name}_pos", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                          objtype=J, objname=name)
        parent.add_sensor(name=f"{name}_vel", type=mujoco.mjtSensor.mjSENS_JOINTVEL,
                          objtype=J, objname=name)
    parent.add_sensor(name="hip_torque", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                      objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname="hip")
    parent.add_sensor(name="toe_touch", type=mujoco.mjtSensor.mjSENS_TOUCH,
                      objtype=mujoco.mjtObj.mjOBJ_SITE, objname="toe_touch")


def _ground(parent: mujoco.MjSpec, spec: HopperSpec, profile):
    """Plane (level ground) or height field (a profile (x, z) that is not level)."""
    common = {"friction": [spec.friction, 0.005, 1e-4], "rgba": [0.55, 0.5, 0.45, 1.0]}
    x, z = profile if profile is not None else ([-1.0, 1.0], [0.0, 0.0])
    z = np.asarray(z, float)
    if np.all(z == z[0]):
        parent.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                  size=[0, 0, 1], pos=[0, 0, float(z[0])], **common)
        return
    x0, dx, h = uniform_profile(x, z)
    lo, hi = float(h.min()), float(h.max())
    half = 0.5 * dx * (h.size - 1)
    parent.add_hfield(name="terrain", size=[half, 0.5, hi - lo, 0.1 * spec.rest_length],
                      nrow=2, ncol=int(h.size), userdata=list(np.tile((h - lo) / (hi - lo), 2)))
    parent.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_HFIELD,
                              hfieldname="terrain", pos=[x0 + half, 0, lo], **common)
    far = 1e3 * spec.rest_length  # level beyond the ends (the profile's contract)
    for name, end, sign in (("ground_before", x0, -1.0), ("ground_after", x0 + 2 * half, 1.0)):
        height = float(h[0] if sign < 0 else h[-1])
        parent.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
                                  size=[far, 0.5, spec.rest_length],
                                  pos=[end + sign * far, 0, height - spec.rest_length], **common)


def _scene(parent: mujoco.MjSpec, spec: HopperSpec):
    parent.option.timestep = spec.timestep
    parent.option.gravity = [0.0, 0.0, -spec.gravity]
    parent.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    parent.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC  # Coulomb's cone (the pyramid's
    # approximation let the loaded toe's contact open mid-stance)
    parent.visual.global_.offwidth, parent.visual.global_.offheight = 1920, 1080
    parent.worldbody.add_light(pos=[0, -3, 4], dir=[0, 0.6, -0.8],
                               type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    parent.worldbody.add_camera(name="track", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                                pos=[0, -4.0 * spec.rest_length, 1.0 * spec.rest_length],
                                xyaxes=[1, 0, 0, 0, 0, 1])


def build_spec(spec: HopperSpec = HopperSpec(), profile=None) -> mujoco.MjSpec:
    """The MjSpec of the hopper on the ground ``profile`` ((x, z) arrays [m], None: z = 0)."""
    for name in ("mass", "rest_length", "stiffness", "gravity", "timestep", "servo_bandwidth",
                 "reflected_mass", "tau_max", "contact_timeconst", "contact_dampratio"):
        if not getattr(spec, name) > 0.0:
            raise ValueError(f"{name} must be > 0, got {getattr(spec, name)!r}")
    if not 0.0 < spec.leg_mass_fraction <= 1.0:
        raise ValueError(f"leg_mass_fraction must be in (0, 1], got {spec.leg_mass_fraction}")
    inertials = urdf_inertials(spec.urdf)
    parent = mujoco.MjSpec()
    parent.modelname = "mdslip_hopper"
    base = _planar_base(parent, spec, inertials)
    _leg(parent, base, spec, inertials)
    _spring_and_actuators(parent, spec)
    _sensors(parent)
    _ground(parent, spec, profile)
    _scene(parent, spec)
    return parent


def build_model(spec: HopperSpec = HopperSpec(), profile=None) -> mujoco.MjModel:
    """The compiled MuJoCo model (see the module docstring)."""
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(_quiet_attach(previous))
    try:
        with warnings.catch_warnings():  # no prefix: the URDF's joint names are the contract's
            warnings.filterwarnings("ignore", "Attaching a spec with an empty prefix")
            return build_spec(spec, profile).compile()
    finally:
        mujoco.set_mju_user_warning(previous)


def _quiet_attach(previous):
    """MuJoCo's warning handler without the empty-prefix note of our attach (which MuJoCo
    also appends to MUJOCO_LOG.TXT in the working directory)."""
    def handler(text):
        if "empty prefix" not in text:
            (previous or print)(text)
    return handler


def ground_heights(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(x, z) [m] of the compiled height field's samples (the first row)."""
    g = model.geom("ground")
    hid = int(model.geom_dataid[g.id])
    size, ncol = model.hfield_size[hid], int(model.hfield_ncol[hid])
    start = int(model.hfield_adr[hid])
    x = g.pos[0] - size[0] + 2.0 * size[0] * np.arange(ncol) / (ncol - 1)
    return x, g.pos[2] + size[2] * model.hfield_data[start:start + ncol]
