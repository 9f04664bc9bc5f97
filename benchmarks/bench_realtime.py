"""Realtime loop at 1 kHz with every node and the recorder: misses, jitter, latency, loss.

Runs the paper scenario in realtime (``etv-run --mode realtime``) for ``--seconds``,
all nodes in one process (``--processes one``), reference + observer + controller in a second one
(``two``) or each node its own process (``many``),
optionally with a CPU hog (a busy-looping process) loading the other core (``--hog``),
then reads the bag and prints:

* per node (plant, reference, observer, controller): ticks, deadline misses (ticks that started
  a period or more late or finished after the next release, plus releases rcl skipped,
  as % of releases), lateness (callback start minus the release it serves, unfolded)
  p50/p99/max, step cost p50/p99: the nodes' own :class:`etv_ros.timing.TickTiming`
  figures (steady clock) from their last ``/diagnostics`` report;
* the same figures of a bare rclpy timer at the same rate (``bare_timer.py``: one node,
  an empty callback, the EventsExecutor), run in its own process alongside the suite
  for the same time: the bound the loop is measured against, under the same load;
* end-to-end latency from a measurement to the command computed from it: for each
  ``/etv/voltage`` message, the estimate the controller used is the latest one that had
  arrived when the command was published, and the angle the observer used the latest one
  that had arrived when that estimate was published; arrival = publish time, plus, where
  the reader is in another process than the publisher (``--processes two``: the angle;
  ``many``: both), the DDS transport delay the recorder measured (``transport_delay_us``
  in the bag: the middleware's receipt minus the source timestamp; for a topic the
  recorder takes from its publisher in its own process, ``Recorder.tap``, the median of
  the topics it took from DDS). A reader in the publisher's process gets the message at
  the publish (:mod:`etv_ros.local_bus`). (Until 24 December the arrival was the recorder's
  receipt, poll wait included, for every reader: 3.3-3.7 ms in ``two``, a poll period
  more than the loop's.) p50/p99/max over the run after its first second;
* safety: the largest fault, fallback and watchdog counters any node reported (a run of
  the fault-free paper scenario must raise none, with ``--hog`` too: a late tick is not a
  sensor fault) and how the loop degraded (ticks on a stale estimate or command);
* messages published versus recorded per topic, and messages lost (gaps in the
  publishers' sequence numbers seen by the recorder). With ``--processes one`` the
  published counts are exact (every node publishes once per tick; counted when the run
  stops, before the recorder is drained). With ``many`` they are the publishers' tick
  counts at their last ``/diagnostics`` report (<= 0.1 s before the stop); the recorder
  process starts after the nodes, so their first messages precede it (not a loss).

Goals: the worst node's deadline misses <= 2 x the bare timer's, p99 lateness <= 0.5 ms,
zero recorded messages lost.

Run: .venv/bin/python benchmarks/bench_realtime.py [--seconds 60] [--processes one|two|many]
     [--hog] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

GOAL_MISS_RATIO = 2.0  # worst node's misses / the bare timer's
GOAL_JITTER_P99_US = 500.0
NODES = ("/etv_plant", "/etv_reference", "/etv_observer", "/etv_controller")


def last_statuses(bag) -> dict[str, dict]:
    from etv_core import contract

    out = {}
    for msg in bag.topics[contract.DIAGNOSTICS].messages:
        for s in msg.status:
            out[s.name] = {"message": s.message, **{kv.key: kv.value for kv in s.values}}
    return out


FAULT_KEYS = ("sensor_fault", "monitor.fault", "fallbacks", "watchdog_trips")
"""Safety findings that a late tick must not raise (the observer's sensor fault, the
controller's level-2 monitor fault and fallbacks, the plant's watchdog)."""
DEGRADED_KEYS = ("stale_estimate_ticks", "command_timeout_ticks", "watchdog_ticks")
"""How the loop degraded (the controller held a stale estimate, the plant a stale command)."""


def safety_counts(bag) -> dict[str, int]:
    """The largest value of each :data:`FAULT_KEYS` and :data:`DEGRADED_KEYS` counter over
    every node's every ``/diagnostics`` report (a fault that cleared before the end counts)."""
    from etv_core import contract

    out = dict.fromkeys(FAULT_KEYS + DEGRADED_KEYS, 0)
    for msg in bag.topics[contract.DIAGNOSTICS].messages:
        for s in msg.status:
            for kv in s.values:
                if kv.key in out:
                    try:
                        out[kv.key] = max(out[kv.key], int(float(kv.value)))
                    except ValueError:
                        pass
    return out


PROCESS_OF = {"one": (0, 0, 0), "two": (0, 1, 1), "many": (0, 1, 2)}
"""The process of the plant, the observer and the controller in each layout."""


def chain_latency(bag, processes: str, skip_s: float = 1.0) -> np.ndarray:
    """Measurement-to-command latency [us] per command (see the module docstring)."""
    from etv_core import contract

    y, x, u = (bag.topics[t] for t in (contract.ANGLE, contract.ESTIMATE_ANGLE, contract.VOLTAGE))
    measured = json.loads(bag.custom_data.get("transport_delay_us", "{}"))
    dds = float(np.median(list(measured.values()))) if measured else 0.0
    plant, observer, controller = PROCESS_OF[processes]

    def arrival(d, topic: str, crosses: bool):
        return d.publish_time + (int(measured.get(topic, dds) * 1e3) if crosses else 0)

    y_arr = arrival(y, contract.ANGLE, plant != observer)
    x_arr = arrival(x, contract.ESTIMATE_ANGLE, observer != controller)
    y_order, x_order = np.argsort(y_arr), np.argsort(x_arr)
    y_arr, y_pub = y_arr[y_order], y.publish_time[y_order]
    x_arr, x_pub = x_arr[x_order], x.publish_time[x_order]
    t0 = min(int(y.publish_time.min()), int(u.publish_time.min())) + int(skip_s * 1e9)
    u_pub = np.sort(u.publish_time[u.publish_time > t0])
    xi = np.searchsorted(x_arr, u_pub, side="right") - 1  # estimate used by each command
    ok = xi >= 0
    u_pub, xi = u_pub[ok], xi[ok]
    yi = np.searchsorted(y_arr, x_pub[xi], side="right") - 1  # angle used by that estimate
    ok = yi >= 0
    return (u_pub[ok] - y_pub[yi[ok]]) / 1e3


def start_bare_timer(seconds: float, rate: float, domain_id: int) -> subprocess.Popen:
    script = Path(__file__).with_name("bare_timer.py")
    return subprocess.Popen(
        [sys.executable, str(script), "--seconds", str(seconds), "--rate", str(rate)]
        + ["--domain-id", str(domain_id)],
        stdout=subprocess.PIPE,
        text=True,
    )


def miss_pct(s: dict) -> float:
    misses = int(s["deadline_misses"])
    releases = int(s.get("releases", int(s["ticks"]) + misses))
    return 100.0 * misses / max(1, releases)


def start_hog() -> subprocess.Popen:
    """A busy loop in its own process: loads one core fully."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="run length [s] (default 60)")
    ap.add_argument("--processes", choices=("one", "two", "many"), default="one")
    ap.add_argument("--hog", action="store_true", help="load the other core with a busy loop")
    ap.add_argument("--scenario", default="paper")
    ap.add_argument(
        "--domain-id",
        type=int,
        default=int(os.environ.get("ROS_DOMAIN_ID") or 100 + os.getpid() % 90),
        help="ROS domain id (default $ROS_DOMAIN_ID, else 100 + pid %% 90)",
    )
    ap.add_argument("--keep", type=Path, help="keep the bag in this directory")
    args = ap.parse_args(argv)

    from etv_ros.env import prepare_ros_env

    prepare_ros_env()
    from etv_bag.bag_reader import read_bag
    from etv_bringup.run import run
    from etv_bringup.scenario import load_scenario
    from etv_core import contract

    scenario = load_scenario(args.scenario).with_overrides(duration=args.seconds)
    tmp = None
    if args.keep is not None:
        out = args.keep
    else:
        tmp = Path(tempfile.mkdtemp(prefix="etv-bench-rt-"))
        out = tmp / "bag"
    hog = start_hog() if args.hog else None
    bare = start_bare_timer(args.seconds, scenario.rate_hz, args.domain_id)
    import etv_bringup.run as run_module

    exact: dict = {}
    drain = run_module._drain

    def counting_drain(executor, recorder, published, *a, **kw):
        exact["published"] = dict(published)  # one process: the nodes' tick counts
        drain(executor, recorder, published, *a, **kw)
        exact["recorded"] = dict(recorder.counts)

    run_module._drain = counting_drain
    try:
        result = run(  # in-process topics without DDS, as the etv-run command
            scenario,
            "realtime",
            args.processes,
            out,
            domain_id=args.domain_id,
            progress=False,
            local_bus=True,
        )
        bag = read_bag(result.bag)
    finally:
        run_module._drain = drain
        bare_out = bare.communicate(timeout=args.seconds + 60)[0]
        if hog is not None:
            hog.kill()
            hog.wait()
    bare_summary = json.loads(bare_out.strip().splitlines()[-1]) if bare_out.strip() else None
    try:
        print(
            f"realtime, {scenario.name} scenario, {scenario.rate_hz:g} Hz, processes="
            f"{args.processes}, {'with' if args.hog else 'without'} a CPU hog, "
            f"{result.wall_time:.1f} s wall"
        )
        st = last_statuses(bag)
        worst_miss = worst_p99 = 0.0
        print(
            f"  {'node':<16}{'ticks':>8}{'misses':>8}{'miss %':>8}{'late p50':>9}{'p99':>8}"
            f"{'max':>9}{'step p50':>10}{'p99':>8}   [us]"
        )
        rows = [(n, st.get(n)) for n in NODES]
        if bare_summary is not None:
            rows.append(("bare timer", {"loop." + k: v for k, v in bare_summary.items()}))
        for name, s in rows:
            if s is None or "loop.deadline_misses" not in s:
                print(f"  {name:<16} no timing report")
                continue
            t = {k[len("loop.") :]: v for k, v in s.items() if k.startswith("loop.")}
            ticks, misses, pct = int(t["ticks"]), int(t["deadline_misses"]), miss_pct(t)
            p99 = float(t["jitter_p99_us"])
            if name != "bare timer":
                worst_miss, worst_p99 = max(worst_miss, pct), max(worst_p99, p99)
            print(
                f"  {name:<16}{ticks:8d}{misses:8d}{pct:8.2f}{float(t['jitter_p50_us']):9.0f}"
                f"{p99:8.0f}{float(t['jitter_max_us']):9.0f}"
                f"{float(t['step_p50_us']):10.0f}{float(t['step_p99_us']):8.0f}"
            )
        lat = chain_latency(bag, args.processes)
        if lat.size:
            print(
                f"  end-to-end latency, measurement -> command: p50 {np.median(lat) / 1e3:.2f} ms,"
                f" p99 {np.percentile(lat, 99) / 1e3:.2f} ms, max {lat.max() / 1e3:.2f} ms "
                f"({lat.size} commands)"
            )
        lost = json.loads(bag.custom_data.get("lost_messages", "{}"))
        if "published" in exact:
            published, label = exact["published"], "published (exact)"
        else:
            published = {
                t: st.get(n, {}).get("loop.ticks", "-")
                for n, topics in (
                    ("/etv_plant", (contract.ANGLE,) + contract.TRUTH_TOPICS),
                    ("/etv_observer", (contract.ESTIMATE_ANGLE, contract.ESTIMATE_VELOCITY)),
                    ("/etv_controller", (contract.VOLTAGE,)),
                )
                for t in topics
            }
            label = "published (last report)"
        print(f"  {'topic':<28}{label:>24}{'recorded':>10}{'lost':>6}")
        short = 0
        for topic in contract.DATA_TOPICS:
            pub = published.get(topic, "-")
            rec = bag.topics[topic].count
            if "published" in exact and isinstance(pub, int):
                short += max(0, pub - rec)
            print(f"  {topic:<28}{str(pub):>24}{rec:10d}{lost.get(topic, 0):6d}")
        total_lost = sum(lost.values()) + short
        safety = safety_counts(bag)
        false_faults = sum(safety[k] for k in FAULT_KEYS)
        print(
            "  safety (largest over every report): "
            + ", ".join(f"{k} {v}" for k, v in safety.items())
        )
        bare_pct = miss_pct(bare_summary) if bare_summary is not None else float("nan")
        print(
            f"goals: worst node's deadline misses <= {GOAL_MISS_RATIO:g} x the bare timer's: "
            f"{'met' if worst_miss <= GOAL_MISS_RATIO * bare_pct else 'NOT met'} (worst "
            f"{worst_miss:.2f} % vs {bare_pct:.2f} %); "
            f"p99 jitter <= {GOAL_JITTER_P99_US:g} us: "
            f"{'met' if worst_p99 <= GOAL_JITTER_P99_US else 'NOT met'} (worst {worst_p99:.0f} us);"
            f" recorded messages lost: {total_lost} "
            f"({'met' if total_lost == 0 else 'NOT met'}); no fault, fallback or watchdog "
            f"from late ticks: {'met' if false_faults == 0 else 'NOT met'}"
        )
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
