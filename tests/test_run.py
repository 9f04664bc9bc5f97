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
