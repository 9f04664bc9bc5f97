"""The bound for lockstep across processes: a ring of processes passing one message.

Process 0 publishes a raw ``Float64`` on ``/etv_ring/hop1``; process ``i`` passes every
message on ``/etv_ring/hop<i>`` to ``/etv_ring/hop<i+1>`` (the last back to ``/etv_ring/hop0``), no
other work, with the suite's executor, QoS and spin loop. A lockstep tick across
``--processes many`` is such a ring (clock master -> plant -> observer -> controller ->
clock master), so rounds per second / 1000 is the most ``x real time`` that layout can
reach on this machine at 1 kHz. ``bench_lockstep.py`` measures it in the same run.

Run: .venv/bin/python benchmarks/ring.py [--processes 4] [--rounds 5000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time


def _node(ctx, index: int, n: int, on_message):
    import rclpy
    from std_msgs.msg import Float64

    from etv_ros.qos import topic_qos

    node = rclpy.create_node(f"etv_ring_{index}", context=ctx)
    pub = node.create_publisher(Float64, f"/etv_ring/hop{(index + 1) % n}", topic_qos())
    node.create_subscription(
        Float64, f"/etv_ring/hop{index}", lambda data: on_message(pub, data), topic_qos(), raw=True
    )
    return node, pub


def child(index: int, n: int, domain_id: int) -> int:
    """Pass every message on until SIGTERM / SIGINT."""
    import signal

    import rclpy
    from rclpy.context import Context

    from etv_ros.entry import make_executor, spin_while

    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node, _ = _node(ctx, index, n, lambda pub, data: pub.publish(data))
    executor = make_executor(ctx)
    executor.add_node(node)
    spin_while(executor, lambda: not stop)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return 0


def ring_speed(processes: int, rounds: int, domain_id: int, timeout: float = 60.0) -> float:
    """Rounds per second of one message around ``processes`` processes (this one included)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.task import Future

    from etv_ros.entry import make_executor
    from etv_ros.wire import float64_cdr

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    kids = [
        subprocess.Popen(
            [sys.executable, __file__, "--child", str(i), "--processes", str(processes)]
            + ["--domain-id", str(domain_id)],
            env=env,
        )
        for i in range(1, processes)
    ]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    state = {"n": 0, "want": 0, "done": None}
    message = float64_cdr(1.0)

    def on_back(pub, _data) -> None:
        state["n"] += 1
        if state["n"] < state["want"]:
            pub.publish(message)
        elif state["done"] is not None and not state["done"].done():
            state["done"].set_result(True)

    node, pub = _node(ctx, 0, processes, on_back)
    executor = make_executor(ctx)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + timeout
        while state["n"] == 0:  # until one message made it round (every hop matched)
            if time.monotonic() > deadline or any(k.poll() is not None for k in kids):
                raise RuntimeError("ring did not close")
            state["want"] = 1
            pub.publish(message)
            executor.spin_until_future_complete(Future(), timeout_sec=0.5)
        for want in (200, 200 + rounds):  # warm-up, then the timed rounds
            state["n"], state["want"], state["done"] = 0, want, Future()
            t0 = time.perf_counter()
            pub.publish(message)
            executor.spin_until_future_complete(state["done"], timeout_sec=timeout)
            wall = time.perf_counter() - t0
            if not state["done"].done():
                raise RuntimeError("ring stalled")
        return (200 + rounds) / wall
    finally:
        for k in kids:
            k.terminate()
        for k in kids:
            try:
                k.wait(timeout=10)
            except subprocess.TimeoutExpired:
                k.kill()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--processes", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=5000)
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID") or 0))
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    from etv_ros.env import prepare_ros_env

    prepare_ros_env()
    if args.child is not None:
        return child(args.child, args.processes, args.domain_id)
    if args.processes < 2 or args.rounds < 1:
        ap.error("--processes must be >= 2 and --rounds >= 1")
    speed = ring_speed(args.processes, args.rounds, args.domain_id)
    print(
        f"ring of {args.processes} processes: {speed:,.0f} rounds/s = {speed / 1000:.2f} x real "
        "time at 1 kHz (one round per tick)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
