"""Section 5 campaigns: open loop (Tables 4-6), deadbeat (Table 7, Fig 14), DoA, energy.

Everything is dimensionless (Table 1).  Models are named ``SLIP`` (conservative,
c = 0, as the paper's SLIP), ``TD-SLIP`` and ``MD-SLIP`` (both k = 36, c = 0.96).
Each campaign is a picklable *task* on a chunk of an initial-condition table,
run by :func:`mdslip_core.campaigns.runner.run_chunked`.  This module is the index of
the tasks, the tables they run on and the reductions into the paper's tables; they
live in ``common``, ``open_loop``, ``gaits``, ``closed_loop``,
``doa_energy`` and ``fig14``.

Failure codes are :class:`mdslip_core.state.Failure` values, plus
:data:`NO_FIXED_POINT` (-1) for an initial condition whose model has no
fixed-point controls (counted as a failure in Tables 4-6).
"""
from mdslip_core.campaigns.closed_loop import (  # noqa: F401
    PLANNER_MODES,
    closed_loop,
    deadbeat_summary,
    deadbeat_table,
    deadbeat_task,
    tracking_errors_rows,
)
from mdslip_core.campaigns.common import (  # noqa: F401
    CONTROL_NAMES,
    DEADBEAT_TERRAINS,
    GAIT_TOL,
    MODELS,
    NO_FIXED_POINT,
    TERRAINS,
    apex_step,
    ic_grid,
    model_controls,
    simulate,
)
from mdslip_core.campaigns.doa_energy import (  # noqa: F401
    DOA_GAIT,
    doa_task,
    energy_task,
    gait_at,
)
from mdslip_core.campaigns.fig14 import (  # noqa: F401
    FIG14,
    fig14_paths,
)
from mdslip_core.campaigns.gaits import (  # noqa: F401
    GAIT_KEYS,
    gait,
    gait_controls,
    gait_controls_task,
)
from mdslip_core.campaigns.open_loop import (  # noqa: F401
    open_loop_table,
    open_loop_tables,
    open_loop_task,
)
from mdslip_core.models import PAPER_C, PAPER_K, paper_model  # noqa: F401
from mdslip_core.terrain import paper_terrain  # noqa: F401
