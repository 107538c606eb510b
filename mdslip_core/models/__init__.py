"""The hopper models (one module each) and their one registry.

``make_model("MD-SLIP", k, c)`` builds a model by name; every spelling of a name is
accepted (``"MD-SLIP"``, ``"MDSLIP"``, ``"md_slip"``...).  :func:`paper_model` is the
paper's choice for the comparisons of Sects. 4-5: SLIP conservative (c = 0, its gaits
need energy conservation), TD-SLIP and MD-SLIP with damping ``c``.
"""
from mdslip_core.models.active_slip import ActiveSLIP
from mdslip_core.models.mdslip import MDSLIP
from mdslip_core.models.slip import SLIP, TDSLIP

REGISTRY = {"SLIP": SLIP, "TD-SLIP": TDSLIP, "MD-SLIP": MDSLIP, "ACTIVE-SLIP": ActiveSLIP}
PAPER_MODELS = ("SLIP", "TD-SLIP", "MD-SLIP")  #: the three models the paper compares
PAPER_K, PAPER_C = 36.0, 0.96                  #: Sect. 4-5 stiffness and damping
_ALIASES = {n.replace("-", ""): n for n in REGISTRY}


def canonical(name: str) -> str:
    """The registry spelling of a model name (case, '-' and '_' ignored)."""
    key = str(name).upper().replace("-", "").replace("_", "")
    if key not in _ALIASES:
        raise ValueError(f"model must be one of {tuple(REGISTRY)} (any case, with or without "
                         f"'-'), got {name!r}")
    return _ALIASES[key]


def make_model(name: str, k: float, c: float):
    """The model ``name`` with dimensionless stiffness ``k`` and damping ``c``."""
    return REGISTRY[canonical(name)](k, c)


def paper_model(name: str, k: float = PAPER_K, c: float = PAPER_C):
    """The paper's model ``name``: SLIP with c = 0, TD-SLIP and MD-SLIP with ``c``."""
    name = canonical(name)
    return make_model(name, k, 0.0 if name == "SLIP" else c)


__all__ = ["SLIP", "TDSLIP", "MDSLIP", "ActiveSLIP", "REGISTRY", "PAPER_MODELS", "canonical",
           "make_model", "paper_model"]
