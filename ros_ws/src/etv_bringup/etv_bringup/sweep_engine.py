"""The campaign engine: jobs on Dask workers, results appended to a file as they arrive.

``dask.distributed``: by default an in-process ``LocalCluster`` (one single-threaded
worker process per core, every socket bound to 127.0.0.1, no dashboard); with ``scheduler`` an
existing cluster (``tcp://HOST:PORT``), whose workers must have this suite installed.
Every job is computed from its own description (values and seeds fixed by its index),
so the results do not depend on the workers, their number or the order of completion.

The store, ``OUT/results.jsonl``, gets each job's records as one flushed block the
moment they arrive; a campaign stopped at any point (Ctrl-C, a worker or the whole
machine killed) resumes from it without redoing a finished job. A worker lost mid-job
is replaced and its job rerun by Dask; a job that kills workers repeatedly is recorded
with that error, like a case that raises.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import time
import uuid
from collections.abc import Callable, Iterable
from pathlib import Path

from etv_bringup.sweep import run_job, skeleton
from etv_bringup.sweep_spec import FORMAT, Job, Spec

STORE = "results.jsonl"
RETRIES = 3
"""Submissions of a job whose future comes back neither finished nor failed (lost)."""
CAMPAIGN = "campaign.json"


class CampaignError(RuntimeError):
    """The output directory or the cluster cannot serve this campaign."""


def _valid_lines(path: Path) -> list[dict]:
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            break  # a line cut by a kill: it and anything after it are not results
    return out


def open_store(out: Path, spec: Spec, resume: bool) -> dict[int, list[dict]]:
    """Prepare ``out`` for ``spec``; the finished jobs' records (``--resume``), by job."""
    out.mkdir(parents=True, exist_ok=True)
    meta, store = out / CAMPAIGN, out / STORE
    records = _valid_lines(store) if store.exists() else []
    if records and not resume:
        raise CampaignError(
            f"{out} already holds {len(records)} case results; "
            "give --resume to continue that campaign, or another --out"
        )
    if resume and (meta.exists() or records):
        try:
            stored = json.loads(meta.read_text())
        except (OSError, ValueError):
            stored = {}
        if stored.get("format") != FORMAT:
            raise CampaignError(
                f"{out} holds results of an older etv-sweep (its own reference cases, "
                "not the envelope cases) or no campaign.json; they cannot be resumed: "
                "use another --out"
            )
        if stored.get("digest") != spec.digest():
            raise CampaignError(
                f"{out} holds a campaign of another spec (cases, values or seed differ); "
                "use another --out"
            )
    doc = {"spec": spec.path, "format": FORMAT, "digest": spec.digest()}
    meta.write_text(json.dumps(doc, indent=1) + "\n")
    by_job: dict[int, list[dict]] = {}
    for r in records:
        by_job.setdefault(r["job"], []).append(r)
    done = {j: rs for j, rs in by_job.items() if len(rs) == len(spec.strategies)}
    tmp = store.with_suffix(".tmp")  # drop a cut line, so appends start on a fresh one
    with tmp.open("w") as f:
        for j in sorted(done):
            f.writelines(json.dumps(r) + "\n" for r in done[j])
    os.replace(tmp, store)
    return done


class Progress:
    """A progress bar on stderr: cases done, rate, time left, failures."""

    def __init__(self, total: int, done: int, enabled: bool):
        self.total, self.start_done, self.done = total, done, done
        self.failed = 0
        self.enabled = enabled
        self.t0 = self.last = time.monotonic()
        self.tty = sys.stderr.isatty()

    def update(self, cases: int, failed: int) -> None:
        self.done += cases
        self.failed += failed
        now = time.monotonic()
        if not self.enabled or (now - self.last < (0.2 if self.tty else 5.0) and not self.finished):
            return
        self.last = now
        rate = (self.done - self.start_done) / max(now - self.t0, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        eta = "--:--" if not math.isfinite(left) else f"{int(left // 60):d}:{int(left % 60):02d}"
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        line = (
            f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} cases, "
            f"{rate:.2f} cases/s, {eta} left, {self.failed} failed"
        )
        end = "\n" if not self.tty or self.finished else ""
        print(("\r" if self.tty else "") + line, end=end, file=sys.stderr, flush=True)

    @property
    def finished(self) -> bool:
        return self.done >= self.total


def connect(workers: int | None, scheduler: str | None):
    """``(client, cluster)``: a new local cluster (``cluster`` to close), or ``scheduler``'s."""
    from distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)
    if scheduler:
        try:
            return Client(scheduler, timeout=30), None
        except (OSError, TimeoutError) as exc:
            raise CampaignError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
    cluster = LocalCluster(
        n_workers=workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,  # no dashboard; its HTTP endpoints on loopback, any port:
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        # workers log only what is fatal: a worker still beating while the campaign stops
        # (Ctrl-C) logs the closed scheduler as an ERROR with a traceback; a failing case
        # reaches the results as its error, a lost worker as the job's error
        silence_logs=logging.CRITICAL,
    )
    return Client(cluster), cluster


def close(client, cluster) -> None:
    try:
        client.close(timeout=10)
    finally:
        if cluster is not None:
            cluster.close(timeout=10)


def execute(
    client,
    pending: Iterable[Job],
    on_records: Callable[[list[dict]], None],
    window: int | None = None,
) -> None:
    """Run ``pending`` on ``client``'s workers, at most ``window`` jobs in flight; hand each
    job's records to ``on_records`` as they arrive (in completion order)."""
    from distributed import as_completed

    slots = window or max(8, 4 * max(1, sum(client.nthreads().values())))
    todo = iter(pending)
    jobs: dict = {}
    token = uuid.uuid4().hex[:8]

    tries: dict[int, int] = {}

    def submit(job=None) -> bool:
        job = job or next(todo, None)
        if job is None:
            return False
        tries[job.index] = tries.get(job.index, 0) + 1
        key = f"etv-sweep-{token}-{job.index}-{tries[job.index]}"
        future = client.submit(run_job, job, key=key)
        jobs[future.key] = (future, job)
        queue.add(future)
        return True

    queue = as_completed()
    for _ in range(slots):
        if not submit():
            break
    try:
        for future in queue:
            _, job = jobs.pop(future.key)
            if future.status == "finished":
                records = future.result()
            elif future.status not in ("error", "cancelled") and tries[job.index] < RETRIES:
                future.release()  # lost with its worker and not rerun by the cluster: again
                submit(job)
                continue
            else:  # the job killed its workers (or the cluster lost it): recorded as an error
                try:
                    exc = future.exception()
                    message = f"{type(exc).__name__}: {exc}"
                except Exception as lost:  # cancelled
                    message = f"{type(lost).__name__}: job lost by the cluster"
                records = [dict(skeleton(job, s), error=message) for s in job.strategies]
            future.release()
            on_records(records)
            submit()
    finally:
        if jobs:  # interrupted: nothing left running for this campaign
            client.cancel([f for f, _ in jobs.values()], force=True)


class Appender:
    """Appends each job's records to the store as one flushed, fsynced block."""

    def __init__(self, out: Path, progress: Progress):
        self.file = (out / STORE).open("a")
        self.progress = progress

    def __call__(self, records: list[dict]) -> None:
        self.file.write("".join(json.dumps(r) + "\n" for r in records))
        self.file.flush()
        os.fsync(self.file.fileno())
        self.progress.update(len(records), sum(bool(r["error"]) for r in records))

    def close(self) -> None:
        self.file.close()


def read_results(out: Path) -> list[dict]:
    """Every stored record, by case id."""
    store = out / STORE
    return sorted(_valid_lines(store) if store.exists() else [], key=lambda r: r["case_id"])
