"""Entry-point plumbing shared by every node: the Jazzy init/spin/shutdown pattern."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable

from etv_ros.env import prepare_ros_env


def run_node(
    make_node: Callable, args: list[str] | None = None, spin: Callable | None = None
) -> int:
    """Init rclpy, build the node, spin until Ctrl-C or shutdown, and clean up.

    ``make_node(args)`` gets the non-ROS arguments; ``spin(node, running)``, if given,
    replaces the executor (it returns once ``running()`` is false). Bad params files, bad ROS
    arguments and domain errors while building the node (bad parameters or
    files) are printed as one line, exit code 2.
    """
    prepare_ros_env()
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from etv_ros.params_file import params_file_problem

    argv = sys.argv if args is None else args
    problem = params_file_problem(list(argv))
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    stop = []

    def request_stop(signum, frame):  # a flag, not an exception: callbacks finish cleanly
        stop.append(signum)

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as exc:  # rclpy's RCLError: bad --ros-args
        print(f"error: {str(exc).splitlines()[0].split(', at /')[0]}", file=sys.stderr)
        return 2
    node = None
    try:
        node = make_node(rclpy.utilities.remove_ros_args(argv)[1:])
        settle_heap()
        if spin is not None:
            spin(node, lambda: rclpy.ok() and not stop)
        else:
            executor = make_executor()
            executor.add_node(node)
            spin_while(executor, lambda: rclpy.ok() and not stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, TypeError, OSError, ParameterException) as exc:
        print(f"error: {str(exc).strip()}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def node_main(
    prog: str,
    description: str,
    parameters: list[str],
    make_node: Callable,
    argv: list[str] | None = None,
) -> int:
    """``main()`` of a node entry point: ``--help`` explains and lists the parameters
    (with default, range and description, read from the node itself), anything else
    goes to :func:`run_node` (``--ros-args ...`` included)."""
    import argparse

    from etv_core.text import plain

    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(
        prog=prog,
        description=plain(description),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    if any(a in ("-h", "--help") for a in argv[1:]):
        # only here: building the node for its defaults turns discovery off in this process
        parser.epilog = "parameters (--ros-args -p NAME:=VALUE or --params-file FILE):\n" + (
            parameter_help(make_node, parameters)
        )
        parser.print_help()
        return 0
    return run_node(lambda rest: (parser.parse_args(rest), make_node())[1], argv)


def parameter_help(make_node: Callable, names: list[str]) -> str:
    """One line per parameter: name, default, range and description, as the node
    declares them (built once in a private context with discovery off)."""
    import os

    import rclpy
    from rclpy.context import Context

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"  # --help talks to nobody
    ctx = Context()
    rclpy.init(args=["help", "--ros-args", "--log-level", "fatal"], context=ctx)
    node = None
    try:
        node = make_node(context=ctx)
        known = [n for n in names if node.has_parameter(n)]
        descriptors = node.describe_parameters(known)
        width = max((len(n) for n in known), default=0)
        lines = []
        for name, d in zip(known, descriptors):
            value = node.get_parameter(name).value
            rng = ""
            if d.floating_point_range:
                r = d.floating_point_range[0]
                rng = f" in [{r.from_value:g}, {r.to_value:g}]"
            elif d.integer_range:
                r = d.integer_range[0]
                rng = f" in [{r.from_value}, {r.to_value}]"
            ro = ", read-only" if d.read_only else ""
            lines.append(f"  {name:<{width}}  {value!r}{rng}{ro}: {d.description}")
        return "\n".join(lines)
    except Exception as exc:  # the help must not fail on a node that cannot start
        return "  " + ", ".join(names) + f"\n  (defaults unavailable: {exc})"
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def settle_heap() -> None:
    """Collect, then freeze what start-up left (``gc.freeze``: imports, cores, design), so
    the collector's full passes during the run walk only what the run allocates: a full
    pass over the start-up heap of ``etv-run`` (about 46 000 objects) took 40-120 ms at
    load 11, tens of realtime periods; after the freeze, under 0.1 ms."""
    import gc

    gc.collect()
    gc.freeze()


def spin_while(executor, running, slice_sec: float = 0.1) -> None:
    """Spin until ``running()`` is false, checking it every ``slice_sec``: the callbacks
    run inside rclpy's C++ loop (``spin_until_future_complete`` on a future nobody
    completes), not one ``spin_once`` return to Python per event."""
    from rclpy.task import Future

    never = Future()
    while running():
        executor.spin_until_future_complete(never, timeout_sec=slice_sec)


def make_executor(context=None):
    """The suite's executor: rclpy's EventsExecutor (about 10x the message rate of
    SingleThreadedExecutor here). Its ``spin()`` never returns in rclpy 7.1.6, so
    callers loop on :func:`spin_while` (or ``spin_once(timeout_sec=...)``)."""
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)
