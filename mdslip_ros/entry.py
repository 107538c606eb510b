"""The shared ``main()`` body of the node executables (ros2 demo_nodes_py style)."""
from __future__ import annotations

import signal
import sys

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

from . import paramfile


def run(node_cls, args=None) -> int:
    """Create ``node_cls()``, spin it on an EventsExecutor until Ctrl-C / SIGTERM or, if the
    node has a ``finished`` future (the simulator's ``max_strides``), until that completes.
    Returns the exit status (1 if the node could not be created).  See :func:`run_nodes`."""
    return run_nodes([node_cls], args)


def run_nodes(node_classes, args=None) -> int:
    """:func:`run` for several nodes in one process and one executor (a component
    container's job): each is created with the same ROS arguments (its own name's entries of
    a ``--params-file``), and the first ``finished`` future to complete ends the run.

    SIGINT and SIGTERM only set a flag (rclpy's own handlers are off): the loop ends, the
    node is destroyed while its context is valid, then rclpy shuts down.  (rclpy's handler
    raised KeyboardInterrupt inside whatever callback ran, which the executor logged as a
    FATAL "Exception in callback" and then "publisher's context is invalid".)"""
    label = "+".join(c.__name__ for c in node_classes)
    if not all(paramfile.args_ok(c.__name__, sys.argv if args is None else args)
               for c in node_classes):
        return 1
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as e:  # ROS arguments rcl refuses
        print(f"{label}: {e}", file=sys.stderr)
        return 1
    stop = []
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    nodes, status = [], 0
    from rclpy.parameter import Parameter
    overrides = [Parameter(k, value=v) for k, v in paramfile.cli_parameters(
        sys.argv if args is None else args).items()]
    try:
        for cls in node_classes:
            try:
                nodes.append(cls(parameter_overrides=overrides))
            except (ValueError, ParameterException) as e:  # refused parameters, range named
                print(f"{cls.__name__}: {e}", file=sys.stderr)
                return 1
        executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
        finished = [f for f in (getattr(n, "finished", None) for n in nodes) if f is not None]
        # short spins so that a SIGINT/SIGTERM is seen within 0.1 s
        while rclpy.ok() and not stop and not any(f.done() for f in finished):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return status
