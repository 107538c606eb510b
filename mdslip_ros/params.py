"""Declared, described, range-checked node parameters.

Each node lists :class:`Spec` entries; :func:`declare` declares them with an
``rcl_interfaces`` descriptor (FloatingPointRange / IntegerRange, read-only
flag) so rclpy itself refuses an out-of-range value at start-up
(``InvalidParameterValueException``) and on set (unsuccessful result), with a
message naming the range.  String choices are checked by :func:`choice_guard`.
"""
from __future__ import annotations

from dataclasses import dataclass

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)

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
    Spec("mass", _DEFAULT.mass, "body mass m [kg]", 1e-3, 1e4, read_only=True),
    Spec("rest_length", _DEFAULT.rest_length, "leg rest length r0 [m]", 1e-3, 100.0,
         read_only=True),
    Spec("stiffness", _DEFAULT.stiffness, "leg spring stiffness k_bar [N/m] (default: k = 36)",
         1e-3, 1e9, read_only=True),
    Spec("damping", _DEFAULT.damping, "leg damping c_bar [N s/m] (default: c = 0.96)",
         0.0, 1e7, read_only=True),
    Spec("gravity", _DEFAULT.gravity, "gravitational acceleration g [m/s^2]", 1e-3, 100.0,
         read_only=True),
)
MODEL = Spec("model", "MDSLIP", "hopper model", choices=("MDSLIP", "TDSLIP", "SLIP"),
             read_only=True)


def declare(node, specs) -> dict:
    """Declare ``specs`` on ``node``; returns {name: value}.  Installs the choice guard."""
    out = {}
    for s in specs:
        out[s.name] = node.declare_parameter(s.name, s.default, s.descriptor()).value
        if s.choices and out[s.name] not in s.choices:
            raise ValueError(f"parameter {s.name} must be one of {list(s.choices)}, "
                             f"got {out[s.name]!r}")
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


def make_model(name: str, p: RobotParams):
    """The core model of ``name`` with the robot's dimensionless k, c (core registry)."""
    from mdslip_core.models import make_model as core_model
    return core_model(name, p.k, p.c)


def declare_model_node(node, specs):
    """Declare ``specs`` on a node running a core model: (cfg, robot params, model name, model)."""
    cfg = declare(node, specs)
    p = robot_params(cfg)
    return cfg, p, cfg["model"], make_model(cfg["model"], p)
