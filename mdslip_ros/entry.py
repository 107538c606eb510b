"""The shared ``main()`` body of the node executables (ros2 demo_nodes_py style)."""
from __future__ import annotations

import sys

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor

from . import paramfile


def run(node_cls, args=None) -> int:
    """Create ``node_cls()``, spin it on an EventsExecutor until Ctrl-C / SIGTERM (rclpy
    shuts the context down) or, if the node has a ``finished`` future (the simulator's
    ``max_strides``), until that completes.  Returns the exit status (1 if the node could
    not be created)."""
    if not paramfile.args_ok(node_cls.__name__, sys.argv if args is None else args):
        return 1
    try:
        rclpy.init(args=args)
    except RCLError as e:  # ROS arguments rcl refuses
        print(f"{node_cls.__name__}: {e}", file=sys.stderr)
        return 1
    node, status = None, 0
    from rclpy.parameter import Parameter
    overrides = [Parameter(k, value=v) for k, v in paramfile.cli_parameters(
        sys.argv if args is None else args).items()]
    try:
        try:
            node = node_cls(parameter_overrides=overrides)
        except (ValueError, ParameterException) as e:  # refused parameters, range named
            print(f"{node_cls.__name__}: {e}", file=sys.stderr)
            return 1
        executor = EventsExecutor()
        executor.add_node(node)
        finished = getattr(node, "finished", None)
        # short spins so that the SIGINT/SIGTERM shutdown of the context is seen
        while rclpy.ok() and not (finished is not None and finished.done()):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
