"""Cost of the Foxglove live view: lockstep speed with and without ``--foxglove``.

Runs the paper scenario in lockstep (``etv-run`` in process, every node and the
recorder) alternately without the live view and with it while a WebSocket client in
another process (as Foxglove would be) is subscribed to every channel. Prints the
speeds, the slowdown of the medians against the bound (<= 10 %), whether the bag of
every live run holds every tick of every topic, and how many messages the client got.

Run: .venv/bin/python benchmarks/bench_foxglove.py [--duration 10] [--repeats 3]
     [--processes one|many]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BOUND = 0.10  # the live view may slow lockstep by at most 10 %


async def _client(port: int, timeout: float) -> dict:
    """Subscribe to every advertised channel; count messages per topic until the server
    closes the connection."""
    import websockets

    deadline = time.monotonic() + timeout
    while True:
        try:
            ws = await websockets.connect(
                f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], max_queue=None
            )
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.05)
    topics: dict[int, str] = {}
    counts: dict[str, int] = {}
    async with ws:
        try:
            async for frame in ws:
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "advertise":
                        subs = [{"id": c["id"], "channelId": c["id"]} for c in msg["channels"]]
                        topics.update({c["id"]: c["topic"] for c in msg["channels"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif frame[0] == 1:
                    topic = topics[int.from_bytes(frame[1:5], "little")]
                    counts[topic] = counts.get(topic, 0) + 1
        except websockets.ConnectionClosed:
            pass
    return counts


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    ap.add_argument("--repeats", type=int, default=3, help="pairs of runs; medians compared")
    ap.add_argument("--processes", choices=("one", "many"), default="one")
    ap.add_argument("--domain-id", type=int, default=100 + os.getpid() % 90)
    ap.add_argument("--client", type=int, metavar="PORT", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.client is not None:  # the viewer process
        print(json.dumps(asyncio.run(_client(args.client, 120.0))))
        return 0

    from etv_ros.env import prepare_ros_env

    prepare_ros_env()
    from etv_bag.bag_reader import message_counts
    from etv_bringup.run import run
    from etv_bringup.scenario import load_scenario
    from etv_core import contract

    scenario = load_scenario("paper").with_overrides(duration=args.duration)
    tmp = Path(tempfile.mkdtemp(prefix="etv-bench-foxglove-"))
    speeds = {"off": [], "live": []}
    complete = True
    try:
        for i in range(args.repeats):
            for case in ("off", "live"):
                client = port = None
                if case == "live":
                    port = _free_port()
                    client = subprocess.Popen(
                        [sys.executable, __file__, "--client", str(port)],
                        stdout=subprocess.PIPE,
                        text=True,
                    )
                out = tmp / f"{case}-{i}"
                result = run(
                    scenario,
                    "lockstep",
                    args.processes,
                    out,
                    domain_id=args.domain_id,
                    progress=False,
                    foxglove=None if port is None else f"127.0.0.1:{port}",
                )
                speeds[case].append(result.speed)
                line = f"  {case:>4}: {result.speed:.3f} x real time"
                if client is not None:
                    got = json.loads(client.communicate(timeout=60)[0])
                    counts = message_counts(out)
                    full = all(counts.get(t, 0) == result.ticks for t in contract.DATA_TOPICS)
                    complete &= full
                    live = sum(got.get(t, 0) for t in contract.DATA_TOPICS)
                    line += (
                        f"; bag {'complete' if full else 'INCOMPLETE'} "
                        f"({counts.get(contract.ANGLE, 0)} of {result.ticks} ticks per topic); "
                        f"client received {live} of {len(contract.DATA_TOPICS) * result.ticks} "
                        f"data messages, {got.get(contract.CLOCK_TOPIC, 0)} /clock"
                    )
                print(line, flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    off, live = statistics.median(speeds["off"]), statistics.median(speeds["live"])
    slowdown = 1.0 - live / off
    ok = slowdown <= BOUND and complete
    print(
        f"lockstep ({args.processes} process{'es' if args.processes == 'many' else ''}, "
        f"{args.duration:g} s, median of {args.repeats}): {off:.3f} x without the live view, "
        f"{live:.3f} x with a client on every channel: slowdown {100 * slowdown:.1f} % "
        f"(bound {100 * BOUND:.0f} %), bags {'complete' if complete else 'INCOMPLETE'}: "
        f"{'met' if ok else 'NOT met'}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
