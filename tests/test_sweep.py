"""etv-sweep end to end: Dask locally and on a real scheduler with two workers on loopback,
results independent of the workers, failing cases recorded, resume after Ctrl-C or a lost
worker, and a worst case rerun through the lockstep nodes equal to the campaign."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import next_domain_id

from etv_bag.bag_reader import read_bag
from etv_bringup.run import run, with_controller
from etv_bringup.scenario import load_scenario
from etv_bringup.simulate import simulate
from etv_bringup.sweep import gains_for, run_job
from etv_bringup.sweep_cli import main as sweep_main
from etv_bringup.sweep_report import write_case
from etv_bringup.sweep_spec import jobs, library, load_spec
from etv_core import contract

BIN = Path(sys.executable).parent
SPEC = {
    "description": "test campaign",
    "cases": ["limp-home 0.05 -> 0.15"],
    "strategies": ["ts-pdc", "pid"],
    "samples": 3,
    "seed": 5,
    "vary": {
        "Kt": {"spread": 0.2},
        "Kv": {"same_as": "Kt"},
        "v_supply": {"uniform": [9.0, 16.0]},
        "sensor.noise_std": {"list": [1e-4, 4e-4]},
        "J": {"grid": [0.0021, -1.0]},  # the second value is no body: those cases fail
    },
}
DEADLINE = 120.0  # [s] for any campaign or cluster start in these tests


def _write(tmp_path: Path, **change) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({**SPEC, **change}))
    return path


def _comparable(records):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


def _stored(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The campaign's records computed serially in this process, by case id."""
    path = _write(tmp_path_factory.mktemp("ref"))
    records = [r for job in jobs(load_spec(path)) for r in run_job(job)]
    return path, sorted(records, key=lambda r: r["case_id"])


def test_serial_reference_has_failed_and_finished_cases(reference):
    _, records = reference
    assert len(records) == 3 * 2 * 2
    failed = [r for r in records if r["error"]]
    assert len(failed) == 6 and all(r["p.J"] == -1.0 for r in failed)
    assert all("J must be > 0" in r["error"] for r in failed)
    ok = [r for r in records if not r["error"]]
    assert all(r["small_excess_max"] is not None and r["stable"] is not None for r in ok)
    # the ECU saturates at the body's supply: the PID's full-voltage moves use all of it
    pid = [r for r in ok if r["strategy"] == "pid"]
    assert any(r["p.v_supply"] > 12.5 for r in pid) and any(r["p.v_supply"] < 11.5 for r in pid)
    assert all(r["max_abs_u"] == pytest.approx(r["p.v_supply"]) for r in pid)


def test_local_cluster_equals_the_serial_run_and_records_failures(reference, tmp_path, capsys):
    spec, records = reference
    out = tmp_path / "out"
    rc = sweep_main([str(spec), "--workers", "2", "--out", str(out), "--quiet"])
    assert rc == 1  # some cases raised: recorded, the campaign went on
    assert _comparable(sorted(_stored(out), key=lambda r: r["case_id"])) == _comparable(records)
    table = (out / "results.csv").read_text().splitlines()
    assert len(table) == 1 + len(records) and "J must be > 0" in table[3]  # job 1: J = -1
    summary = (out / "summary.md").read_text()
    assert "## Errors" in summary and "6 case(s)" in summary
    assert "etv-run --scenario" in summary
    assert sorted(p.name for p in (out / "plots").iterdir()) == [
        "figures.png",
        "sensitivity-limp-home-0.05-0.15.png",
        "yield.png",
    ]
    # a second run without --resume refuses to mix campaigns
    assert sweep_main([str(spec), "--out", str(out), "--quiet"]) == 2
    assert "--resume" in capsys.readouterr().err


def test_bad_spec_is_one_line_and_exit_2(tmp_path, capsys):
    path = _write(tmp_path, vary={"J": {"uniform": [2, 1]}})
    assert sweep_main([str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"etv-sweep: error: {path}: vary.J.uniform: needs low < high, got [2, 1]"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop_group(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


@pytest.fixture
def dask_cluster(tmp_path):
    """A real ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1; every
    process (and the workers' nanny children) is killed at the end, whatever happens."""
    from distributed import Client

    address = f"tcp://127.0.0.1:{_free_port()}"
    procs = []
    log = (tmp_path / "dask.log").open("w")

    def start(*args):
        procs.append(
            subprocess.Popen(
                [str(BIN / "dask"), *args], stdout=log, stderr=log, start_new_session=True
            )
        )
        return procs[-1]

    try:
        start(
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            address.rsplit(":", 1)[1],
            "--no-dashboard",
        )
        workers = [
            start(
                "worker",
                address,
                "--host",
                "127.0.0.1",
                "--nworkers",
                "1",
                "--nthreads",
                "1",
                "--no-dashboard",
                "--death-timeout",
                "60",
            )
            for _ in range(2)
        ]
        with Client(address, timeout=DEADLINE) as client:
            client.wait_for_workers(2, timeout=DEADLINE)
        yield address, workers
    finally:
        for proc in reversed(procs):
            _stop_group(proc)
        log.close()


def test_existing_cluster_gives_the_same_results_even_when_a_worker_is_killed(
    reference, dask_cluster, tmp_path
):
    spec, records = reference
    address, workers = dask_cluster
    out = tmp_path / "remote"
    rc = sweep_main([str(spec), "--scheduler", address, "--out", str(out), "--quiet"])
    assert rc == 1
    assert _comparable(sorted(_stored(out), key=lambda r: r["case_id"])) == _comparable(records)
    # again with more samples, killing one worker (and its nanny) while the jobs run
    out2 = tmp_path / "killed"
    cmd = [str(BIN / "etv-sweep"), str(spec), "--scheduler", address, "--out", str(out2)]
    proc = subprocess.Popen(cmd + ["--samples", "6", "--quiet"], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + DEADLINE
        while not (out2 / "results.jsonl").exists() or not _stored(out2):
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.05)
        os.killpg(workers[0].pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=DEADLINE)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, err
    stored = sorted(_stored(out2), key=lambda r: r["case_id"])
    assert [r["case_id"] for r in stored] == list(range(24))  # each case once
    assert _comparable(stored[:12]) == _comparable(records)


def test_ctrl_c_then_resume_finishes_without_redoing_cases(reference, tmp_path):
    spec, records = reference
    out = tmp_path / "out"
    cmd = [str(BIN / "etv-sweep"), str(spec), "--workers", "1", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + DEADLINE
        while not (out / "results.jsonl").exists() or len(_stored(out)) < 2:
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=DEADLINE)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "--resume" in err
    first = _stored(out)
    assert 2 <= len(first) < len(records)
    with (out / "results.jsonl").open("a") as f:
        f.write('{"case_id": 99, "cut by a ki')  # a record cut by a kill is not a result
    done = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=DEADLINE)
    assert done.returncode == 1, done.stderr
    assert f"{len(first)} already done" in done.stderr
    final = _stored(out)
    assert final[: len(first)] == first  # kept, not redone
    assert sorted(r["case_id"] for r in final) == list(range(len(records)))
    ordered = sorted(final, key=lambda r: r["case_id"])
    assert _comparable(ordered) == _comparable(records)


def test_resume_refuses_another_spec(reference, tmp_path, capsys):
    spec, _ = reference
    out = tmp_path / "out"
    out.mkdir()
    (out / "campaign.json").write_text(json.dumps({"format": 2, "digest": "something else"}))
    (out / "results.jsonl").write_text("")
    assert sweep_main([str(spec), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "another spec" in capsys.readouterr().err


def test_resume_refuses_a_store_of_the_older_cases(reference, tmp_path, capsys):
    spec, _ = reference
    out = tmp_path / "old"
    out.mkdir()  # as the six-case etv-sweep wrote it: no format in campaign.json
    (out / "campaign.json").write_text(json.dumps({"spec": "x", "digest": "0" * 64}))
    (out / "results.jsonl").write_text(json.dumps({"job": 0, "case": "large-steps"}) + "\n")
    assert sweep_main([str(spec), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "older etv-sweep" in err[0] and "another --out" in err[0]
    (out / "campaign.json").unlink()  # results without any campaign.json: refused too
    assert sweep_main([str(spec), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "older etv-sweep" in capsys.readouterr().err


def test_a_case_reruns_through_the_lockstep_nodes_bit_for_bit(tmp_path):
    spec = load_spec(_write(tmp_path, duration=0.4))
    job = next(jobs(spec))
    assert job.values["v_supply"] != 12.0  # the ECU's supply reaches both node suites
    path = tmp_path / "case.yaml"
    write_case(job.scenario, job.case, path)
    for strategy in ("ts-pdc", "pid"):
        expected = with_controller(job.scenario, strategy)
        loaded = with_controller(load_scenario(str(path)), strategy)
        result = run(loaded, out=tmp_path / strategy, domain_id=next_domain_id(), progress=False)
        bag = read_bag(result.bag)
        profile = library()[job.case].profile
        cores = simulate(expected, gains_for(expected), profile=profile)
        for topic in contract.DATA_TOPICS:
            np.testing.assert_array_equal(bag.topics[topic].values, cores[topic], err_msg=topic)


def test_the_local_cluster_listens_on_loopback_only():
    import psutil

    from etv_bringup.sweep_engine import close, connect

    client, cluster = connect(2, None)
    try:
        info = client.scheduler_info()
        assert len(info["workers"]) == 2
        assert all(a.startswith("tcp://127.0.0.1:") for a in [info["address"], *info["workers"]])
        me = psutil.Process()
        listening = [
            c.laddr.ip
            for p in [me, *me.children(recursive=True)]
            for c in p.net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN
        ]
        assert listening and set(listening) == {"127.0.0.1"}, listening
    finally:
        close(client, cluster)
