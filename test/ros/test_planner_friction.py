"""apex_planner parameter ``friction`` (issue 19): contact-feasible plans, 0 = off."""
import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from mdslip_core import MDSLIP, Apex, Failure  # noqa: E402
from mdslip_core.units import RobotParams  # noqa: E402
from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros.apex_planner_node import ApexPlanner  # noqa: E402

P = RobotParams()  # k = 36, c = 0.96, r0 = 1 m
MODEL = MDSLIP(36.0, 0.96)


def test_friction_makes_the_planner_return_only_feasible_plans(ctx):
    """friction 0.8: the node's planner runs with mu = 0.8 and each plan's predicted
    stance (flat ground, the blind planner's assumption) keeps |T| <= mu N, where the same
    plan is checked by the map with mu; friction 0 (default) is the paper's planner."""
    planner = ApexPlanner(context=ctx, parameter_overrides=[Parameter("friction", value=0.8)])
    try:
        assert planner.planner.mu == 0.8
        apex = Apex(1.2, 1.5)
        planner._on_apex(cv.apex_msg(apex, 5_000, P))
        seen, plan = planner.plans[-1]
        assert plan is not None and plan.theta_td == plan.theta_td
        res = MODEL.apex_map(Apex(seen.z, seen.ydot), plan.theta_td, mu=0.8, **plan.controls)
        assert res.ok and res.failure == Failure.NONE
    finally:
        planner.destroy_node()
    default = ApexPlanner(context=ctx)
    try:
        assert default.planner.mu is None
    finally:
        default.destroy_node()


def test_negative_friction_is_refused_with_the_range(ctx):
    with pytest.raises(InvalidParameterValueException, match="Min: 0.0"):
        ApexPlanner(context=ctx, parameter_overrides=[Parameter("friction", value=-0.5)])


def test_a_target_whose_gait_needs_more_friction_is_refused_naming_it(ctx):
    """The README's target (1.5 m, 6.89 m/s): its periodic MD-SLIP gait needs |T/N| up to
    1.17, so friction 0.8 refuses it at configure, naming the friction needed; 1.2 takes it."""
    target = [Parameter("target_z", value=1.5), Parameter("target_xdot", value=6.891)]
    with pytest.raises(ValueError, match=r"needs friction mu >= 1\.17.*friction is 0\.8"):
        ApexPlanner(context=ctx, parameter_overrides=target + [Parameter("friction", value=0.8)])
    node = ApexPlanner(context=ctx, parameter_overrides=target + [Parameter("friction", value=1.2)])
    try:
        assert node.active and node.planner.mu == 1.2
    finally:
        node.destroy_node()
