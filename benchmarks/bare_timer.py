"""The bound for the realtime loop: a bare rclpy timer doing nothing, measured like a node.

One node, one timer at ``--rate`` Hz on the steady clock, rclpy's EventsExecutor, an
empty callback, timed by :class:`etv_ros.timing.TickTiming` exactly as the suite's
nodes are. ``bench_realtime.py`` runs it beside the suite for the same time, so both
see the same machine load. Prints the summary as one JSON line.

Run: .venv/bin/python benchmarks/bare_timer.py [--seconds 60] [--rate 1000]
"""

from __future__ import annotations

import argparse
import json
import os
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID") or 0))
    args = ap.parse_args(argv)
    if not (args.seconds > 0 and args.rate > 0):
        ap.error("--seconds and --rate must be > 0")

    from etv_ros.env import prepare_ros_env

    prepare_ros_env()
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.context import Context

    from etv_ros.entry import make_executor
    from etv_ros.timing import TickTiming, timer_next_release

    ctx = Context()
    rclpy.init(context=ctx, domain_id=args.domain_id)
    node = rclpy.create_node("etv_bare_timer", context=ctx)
    holder = []

    def tick() -> None:
        timing = holder[0]
        timing.start()
        timing.end()

    timer = node.create_timer(1.0 / args.rate, tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
    holder.append(TickTiming(1.0 / args.rate, timer_next_release(timer)))
    executor = make_executor(ctx)
    executor.add_node(node)
    end = time.monotonic() + args.seconds
    try:
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    print(json.dumps(holder[0].summary()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
