"""Cost of the Foxglove live view: lockstep speed with and without ``--foxglove``.

Runs the paper scenario in lockstep (``etv-run`` in process, every node and the
recorder) alternately without the live view and with it while a WebSocket client in
another process (as Foxglove would be) is subscribed to every channel. Prints, per run,
the speed (simulated / wall seconds) and this process's CPU time per tick (every
thread; the start-up CPU of a 0.1 s run after a warm-up taken off), and for live runs
the CPU the live view itself took: the server's threads (read from /proc), the main
thread's sends (timed around each batch) and the per-message queueing in the
recorder's callback (timed on its own). On this shared machine the wall speed and
even the CPU per tick of identical runs swing by tens of percent with the load, so
the verdict compares that attributed cost with the CPU per tick without the live
view (an upper bound of the wall slowdown: the server's threads may run on the other
core); the medians of the whole-run figures are printed beside it. Also checked: the
bag of every live run holds every tick of every topic; printed: what the client got.

One process only: with ``--processes many`` the live view runs inside the recorder's
process, where this script cannot attribute its CPU.

Run: .venv/bin/python benchmarks/bench_foxglove.py [--duration 10] [--repeats 3]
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


class _Meter:
    """CPU the live view takes: its server threads, its sends, its queueing per message."""

    def __init__(self):
        from etv_bag import live

        self.live = live
        self.server = self.sends = 0.0
        self.tids: set[str] = set()  # the SDK's threads (its runtime may outlive one server)
        init, flush, close = live.LiveBridge.__init__, live.LiveBridge.flush, live.LiveBridge.close
        meter = self

        def timed_init(bridge, *a, **kw):
            before = set(os.listdir("/proc/self/task"))
            init(bridge, *a, **kw)
            meter.tids |= set(os.listdir("/proc/self/task")) - before
            bridge._bench_cpu = meter.threads_cpu()

        def timed_flush(bridge):
            t0 = time.thread_time()
            flush(bridge)
            meter.sends += time.thread_time() - t0

        def timed_close(bridge):
            if not bridge.closed:
                meter.server += meter.threads_cpu() - bridge._bench_cpu
            close(bridge)

        live.LiveBridge.__init__, live.LiveBridge.flush = timed_init, timed_flush
        live.LiveBridge.close = timed_close

    def queueing(self, n: int = 200_000) -> float:
        """[s] per message the tee spends besides the bag write and the sends."""
        from etv_core import contract

        bridge = self.live.LiveBridge({contract.ANGLE: contract.FLOAT64}, port=0)
        both = bridge.tee(lambda *_: None)
        data = b"\x00\x01\x00\x00" + bytes(8)
        sends = self.sends
        t0 = time.thread_time()
        for k in range(n):
            both(contract.ANGLE, data, k, k)
        spent = time.thread_time() - t0 - (self.sends - sends)
        bridge.close()
        self.server = self.sends = 0.0
        return spent / n

    def threads_cpu(self) -> float:
        """[s] user + system CPU of the SDK's threads still alive."""
        total = 0.0
        for tid in self.tids:
            try:
                with open(f"/proc/self/task/{tid}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except FileNotFoundError:
                continue
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        return total

    def take(self) -> float:
        spent, self.server, self.sends = self.server + self.sends, 0.0, 0.0
        return spent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    ap.add_argument("--repeats", type=int, default=3, help="pairs of runs; medians compared")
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
    meter = _Meter()
    queueing = meter.queueing()
    per_tick = len(contract.DATA_TOPICS) + 1 + 0.03  # + /clock, + about 30 /diagnostics per s
    attributed = []
    tmp = Path(tempfile.mkdtemp(prefix="etv-bench-foxglove-"))
    speeds = {"off": [], "live": []}
    cpu = {"off": [], "live": []}
    complete = True
    try:
        for name in ("warm-up", "startup"):  # the second, imports done, is what a run adds
            t0 = time.process_time()
            run(
                scenario.with_overrides(duration=0.1),
                "lockstep",
                "one",
                tmp / name,
                domain_id=args.domain_id,
                progress=False,
            )
            startup = time.process_time() - t0
        print(f"  start-up CPU (0.1 s run): {startup:.2f} s", flush=True)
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
                t0 = time.process_time()
                result = run(
                    scenario,
                    "lockstep",
                    "one",
                    out,
                    domain_id=args.domain_id,
                    progress=False,
                    foxglove=None if port is None else f"127.0.0.1:{port}",
                )
                cpu[case].append((time.process_time() - t0 - startup) / result.ticks)
                speeds[case].append(result.speed)
                line = (
                    f"  {case:>4}: {result.speed:.3f} x real time, "
                    f"{1e6 * cpu[case][-1]:.0f} us CPU per tick"
                )
                if client is not None:
                    attributed.append(meter.take() / result.ticks + queueing * per_tick)
                    line += f" (live view: {1e6 * attributed[-1]:.0f} us per tick)"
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
    c_off, c_live = statistics.median(cpu["off"]), statistics.median(cpu["live"])
    cost = statistics.median(attributed)
    slowdown = cost / c_off
    ok = slowdown <= BOUND and complete
    print(
        "lockstep (one process, "
        f"{args.duration:g} s, medians of {args.repeats}): without the live view {off:.3f} x, "
        f"{1e6 * c_off:.0f} us CPU per tick; with a client on every channel {live:.3f} x, "
        f"{1e6 * c_live:.0f} us CPU per tick (whole runs: {100 * (c_live / c_off - 1):+.1f} % "
        f"CPU, {100 * (1.0 - live / off):+.1f} % slower)\n"
        f"live view: {1e6 * cost:.1f} us CPU per tick (queueing {1e6 * queueing:.2f} us per "
        f"message) = {100 * slowdown:.1f} % of a tick's CPU (bound {100 * BOUND:.0f} %); bags "
        f"{'complete' if complete else 'INCOMPLETE'}: {'met' if ok else 'NOT met'}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
