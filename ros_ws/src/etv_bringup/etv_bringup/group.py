"""Several suite nodes in one process, one executor: the far side of ``etv-run --processes two``.

``python -m etv_bringup.group --params DIR --nodes etv_reference etv_observer
etv_controller [--lockstep] [--waited TOPIC ...]`` builds each named node with the
parameters of ``DIR/<node>.yaml`` (the files ``etv-run`` writes for the node processes),
spins them together until SIGINT or SIGTERM and exits 0; a bad parameter or file is one
line on stderr, exit code 2. The nodes talk to each other without DDS where Fast DDS lets
the process ignore its own endpoints (:mod:`etv_ros.local_bus`); with ``--waited`` the
topics not listed (nor ``/clock``) go to DDS after each chain, behind the ones another
process waits for.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

import yaml


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m etv_bringup.group", description=__doc__)
    ap.add_argument("--params", type=Path, required=True, help="folder of <node>.yaml files")
    ap.add_argument("--nodes", nargs="+", required=True, help="node names, e.g. etv_observer")
    ap.add_argument("--lockstep", action="store_true", help="tick on /clock")
    ap.add_argument("--domain-id", type=int, default=0)
    ap.add_argument("--namespace", default="/", help="the loop's namespace (etv-run --namespace)")
    ap.add_argument(
        "--waited",
        nargs="*",
        default=None,
        help="contract topics another process's nodes wait for: sent first (with /clock); "
        "the others go to DDS after each chain (default: every topic at once)",
    )
    opts = ap.parse_args(argv)

    from etv_ros.env import prepare_ros_env

    prepare_ros_env()
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from etv_bringup.run import _node_classes, _to_ros_params, namespace_args, resolved_waited
    from etv_ros.entry import make_executor, settle_heap, spin_while
    from etv_ros.local_bus import LocalBus, ignoring_local_endpoints

    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    ctx = Context()
    ros_args = namespace_args(opts.namespace, opts.lockstep)
    rclpy.init(
        args=["etv-group", "--ros-args", *ros_args] if ros_args else None,
        context=ctx,
        domain_id=opts.domain_id,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    nodes, executor = [], None
    try:
        classes = _node_classes()
        with ignoring_local_endpoints():  # the process's first participant: the probe's
            bus = LocalBus.install(ctx)
        for name in opts.nodes:
            if name not in classes:
                raise ValueError(f"no node {name!r} (one of {', '.join(classes)})")
            doc = yaml.safe_load((opts.params / f"{name}.yaml").read_text())
            values = doc[name]["ros__parameters"]
            nodes.append(
                classes[name](
                    context=ctx, lockstep=opts.lockstep, parameter_overrides=_to_ros_params(values)
                )
            )
        if bus is not None and nodes:
            waited = None if opts.waited is None else resolved_waited(nodes[0], opts.waited)
            for node in nodes:
                for pub in node.publishers:
                    bus.attach(pub, defer=waited is not None and pub.topic_name not in waited)
        executor = make_executor(ctx)
        for node in nodes:
            executor.add_node(node)
        settle_heap()
        spin_while(executor, lambda: ctx.ok() and not stop)
    except (ValueError, OSError, KeyError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return 0


if __name__ == "__main__":
    sys.exit(main())
