"""etv-run end to end: lockstep determinism, agreement with the pure cores, both layouts."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import next_domain_id

from etv_bag.bag_reader import read_bag
from etv_bringup.run import main as run_main
from etv_bringup.run import run
from etv_bringup.scenario import load_scenario
from etv_bringup.simulate import simulate
from etv_core import contract
from etv_core.gains_format import load_gains

PAPER = load_scenario("paper")


def _median_tracking_error(bag) -> float:
    """Median |y_d - theta| with the reference held at the angle's receive times (realtime
    runs: the nodes' clocks start apart, so PWM edges fall anywhere in the window)."""
    ref, angle = bag.topics[contract.REFERENCE], bag.topics[contract.TRUTH_ANGLE]
    at = np.clip(np.searchsorted(ref.log_time, angle.log_time) - 1, 0, len(ref.values) - 1)
    return float(np.median(np.abs(ref.values[at] - angle.values)))


def _values(bag_dir):
    bag = read_bag(bag_dir)
    return {t: bag.topics[t].values for t in contract.DATA_TOPICS}


def test_lockstep_is_bit_for_bit_reproducible_and_equals_the_pure_cores(tmp_path):
    scenario = PAPER.with_overrides(duration=0.6, seed=3)
    a = run(scenario, out=tmp_path / "a", domain_id=next_domain_id(), progress=False)
    b = run(scenario, out=tmp_path / "b", domain_id=next_domain_id(), progress=False)
    assert a.ticks == b.ticks == 600
    va, vb = _values(a.bag), _values(b.bag)
    for topic in contract.DATA_TOPICS:
        assert len(va[topic]) == 600, topic
        np.testing.assert_array_equal(va[topic], vb[topic], err_msg=topic)
    cores = simulate(scenario, load_gains(a.bag / "gains.yaml"))
    for topic in contract.DATA_TOPICS:
        np.testing.assert_array_equal(va[topic], cores[topic], err_msg=topic)
    # the plate really moved towards pi/2 from limp-home
    assert va[contract.TRUTH_ANGLE][-1] == pytest.approx(np.pi / 2, abs=0.03)
    assert a.recorded[contract.VOLTAGE] == 600


def test_other_seed_changes_the_disturbance(tmp_path):
    a = run(
        PAPER.with_overrides(duration=0.2, seed=1),
        out=tmp_path / "a",
        domain_id=next_domain_id(),
        progress=False,
    )
    b = run(
        PAPER.with_overrides(duration=0.2, seed=2),
        out=tmp_path / "b",
        domain_id=next_domain_id(),
        progress=False,
    )
    da = _values(a.bag)[contract.TRUTH_DISTURBANCE]
    db = _values(b.bag)[contract.TRUTH_DISTURBANCE]
    assert not np.array_equal(da, db)


def test_realtime_in_process_runs_and_records_everything(tmp_path):
    result = run(
        PAPER.with_overrides(duration=1.0),
        mode="realtime",
        out=tmp_path / "rt",
        domain_id=next_domain_id(),
        progress=False,
    )
    bag = read_bag(result.bag)
    counts = {t: len(bag.topics[t].values) for t in contract.DATA_TOPICS}
    assert min(counts.values()) > 300  # ~1000 ticks on a loaded 2-core machine
    angle = bag.topics[contract.TRUTH_ANGLE].values
    assert _median_tracking_error(bag) < 0.01  # the loop closed in realtime
    assert np.ptp(angle) > 1.0  # ... and moved the plate


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_many_processes(tmp_path, mode):
    out = tmp_path / mode
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [
        str(Path(sys.executable).parent / "etv-run"),
        "--scenario",
        "paper",
        "--mode",
        mode,
        "--processes",
        "many",
        "--duration",
        "1.0",
        "--out",
        str(out),
        "--no-plots",
        "--quiet",
        "--domain-id",
        str(next_domain_id()),
    ]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    if mode == "realtime" and proc.returncode in (8, 16, 24):
        # a process starved for 50 ms (2 shared cores): the controller fell back and
        # recovered (8) or the plant's watchdog opened the bridge for a while (16); the
        # exit status says so, the summary names it, and the loop must still track below
        assert f"(exit {proc.returncode})" in proc.stdout and " 0 recovered" not in proc.stdout
    else:
        assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    bag = read_bag(out)
    angle = bag.topics[contract.TRUTH_ANGLE].values
    if mode == "lockstep":
        assert all(len(bag.topics[t].values) == 1000 for t in contract.DATA_TOPICS)
        assert angle[-1] == pytest.approx(np.pi / 2, abs=0.05)
    else:
        # each process starts its own clock, so the PWM edges fall anywhere in the window:
        # compare with the recorded reference, held at the angle's receive times
        assert _median_tracking_error(bag) < 0.01


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert run_main(["--scenario", "nope", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'nope'" in err and "Traceback" not in err
    with pytest.raises(SystemExit):
        run_main(["--duration", "-1"])


def test_exit_status_tells_a_faulty_run_from_a_healthy_one(tmp_path, capfd):
    common = ["--no-plots", "--quiet"]
    ok = run_main(
        ["--duration", "0.3", "--out", str(tmp_path / "ok"), "--domain-id", str(next_domain_id())]
        + common
    )
    assert ok == 0 and "health: ok (exit 0)" in capfd.readouterr().out
    code = run_main(
        ["--scenario", "faults-dropout", "--duration", "1.3", "--out", str(tmp_path / "bad")]
        + ["--domain-id", str(next_domain_id())]
        + common
    )
    out = capfd.readouterr().out
    assert code == 4 + 8  # the observer's sensor fault, and the controller's fallback
    assert "health: fault + fallback (exit 12)" in out and "etv_observer: sensor fault" in out


def test_two_runs_on_one_domain_cannot_cross(tmp_path):
    """Started at the same instant, neither run sees the other before it starts: the check
    before tick 0 and during the run stops at least one with one line; a run that goes on
    alone records only its own messages and exits 0."""
    domain = str(next_domain_id())
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [str(Path(sys.executable).parent / "etv-run"), "--duration", "5", "--no-plots"]
    cmd += ["--quiet", "--domain-id", domain, "--out"]
    procs = [
        subprocess.Popen(
            cmd + [str(tmp_path / name)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        for name in ("a", "b")
    ]
    codes = []
    for name, p in zip(("a", "b"), procs):
        _, err = p.communicate(timeout=240)
        err = err.decode()
        assert "Traceback" not in err
        codes.append(p.returncode)
        if p.returncode == 0:
            bag = read_bag(tmp_path / name)
            assert all(bag.topics[t].count == 5000 for t in contract.DATA_TOPICS)
            continue
        assert p.returncode == 2, err[-2000:]
        line = next(x for x in err.splitlines() if x.startswith("etv-run: error:"))
        if "stalled" in line:  # the other run left before this one's next look
            assert "while a node not yet discovered" in line or "while /etv_" in line
        else:
            assert f"ROS_DOMAIN_ID {domain} is not this run's alone: /etv/" in line
            assert "publishers, expected 1: " in line and "(gid " in line
        assert "--isolate" in line
    assert 2 in codes


def test_isolate_takes_a_free_domain_and_prints_it(tmp_path, capfd):
    from conftest import _RANGE

    held = next_domain_id()  # reserved by this test process: --isolate must skip it
    code = run_main(
        ["--duration", "0.2", "--isolate", f"{_RANGE[0]}-{_RANGE[-1]}"]
        + ["--out", str(tmp_path / "iso"), "--no-plots", "--quiet"]
    )
    err = capfd.readouterr().err
    assert code == 0, err[-2000:]
    taken = int(err.split("isolated on ROS_DOMAIN_ID=")[1].split()[0])
    assert taken in _RANGE and taken != held


def test_duration_is_bounded_with_a_disk_estimate(tmp_path, capfd):
    assert run_main(["--duration", "1e12", "--out", str(tmp_path / "x")]) == 2
    err = capfd.readouterr().err
    line = next(x for x in err.splitlines() if x.startswith("etv-run: error:"))
    assert "beyond the limit of 3600 s" in line and "GB" in line and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_scenario_numbers_in_exponent_form_are_numbers(tmp_path):
    text = Path(__file__).parents[1] / "ros_ws/src/etv_bringup/etv_bringup/scenarios/paper.yaml"
    doc = text.read_text().replace("duration: 10.0", "duration: 1e-1")
    doc = doc.replace("disturbance.d_std: 1.0e-5", "disturbance.d_std: 1e-5")
    (tmp_path / "s.yaml").write_text(doc)
    scenario = load_scenario(str(tmp_path / "s.yaml"))
    assert scenario.duration == 0.1
    assert scenario.node_parameters()["etv_plant"]["disturbance.d_std"] == 1e-5
