"""Which plant the ``stack`` job hops on: the analytic ``simulator`` (default) or MuJoCo.

``stack --plant mujoco`` replaces the ``simulator`` node by ``mujoco_driver``
(:mod:`mdslip_ros.mujoco_driver_node`), which speaks only the ros2_control contract: the
controller's forward command streams in, the driver's topics out.  The job's options map to
the same parameters (initial apex, rate, strides, terrain wait); ``--friction`` and
``--leg-mass`` set the driver's ``friction`` and ``leg_mass_fraction``; ``--video FILE``
renders the run offscreen (:mod:`mdslip_ros.mujoco_video`).  MuJoCo is imported only when
asked for, so the default job needs no ``mujoco`` install.
"""
from __future__ import annotations

from .command_guard_node import CommandGuard

PLANTS = ("analytic", "mujoco")
#: plant -> node name in the stack (its params-file key)
PLANT_NODE = {"analytic": "simulator", "mujoco": "mujoco_driver"}


def add_arguments(ap):
    """The plant options of ``stack``."""
    ap.add_argument("--plant", choices=PLANTS, default="analytic", help="the hopper the stack "
                    "drives: the analytic simulator (default) or MuJoCo (urdf/hopper.urdf "
                    "behind the ros2_control command streams)")
    ap.add_argument("--friction", type=float, help="MuJoCo toe friction coefficient mu "
                    "(default 0.8)")
    ap.add_argument("--leg-mass", type=float, help="MuJoCo leg mass as a fraction of the body "
                    "(default 0.05)")
    ap.add_argument("--video", help="MuJoCo: write an offscreen rendering of the run (.mp4 or "
                    ".gif)")


def check(a) -> str | None:
    """Why the plant options of ``a`` cannot run, or None."""
    if a.plant != "mujoco" and (a.friction is not None or a.leg_mass is not None or a.video):
        return "--friction, --leg-mass and --video need --plant mujoco"
    if a.video and not a.video.lower().endswith((".mp4", ".gif")):
        return f"--video {a.video}: the file must end in .mp4 or .gif"
    return None


def node_classes(nodes: dict, plant: str | None) -> dict:
    """``nodes`` (name -> class, with ``simulator``) with the plant's node in its place;
    ``plant`` None: no plant node (an external driver)."""
    out = {k: v for k, v in nodes.items() if k != "simulator"}
    if plant == "mujoco":
        from .mujoco_driver_node import MujocoDriver
        out["mujoco_driver"] = MujocoDriver
        out["command_guard"] = CommandGuard  # the only publisher of the streams (issue 18)
    elif plant is not None:
        out["simulator"] = nodes["simulator"]
    return out


#: job defaults on the MuJoCo plant: in lockstep the driver counts one message per stream as
#: a sample's answer (the streams carry no stamp), so the controller's steady-clock watchdog,
#: whose safe command would answer a sample the controller has not, waits out any stall of a
#: busy machine; the command guard needs no such default: under use_sim_time it takes over by
#: stamps alone (command_timeout of sim time), never on a wall-clock stall.  A real robot
#: keeps its own watchdogs.
MUJOCO_DEFAULTS = {"stance_controller": {"watchdog_timeout": 30.0}}


def plant_params(per_node: dict, plant: str, a=None, defaults: bool = False) -> dict:
    """Per-node parameters with the simulator's moved to the plant's node, plus the MuJoCo
    options of ``a`` (and, with ``defaults``, MUJOCO_DEFAULTS)."""
    out = {k: dict(v) for k, v in per_node.items()}
    name = PLANT_NODE[plant]
    if name != "simulator":
        if defaults:
            for node, values in MUJOCO_DEFAULTS.items():
                out.setdefault(node, {}).update(values)
        out[name] = dict(out.pop("simulator", {}))
        if a is not None and a.friction is not None:
            out[name]["friction"] = a.friction
        if a is not None and a.leg_mass is not None:
            out[name]["leg_mass_fraction"] = a.leg_mass
    return out


def attach_video(stack, a):
    """Start the offscreen video of ``a.video`` on the stack's MuJoCo driver; the writer."""
    if not a.video:
        return None
    from .mujoco_video import VideoWriter
    video = VideoWriter(a.video)
    video.prepare(stack.simulator.hopper)
    stack.simulator.frame_hook = video.frame
    return video
