"""In-process integration tests: the real nodes on an EventsExecutor, checked against physics
and against mdslip_core's own closed loop (``run_closed_loop``)."""
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros

from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from mdslip_core import MDSLIP, SLIP, TDSLIP, Apex  # noqa: E402
from mdslip_core.analysis.deadbeat import DeadbeatPlanner, run_closed_loop, tracking_errors  # noqa: E402
from mdslip_core.terrain import paper_terrain  # noqa: E402
from mdslip_core.units import RobotParams  # noqa: E402
from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros import topics  # noqa: E402
from mdslip_ros.apex_planner_node import ApexPlanner  # noqa: E402
from mdslip_ros.simulator_node import Simulator  # noqa: E402
from mdslip_ros.stack import Stack  # noqa: E402
from mdslip_ros.stance_controller_node import StanceController  # noqa: E402

from .ros_procs import spin_until  # noqa: E402

P = RobotParams()                                    # k = 36, c = 0.96, r0 = 1 m
SMALL = RobotParams.from_dimensionless(36.0, 0.96, rest_length=0.5)  # shorter strides in SI
TINY = RobotParams.from_dimensionless(36.0, 0.96, mass=2.0, rest_length=0.25)
TARGET, APEX0 = Apex(1.1, 1.0), Apex(1.15, 0.9)      # dimensionless


def robot(p: RobotParams) -> dict:
    return {"mass": p.mass, "rest_length": p.rest_length, "stiffness": p.stiffness,
            "damping": p.damping, "gravity": p.gravity}


def stack_params(p, rate, strides, terrain=None, target=TARGET, apex0=APEX0, **sim):
    terrain = {"terrain": "flat"} if terrain is None else {
        "terrain": "paper", "terrain_number": terrain, "profile_length": 40.0}
    return {"terrain": terrain,
            "apex_planner": {"target_z": cv.si(target.z, "length", p),
                             "target_xdot": cv.si(target.ydot, "velocity", p)},
            "simulator": {"control_rate": rate, "max_strides": strides,
                          "initial_apex_z": cv.si(apex0.z, "length", p),
                          "initial_apex_xdot": cv.si(apex0.ydot, "velocity", p), **sim}}


def run_stack(ctx, p, rate, strides, model="MDSLIP", planner=None, **kw):
    """Run the in-process stack to ``strides`` apexes.  The start waits for the terrain and
    the lockstep waits for every answer (generous wall-time limits, so a busy machine never
    changes the run); a lockstep timeout fails the test."""
    kw = {"lockstep_timeout": 120.0, "terrain_timeout": 120.0, **kw}
    params = stack_params(p, rate, strides, **kw)
    params["apex_planner"].update(planner or {})
    st = Stack(params, robot=robot(p), model=model, context=ctx)
    try:
        apexes = st.run(timeout=1200.0)
        sim = st.simulator
        assert sim.done, f"stack not finished: {len(apexes)} of {strides + 1} apexes"
        counts = dict(sim.diag.counts)
        assert "lockstep_timeout" not in counts, f"a lockstep sample went unanswered: {counts}"
        return apexes, sim.falls, counts
    finally:
        st.close()


def rel_dev(ros, core):
    """Largest relative deviation of apex z and ydot between two apex sequences."""
    assert len(ros) == len(core)
    return max(max(abs(a.z - b.z) / b.z, abs(a.ydot - b.ydot) / b.ydot)
               for a, b in zip(ros, core, strict=True))


# -- agreement with the core closed loop -----------------------------------------------------
@pytest.fixture(scope="module")
def core_run():
    m = MDSLIP(TINY.k, TINY.c)
    run = run_closed_loop(m, DeadbeatPlanner(m, TARGET), APEX0, 20)
    assert run.ok
    return run


def test_lockstep_10khz_matches_core_closed_loop(ctx, core_run):
    apexes, falls, _ = run_stack(ctx, TINY, 10000.0, 20)
    assert falls == 0 and len(apexes) == 21
    assert rel_dev(apexes, core_run.apexes) <= 1e-3


def test_lockstep_1khz_deviation_is_first_order(ctx, core_run):
    """Zero-order hold at 1 kHz: the deviation grows ~10x from 10 kHz (measured 1.9e-3)."""
    apexes, falls, _ = run_stack(ctx, TINY, 1000.0, 20)
    assert falls == 0
    dev = rel_dev(apexes, core_run.apexes)
    assert 2e-4 < dev < 5e-3


NOISY = {"noise_position_std": 1e-4, "noise_velocity_std": 1e-3, "noise_seed": 7}


def bits(apexes) -> list:
    return [(float(a.z).hex(), float(a.ydot).hex(), float(a.y).hex()) for a in apexes]


def test_lockstep_is_deterministic_with_seeded_noise(ctx):
    """Two runs in one process give bit-identical apexes (the same node classes, module
    state and caches are reused by the second run)."""
    runs = [bits(run_stack(ctx, P, 1000.0, 4, **NOISY)[0]) for _ in range(2)]
    assert runs[0] == runs[1]
    clean = run_stack(ctx, P, 1000.0, 4)[0]
    assert runs[0][-1][0] != float(clean[-1].z).hex()  # the noise is really there


@pytest.mark.slow
def test_lockstep_is_deterministic_across_processes(ctx, tmp_path):
    """A fresh process (own DDS participant, cold caches) gives the same bits as this one."""
    import json
    import os
    import subprocess
    import sys
    script = ("import json, rclpy;"
              "from test.ros.test_ros_nodes import run_stack, bits, P, NOISY;"
              "c = rclpy.Context(); rclpy.init(context=c);"
              "print(json.dumps(bits(run_stack(c, P, 1000.0, 4, **NOISY)[0])))")
    root = str(Path(__file__).resolve().parents[2])  # the test package's parent
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path, stdin=subprocess.DEVNULL, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    other = [tuple(a) for a in json.loads(out.stdout.strip().splitlines()[-1])]
    assert other == bits(run_stack(ctx, P, 1000.0, 4, **NOISY)[0])


def _profile(p, terrain_number):
    """Paper terrain ``terrain_number`` sampled every 0.05 r0 over 40 r0 (a Path)."""
    y = [0.05 * i for i in range(801)]
    return cv.profile_msg(y, paper_terrain(terrain_number).height(y), 0, p)


def test_blind_plans_do_not_depend_on_when_the_terrain_arrives(ctx):
    """The profile arriving between two apexes keeps the planner's warm start: the plans are
    bit-identical to those of a planner that had the profile from the start.  (It used to
    rebuild the planner, so a late profile changed the second plan in its last digits.)"""
    apexes = [cv.apex_msg(Apex(1.15, 0.9 + 0.01 * i), 1000 * (i + 1), P) for i in range(3)]
    plans = []
    for late in (False, True):
        node = ApexPlanner(f"planner_{int(late)}", context=ctx, parameter_overrides=[
            Parameter("target_z", value=1.1), Parameter("target_xdot", value=cv.si(
                1.0, "velocity", P))])
        try:
            if not late:
                node._on_terrain(_profile(P, 3))
            for i, msg in enumerate(apexes):
                if late and i == 1:
                    node._on_terrain(_profile(P, 3))
                node._on_apex(msg)
            plans.append([(q.theta_td.hex(), *(float(v).hex() for v in q.controls.values()))
                          for _, q in node.plans])
        finally:
            node.destroy_node()
    assert len(plans[0]) == 3 and plans[0] == plans[1]


def test_terrain_planner_defers_an_apex_until_the_profile_arrives(ctx):
    node = ApexPlanner(context=ctx, parameter_overrides=[
        Parameter("planner_mode", value="terrain"), Parameter("target_z", value=1.1),
        Parameter("target_xdot", value=cv.si(1.0, "velocity", P))])
    try:
        node._on_apex(cv.apex_msg(Apex(1.15, 0.9), 1000, P))
        assert node.plans == [] and node.diag.counts["plan"] == 1  # deferred, reported
        node._on_terrain(_profile(P, 3))
        assert len(node.plans) == 1 and node.plans[0][1].ok  # answered on the real terrain
        assert node.planner.predict_terrain is node.terrain
    finally:
        node.destroy_node()


# -- hopping on the paper terrains ---------------------------------------------------------
@pytest.mark.parametrize("terrain", [3, 6])
def test_deadbeat_keeps_hopping_on_paper_terrain(ctx, terrain):
    """12 strides at 1 kHz, no falls.  Blind planner: P_a within 0.3 points of the core's own
    closed loop on the exact terrain (0.41 % / 0.17 % on terrains 3 / 6) and below 1 %;
    terrain-aware planner: P_a below 0.3 % (0 in the core; what is left is the 1 kHz ZOH
    error, ~0.1-0.2 %, which on these mild terrains is as large as the blind planner's)."""
    target = Apex(1.3, 1.5)
    m = MDSLIP(SMALL.k, SMALL.c)
    exact = paper_terrain(terrain)
    core = run_closed_loop(m, DeadbeatPlanner(m, target), target, 12, terrain=exact)
    errs = {}
    for mode in ("blind", "terrain"):
        apexes, falls, _ = run_stack(ctx, SMALL, 1000.0, 12, terrain=terrain, target=target,
                                     apex0=target, planner={"planner_mode": mode})
        assert falls == 0 and len(apexes) == 13
        errs[mode] = tracking_errors(apexes[1:], target)["P_a"]
    assert abs(errs["blind"] - core.P_a) < 0.3 and errs["blind"] < 1.0
    assert errs["terrain"] < 0.3


@pytest.mark.parametrize("model, controls", [("TDSLIP", {"fixed_alpha": 0.2}),
                                             ("SLIP", {}), ("MDSLIP", {"fixed_C0": 0.05})])
def test_open_loop_models_match_core_apex_map(ctx, model, controls):
    """Fixed-controls (open-loop) mode for each model: the ROS apexes follow the core's
    apex map iterated with the same controls (1 kHz ZOH; TD-SLIP ramp, passive SLIP)."""
    apex0 = Apex(1.5, 1.2)
    theta = MDSLIP(P.k, P.c).symmetric_theta_td(apex0)
    m = {"TDSLIP": TDSLIP, "SLIP": SLIP, "MDSLIP": MDSLIP}[model](P.k, P.c)
    si_q = {"fixed_alpha": ("alpha", "power"), "fixed_C0": ("C0", "velocity")}
    core_ctrl = {si_q[k][0]: v for k, v in controls.items()}
    ros_ctrl = {k: cv.si(v, si_q[k][1], P) for k, v in controls.items()}
    apexes = [apex0]
    for _ in range(3):
        res = m.apex_map(apexes[-1], theta, **core_ctrl)
        assert res.ok
        apexes.append(res.apex)
    ros, falls, _ = run_stack(ctx, P, 1000.0, 3, model=model, apex0=apex0, planner={
        "planner_mode": "fixed", "fixed_theta_td": theta, **ros_ctrl})
    assert falls == 0
    assert rel_dev(ros, apexes) < 3e-3


# -- faults: falls, reset, saturation ---------------------------------------------------------
def test_fall_is_detected_and_reset(ctx):
    """Open loop with a touchdown angle that cannot support the body: falls in stance,
    resets, goes on; the controller follows the reset (the post-reset apex is answered
    without a lockstep timeout)."""
    _, falls, counts = run_stack(ctx, P, 500.0, 3, planner={"planner_mode": "fixed",
                                                            "fixed_theta_td": 1.2})
    assert falls == 3 and counts["fall"] == 3
    assert "lockstep_timeout" not in counts


def test_fall_at_an_apex_resets_with_a_newer_stamp(ctx):
    """An apex whose toe is already below the ground (APEX_BELOW_TOUCHDOWN) falls at the apex
    itself; the reset apex is stamped one control period later, so the planner answers it
    and sim time moves on (it used to be dropped as 'not newer': a lockstep timeout per
    fall, sim time stuck).  run_stack fails on any lockstep timeout."""
    apexes, falls, counts = run_stack(ctx, P, 1000.0, 3, apex0=Apex(0.9, 0.5),
                                      planner={"planner_mode": "fixed", "fixed_theta_td": 0.0})
    assert falls == 3 and counts["fall"] == 3 and len(apexes) == 4


def test_torque_saturation_is_reported(ctx):
    apexes, _, counts = run_stack(ctx, P, 1000.0, 2, apex0=Apex(1.2, 0.6), tau_max=0.5)
    assert counts.get("saturation", 0) >= 1


def test_reset_service(ctx):
    sim = Simulator(context=ctx, parameter_overrides=[Parameter("terrain_timeout", value=0.0)])
    client_node = Node("client", context=ctx)
    ex = EventsExecutor(context=ctx)
    for n in (sim, client_node):
        ex.add_node(n)
    try:
        cli = client_node.create_client(Trigger, topics.RESET_SERVICE)
        assert spin_until(ex, cli.service_is_ready, 60), f"{topics.RESET_SERVICE} never appeared"
        future = cli.call_async(Trigger.Request())
        assert spin_until(ex, future.done, 60), f"{topics.RESET_SERVICE} call never answered"
        assert future.result().success
        assert sim.apexes[-1] == sim.initial_apex()
    finally:
        ex.shutdown()
        sim.destroy_node()
        client_node.destroy_node()


def test_profile_terrain_equals_core_terrain(ctx):
    """The terrain the nodes rebuild from /terrain/profile matches the core terrain."""
    from mdslip_ros.terrain_node import TerrainNode
    node = TerrainNode(context=ctx, parameter_overrides=[Parameter("terrain_number", value=2)])
    try:
        terrain = cv.terrain_from_profile(node.profile, P)
        y = [0.013 * i for i in range(2000)]
        exact = paper_terrain(2).height(y)
        assert max(abs(a - b) for a, b in zip(terrain.height(y), exact, strict=True)) < 1e-3
    finally:
        node.destroy_node()


def test_real_time_mode_hops_with_latest_commands(ctx):
    """real_time_factor > 0: no lockstep waits, the latest command is applied each tick."""
    apexes, falls, counts = run_stack(ctx, SMALL, 500.0, 2, real_time_factor=4.0)
    assert falls == 0 and len(apexes) == 3
    assert "lockstep_timeout" not in counts
    assert tracking_errors(apexes[1:], TARGET)["P_a"] < 5.0


def test_config_yaml_matches_declared_parameters(ctx):
    """config/hopper.yaml sets exactly the declared parameters, all accepted by the nodes."""
    import pathlib

    import yaml

    from mdslip_ros.params import ROBOT
    from mdslip_ros.plants import node_classes
    from mdslip_ros.stack import NODES
    cfg = yaml.safe_load((pathlib.Path(__file__).parents[2] / "config/hopper.yaml").read_text())
    common = cfg["/**"]["ros__parameters"]
    assert set(common) == {s.name for s in ROBOT}
    for name, cls in {**NODES, **node_classes(NODES, "mujoco")}.items():  # and the MuJoCo plant
        own = cfg[f"/**/{name}"]["ros__parameters"]  # any namespace
        node = cls(name, context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in {**common, **own}.items()])
        try:
            declared = {n for n in node._parameters if not n.startswith("qos_overrides.")} - {
                "use_sim_time", "start_type_description_service"}
            robot = declared & set(common)  # the guard holds no model: no robot block
            assert robot in (set(), set(common)), name
            assert declared == robot | set(own)
        finally:
            node.destroy_node()


def test_csv_terrain_node(ctx, tmp_path):
    """A CSV profile in metres is published (scaled by r0) and rebuilt identically."""
    from mdslip_ros.terrain_node import TerrainNode
    path = tmp_path / "bump.csv"
    path.write_text("y,z\n0.0,0.0\n1.0,0.1\n2.0,0.0\n")
    node = TerrainNode(context=ctx, parameter_overrides=[
        Parameter("terrain", value="csv"), Parameter("csv_path", value=str(path)),
        Parameter("rest_length", value=0.5), Parameter("profile_length", value=4.0)])
    try:
        p = node.p
        terrain = cv.terrain_from_profile(node.profile, p)
        for y_m, z_m in ((0.5, 0.05), (1.0, 0.1), (1.5, 0.05), (3.0, 0.0), (-1.0, 0.0)):
            z = float(terrain.height(cv.core(y_m, "length", p)))
            assert cv.si(z, "length", p) == pytest.approx(z_m, abs=1e-12)
    finally:
        node.destroy_node()


def test_stack_main_job_writes_outputs(tmp_path):
    """The README job end to end: exit 0, apex CSV, PNG and (recorder present) a bag."""
    from mdslip_ros.stack import main
    out = tmp_path / "run"
    status = main(["--terrain", "2", "--strides", "2", "--target-z", "1.2",
                   "--target-ydot", "3.13", "--rate", "500", "--out", str(out)])
    assert status == 0
    rows = (out / "apexes.csv").read_text().splitlines()
    assert rows[0] == "stride,x_m,z_m,xdot_mps" and len(rows) == 4
    assert (out / "apex_tracking.png").stat().st_size > 0
    try:
        import mdslip_ros.recorder_node  # noqa: F401
    except ImportError:
        return
    assert (out / "bag" / "metadata.yaml").exists()


def test_a_controller_started_after_the_first_plan_still_gets_it(ctx):
    """Plans are latched (TRANSIENT_LOCAL): a plan published before the controller exists
    reaches it when it starts (the first plan used to miss a late controller)."""
    from rclpy.node import Node
    planner = Node("early_planner", context=ctx)
    pub = planner.create_publisher(topics.TYPES[topics.PLAN], topics.PLAN,
                                   topics.qos(topics.PLAN))
    plan = cv.plan_msg("MDSLIP", 0.31, {"C0": 0.05, "C1": 0.0}, 5_000, P)
    pub.publish(plan)
    ctrl = StanceController(context=ctx)
    ex = EventsExecutor(context=ctx)
    ex.add_node(planner)
    ex.add_node(ctrl)
    try:
        assert spin_until(ex, lambda: ctrl.theta_td == pytest.approx(0.31), 60)
        assert ctrl.controls == cv.plan_from_msg(plan, "MDSLIP", P)[1]
    finally:
        ex.shutdown()
        ctrl.destroy_node()
        planner.destroy_node()
