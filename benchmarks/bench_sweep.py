"""etv-sweep scaling: cases per second on 1 and 2 local Dask workers, and the cost of a
campaign case against one ``etv-run --mode lockstep`` of the same case.

The campaign: the ready spec's cases and strategies (``etv_bringup/sweeps/
dv-e5-spread.yaml``) with ``--samples`` bodies. Each cluster is started and warmed up
(imports, gains designed on every worker) before the clock starts, so the rates are the
steady state a long campaign sees; the start-up is printed apart. Runs alternate 1, 2,
1, 2 workers (``--repeats``) and the medians are compared. Goal: 2 workers >= 1.7 x 1
worker on this 2-core machine. The CPU time per case (workers, and client + scheduler in
this process) is printed too: it does not depend on how loaded the machine is. The
etv-run comparison runs one case through the ROS nodes in lockstep (its own process:
start-up, discovery, design, recording).

Run: .venv/bin/python benchmarks/bench_sweep.py [--samples 4] [--workers 1 2]
     [--domain-id N]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL = 1.7


def _warm(case_scenarios) -> None:
    from etv_bringup.run import with_controller
    from etv_bringup.sweep import gains_for

    for s in case_scenarios:
        gains_for(with_controller(s, "ts-pdc"))


def _cpu() -> float:
    return time.process_time()


def campaign_rate(spec, workers: int) -> tuple[float, float, float, float, int]:
    """``(cases per second, worker CPU s per case, this process's CPU s per case (client and
    scheduler), start-up seconds, cases)`` on a fresh local cluster."""
    from etv_bringup import sweep_engine as engine
    from etv_bringup.sweep_spec import case_scenario, jobs

    t0 = time.perf_counter()
    client, cluster = engine.connect(workers, None)
    try:
        client.run(_warm, [case_scenario(c)[0] for c in spec.cases])
        startup = time.perf_counter() - t0
        records: list = []
        cpu0 = sum(client.run(_cpu).values())
        own0 = time.process_time()
        t1 = time.perf_counter()
        engine.execute(client, jobs(spec), records.extend)
        wall = time.perf_counter() - t1
        cpu = sum(client.run(_cpu).values()) - cpu0
        own = time.process_time() - own0
    finally:
        engine.close(client, cluster)
    assert not any(r["error"] for r in records), [r["error"] for r in records if r["error"]]
    n = len(records)
    return n / wall, cpu / n, own / n, startup, n


def etv_run_cost(spec, domain_id: int) -> tuple[float, float]:
    """``(wall s, CPU s)`` of one ``etv-run --mode lockstep`` of job 0 with ts-pdc (its own
    process: start-up, discovery, gains design, every node, the bag)."""
    from etv_bringup.sweep_report import write_case
    from etv_bringup.sweep_spec import jobs

    job = next(jobs(spec))
    tmp = Path(tempfile.mkdtemp(prefix="etv-bench-sweep-"))
    path = tmp / "case.yaml"
    write_case(job.scenario, job.case, path)
    cmd = [str(Path(sys.executable).parent / "etv-run"), "--scenario", str(path)]
    cmd += ["--controller", "ts-pdc", "--mode", "lockstep", "--out", str(tmp / "bag")]
    cmd += ["--no-plots", "--quiet", "--domain-id", str(domain_id)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    shutil.rmtree(tmp, ignore_errors=True)
    return wall, cpu


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default="dv-e5-spread", help="spec name or file")
    ap.add_argument("--samples", type=int, default=4, help="bodies per campaign (default 4)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=2, help="alternate 1, 2, 1, 2 ...; medians")
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from etv_bringup.sweep_spec import jobs, load_spec

    spec = dataclasses.replace(load_spec(args.spec), samples=args.samples)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
    print(f"campaign: {args.spec}, {spec.n_cases} cases ({', '.join(spec.cases)})")
    all_rates: dict = {n: [] for n in args.workers}
    all_cpu: dict = {n: [] for n in args.workers}
    all_own: dict = {n: [] for n in args.workers}
    for _ in range(args.repeats):
        for n in args.workers:
            rate, cpu, own, startup, cases = campaign_rate(spec, n)
            all_rates[n].append(rate)
            all_cpu[n].append(cpu)
            all_own[n].append(own)
            print(
                f"  {n} worker(s): {rate:.2f} cases/s ({1 / rate:.2f} s wall per case; CPU per "
                f"case {cpu:.3f} s in the workers, {own:.3f} s in client + scheduler; "
                f"{cases} cases; cluster start and warm-up "
                f"{startup:.1f} s), load {os.getloadavg()[0]:.2f}"
            )
    rates = {n: statistics.median(v) for n, v in all_rates.items()}
    cpus = {n: statistics.median(v) for n, v in all_cpu.items()}
    owns = {n: statistics.median(v) for n, v in all_own.items()}
    if 1 in rates and 2 in rates:
        ratio = rates[2] / rates[1]
        verdict = "met" if ratio >= GOAL else "NOT met"
        print(f"  scaling 2 vs 1 workers (medians): {ratio:.2f} x (goal >= {GOAL} x: {verdict})")
        # on 2 idle cores: 1 worker runs a case per w1 (client and scheduler on the other
        # core); 2 workers share both cores with the client and scheduler
        ideal = cpus[1] / ((cpus[2] + owns[2]) / 2)
        print(
            f"  CPU per case, 1 vs 2 workers: {cpus[1]:.3f} vs {cpus[2]:.3f} s in the workers, "
            f"{owns[1]:.3f} vs {owns[2]:.3f} s in client + scheduler: on 2 idle cores 2 workers "
            f"would run {ideal:.2f} x the cases per second of 1 (estimate from CPU time)"
        )
    run_wall, run_cpu = etv_run_cost(spec, args.domain_id)
    print(
        f"one case ({spec.cases[0]}, ts-pdc, {next(jobs(spec)).scenario.duration:g} s) through "
        f"`etv-run --mode lockstep`: {run_wall:.2f} s wall, {run_cpu:.2f} s CPU"
    )
    if 1 in rates:
        print(
            f"  a campaign case (1 worker, amortised): {1 / rates[1]:.2f} s wall, "
            f"{cpus[1]:.3f} s CPU: {run_wall * rates[1]:.0f} x less wall, "
            f"{run_cpu / cpus[1]:.0f} x less CPU than etv-run"
        )
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
