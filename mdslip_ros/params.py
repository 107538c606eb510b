"""Declared, described, range-checked node parameters.

Each node lists :class:`Spec` entries; :func:`declare` declares them with an
``rcl_interfaces`` descriptor (FloatingPointRange / IntegerRange, read-only
flag) so rclpy itself refuses an out-of-range value at start-up
(``InvalidParameterValueException``) and on set (unsuccessful result), with a
message naming the range.  String choices are checked by :func:`choice_guard`.

Float parameters accept integers (``-p control_rate:=500``, ``rest_length: 1`` in a
YAML file, ``set_parameters`` with an int): the integer is converted to a double
before rclpy checks the type, at start-up and on set.
"""
from __future__ import annotations

from dataclasses import dataclass

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.parameter import Parameter

from mdslip_core.limits import SI_RANGES
from mdslip_core.units import RobotParams


@dataclass(frozen=True)
class Spec:
    """One parameter: default (its type is the parameter type), unit, range, choices."""

    name: str
    default: object
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False

    @property
    def is_float(self) -> bool:
        return isinstance(self.default, float)

    def descriptor(self) -> ParameterDescriptor:
        text = self.description
        if self.choices:
            text += f" (one of {list(self.choices)})"
        d = ParameterDescriptor(description=text, read_only=self.read_only)
        if self.lo is not None:
            if isinstance(self.default, bool) or not isinstance(self.default, (int, float)):
                raise TypeError(f"range given for non-numeric parameter {self.name}")
            if isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi),
                                                step=0)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(self.lo),
                                                             to_value=float(self.hi), step=0.0)]
        return d


#: physical robot (SI); read-only because the core models are built from them
_DEFAULT = RobotParams()
ROBOT = (
    Spec("mass", _DEFAULT.mass, "body mass m [kg]", *SI_RANGES["mass"], read_only=True),
    Spec("rest_length", _DEFAULT.rest_length, "leg rest length r0 [m]",
         *SI_RANGES["rest_length"], read_only=True),
    Spec("stiffness", _DEFAULT.stiffness, "leg spring stiffness k_bar [N/m] (default: k = 36)",
         *SI_RANGES["stiffness"], read_only=True),
    Spec("damping", _DEFAULT.damping, "leg damping c_bar [N s/m] (default: c = 0.96)",
         *SI_RANGES["damping"], read_only=True),
    Spec("gravity", _DEFAULT.gravity, "gravitational acceleration g [m/s^2]",
         *SI_RANGES["gravity"], read_only=True),
)
MODEL = Spec("model", "MDSLIP", "hopper model", choices=("MDSLIP", "TDSLIP", "SLIP"),
             read_only=True)
#: joint names of the leg state and the command (a driver's own names; extra joints ignored)
JOINTS = (
    Spec("leg_joint", "leg", "prismatic leg joint in the leg state (r, rdot, leg force)",
         read_only=True),
    Spec("hip_joint", "hip", "revolute hip joint in the leg state and the command (theta, "
         "thetadot, hip torque)", read_only=True),
    Spec("leg_actuator_joint", "leg_actuator", "series leg actuator joint in the command "
         "(dr_act)", read_only=True),
)
#: lifecycle and health, on every managed node
MANAGED = (
    Spec("autostart", True, "configure and activate at start-up (false: wait for the "
         "lifecycle transitions, e.g. from the launch file)", read_only=True),
    Spec("diagnostic_period", 1.0, "period of the node's heartbeat status on /diagnostics "
         "(steady clock) [s]", 1e-3, 60.0, read_only=True),
)


def _as_double(spec: Spec, param: Parameter) -> Parameter:
    """``param`` with an integer value turned into a double if ``spec`` is a float."""
    if spec.is_float and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    return param


def declare(node, specs, defaults: dict | None = None) -> dict:
    """Declare ``specs`` on ``node``; returns {name: value}.  Installs the choice guard and
    the int -> double conversion for float parameters.

    ``defaults`` replace a Spec's default (its type is kept): the ``stack`` job's values,
    which a ``--params-file`` or ``-p`` on the command line still override."""
    defaults = defaults or {}
    by_name = {s.name: s for s in specs}
    overrides = getattr(node, "_parameter_overrides", {})
    for name, param in list(overrides.items()):
        if name in by_name:
            overrides[name] = _as_double(by_name[name], param)
    out = {}
    for s in specs:
        default = defaults.get(s.name, s.default)
        if s.is_float and isinstance(default, int) and not isinstance(default, bool):
            default = float(default)
        out[s.name] = node.declare_parameter(s.name, default, s.descriptor()).value
        if s.choices and out[s.name] not in s.choices:
            raise ValueError(f"parameter {s.name} must be one of {list(s.choices)}, "
                             f"got {out[s.name]!r}")
    node.add_pre_set_parameters_callback(
        lambda params: [_as_double(by_name[p.name], p) if p.name in by_name else p
                        for p in params])
    node.add_on_set_parameters_callback(choice_guard(specs))
    return out


def choice_guard(specs):
    """on-set callback refusing string values outside a Spec's choices."""
    choices = {s.name: s.choices for s in specs if s.choices}

    def check(params):
        for p in params:
            if p.name in choices and p.value not in choices[p.name]:
                return SetParametersResult(successful=False, reason=(
                    f"{p.name} must be one of {list(choices[p.name])}, got {p.value!r}"))
        return SetParametersResult(successful=True)
    return check


def robot_params(values: dict) -> RobotParams:
    """RobotParams from declared ROBOT values."""
    return RobotParams(values["mass"], values["rest_length"], values["stiffness"],
                       values["damping"], values["gravity"])


def joint_names(values: dict) -> tuple[tuple[str, str], tuple[str, str]]:
    """(state joints (leg, hip), command joints (leg_actuator, hip)) from declared JOINTS."""
    leg, hip, act = values["leg_joint"], values["hip_joint"], values["leg_actuator_joint"]
    for name, v in (("leg_joint", leg), ("hip_joint", hip), ("leg_actuator_joint", act)):
        if not v:
            raise ValueError(f"parameter {name} must be a non-empty joint name")
    if len({leg, hip}) != 2 or len({act, hip}) != 2:
        raise ValueError(f"joint names must differ: leg_joint {leg!r}, hip_joint {hip!r}, "
                         f"leg_actuator_joint {act!r}")
    return (leg, hip), (act, hip)


def make_model(name: str, p: RobotParams):
    """The core model of ``name`` with the robot's dimensionless k, c (core registry)."""
    from mdslip_core.models import make_model as core_model
    return core_model(name, p.k, p.c)
