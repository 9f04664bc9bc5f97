"""etv-run end to end: lockstep determinism, agreement with the pure cores, both layouts."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import STARVED_REALTIME_EXITS, finish, next_domain_id

from etv_bag.bag_reader import read_bag
from etv_bringup.run import main as run_main
from etv_bringup.run import run
from etv_bringup.scenario import load_scenario
from etv_bringup.simulate import simulate
from etv_core import contract
from etv_core.gains_format import load_gains

PAPER = load_scenario("paper")


def _assert_realtime_promise(bag) -> None:
    """What realtime promises on a busy 2-core machine: every node ticked and published,
    the recorder lost nothing, every command is finite and within the supply, and the
    plate stayed within its stops. How well it tracks there is a benchmark's figure
    (benchmarks/bench_realtime.py), not a test's."""
    counts = {t: len(bag.topics[t].values) for t in contract.DATA_TOPICS}
    assert min(counts.values()) >= 20, counts  # every node ticked (how often is a benchmark)
    lost = json.loads(bag.custom_data.get("lost_messages", "{}"))
    assert sum(lost.values()) == 0, lost
    u = bag.topics[contract.VOLTAGE].values
    assert np.isfinite(u).all() and np.abs(u).max() <= 12.0
    theta = bag.topics[contract.TRUTH_ANGLE].values
    params = load_scenario("paper").physical()
    assert params.theta_min <= theta.min() and theta.max() <= params.theta_max


def _assert_starvation_reported(output: str, code: int, bag) -> None:
    """A starved realtime run's summary names its exit status, and every fallback of the
    controller recovered but perhaps the last, which the end of the run cut short: the
    controller's last power-stage request in the bag is off."""
    assert f"(exit {code})" in output, output
    for times, recovered in re.findall(
        r"fallback: \S+: (\d+) time\(s\), \d+ ticks, (\d+) recovered", output
    ):
        assert int(times) - int(recovered) in (0, 1), output
        if int(times) > int(recovered):
            assert bag.topics[contract.POWER_STAGE].values[-1] == contract.POWER_STAGE_OFF, output


def _kill(procs) -> None:
    """Kill what a failed ``finish`` of another process left running."""
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait()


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
    _check_clock(a.bag, b.bag, 600)
    # recorded from the publishers in the process (Recorder.tap): each message stamped with
    # the tick it was published in, the same in reruns
    ticks = np.arange(600, dtype=np.int64) * 1_000_000
    for bag in (read_bag(a.bag), read_bag(b.bag)):
        for topic in contract.DATA_TOPICS + contract.SAFETY_TOPICS:
            np.testing.assert_array_equal(bag.topics[topic].log_time, ticks, topic)


def _check_clock(bag_a, bag_b, ticks: int) -> None:
    """Lockstep bags hold /clock, tick k at k ms in the message and as its log time, equal in
    reruns and read by rosbags and mcap-ros2-support; the wall-clock start is in metadata."""
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader

    ca, cb = (read_bag(b).topics[contract.CLOCK_TOPIC] for b in (bag_a, bag_b))
    expected = np.arange(ticks, dtype=np.int64) * 1_000_000
    np.testing.assert_array_equal(ca.log_time, expected)
    np.testing.assert_array_equal(cb.log_time, expected)
    carried = [m.clock.sec * 1_000_000_000 + m.clock.nanosec for m in ca.messages]
    assert carried == expected.tolist()
    with AnyReader([Path(bag_a)]) as reader:
        conns = [c for c in reader.connections if c.topic == contract.CLOCK_TOPIC]
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(conns)]
    assert [m.clock.nanosec for m in msgs[:3]] == [0, 1_000_000, 2_000_000]
    assert len(msgs) == ticks
    mcap_file = next(Path(bag_a).glob("*.mcap"))
    clocks = [m for m in read_ros2_messages(str(mcap_file), topics=[contract.CLOCK_TOPIC])]
    assert len(clocks) == ticks and clocks[-1].log_time_ns == expected[-1]
    wall = int(read_bag(bag_a).custom_data["wall_clock_start_ns"])
    assert wall < int(read_bag(bag_b).custom_data["wall_clock_start_ns"])


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_two_processes(tmp_path, mode):
    """--processes two: reference, observer and controller in a second process; lockstep
    still equals the pure cores bit for bit, realtime closes the loop: the plate leaves
    limp-home (0.1 rad) for the PWM's pi/2, which it would not without commands from the far
    process (how closely it tracks on a loaded machine is bench_realtime.py's figure; a
    median-error bound here failed at load 10, the far process starved to 682 ticks in
    2 s)."""
    scenario = PAPER.with_overrides(duration=0.6 if mode == "lockstep" else 2.0, seed=3)
    result = run(
        scenario,
        mode,
        "two",
        tmp_path / mode,
        domain_id=next_domain_id(),
        progress=False,
        local_bus=mode == "realtime",  # realtime as the etv-run command runs it: the start
        # signal then reaches this process's nodes on the bus and the far ones through DDS
    )
    assert result.processes == "two"
    if mode == "lockstep":
        values = _values(result.bag)
        cores = simulate(scenario, load_gains(result.bag / "gains.yaml"))
        for topic in contract.DATA_TOPICS:
            np.testing.assert_array_equal(values[topic], cores[topic], err_msg=topic)
    else:
        bag = read_bag(result.bag)
        _assert_realtime_promise(bag)
        assert bag.topics[contract.TRUTH_ANGLE].values.max() > 1.0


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
    _assert_realtime_promise(read_bag(result.bag))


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
    starved = mode == "realtime" and proc.returncode in STARVED_REALTIME_EXITS
    if not starved:
        assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    bag = read_bag(out)
    if starved:
        _assert_starvation_reported(proc.stdout + proc.stderr, proc.returncode, bag)
    angle = bag.topics[contract.TRUTH_ANGLE].values
    if mode == "lockstep":
        assert all(len(bag.topics[t].values) == 1000 for t in contract.DATA_TOPICS)
        assert angle[-1] == pytest.approx(np.pi / 2, abs=0.05)
        clock = bag.topics[contract.CLOCK_TOPIC].log_time
        np.testing.assert_array_equal(clock, np.arange(1000, dtype=np.int64) * 1_000_000)
        # the clock master runs ticks ahead here (MANY_AHEAD): the nodes wait for their
        # inputs all the same, so the signals are the pure cores' bit for bit
        cores = simulate(PAPER.with_overrides(duration=1.0), load_gains(out / "gains.yaml"))
        for topic in contract.DATA_TOPICS:
            np.testing.assert_array_equal(bag.topics[topic].values, cores[topic], err_msg=topic)
    else:
        assert contract.CLOCK_TOPIC not in bag.topics  # realtime: no simulated time
        _assert_realtime_promise(bag)  # each process starts its own clock


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert run_main(["--scenario", "nope", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'nope'" in err and "Traceback" not in err
    with pytest.raises(SystemExit):
        run_main(["--duration", "-1"])


def test_two_namespaced_loops_share_a_domain_without_crossing(tmp_path):
    """Two lockstep runs at once on one domain, in /bank1 and /bank2, with different
    references: each bag equals the pure cores of its own scenario, bit for bit."""
    import yaml

    from etv_bringup.scenario import SCENARIO_DIR

    other = tmp_path / "other.yaml"
    doc = yaml.safe_load((SCENARIO_DIR / "paper.yaml").read_text())
    doc["reference"]["amplitude"] = 1.0
    doc["description"] = "PWM 0..1 rad"
    other.write_text(yaml.safe_dump(doc))
    domain = next_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    runs = {"bank1": "paper", "bank2": str(other)}
    procs = {
        ns: subprocess.Popen(
            [sys.executable, "-m", "etv_bringup.run", "--scenario", sc, "--duration", "0.8"]
            + ["--seed", "2", "--namespace", ns, "--domain-id", str(domain), "--quiet"]
            + ["--no-plots", "--out", str(tmp_path / ns)],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for ns, sc in runs.items()
    }
    try:
        outs = {ns: finish(p, 240)[0] for ns, p in procs.items()}
    finally:
        _kill(procs.values())
    for ns, p in procs.items():
        assert p.returncode == 0, outs[ns]
    for ns, sc in runs.items():
        bag = read_bag(tmp_path / ns)
        assert bag.namespace == f"/{ns}"
        assert bag.topics[contract.ANGLE].name == f"/{ns}/etv/angle"
        scenario = load_scenario(sc).with_overrides(duration=0.8, seed=2)
        cores = simulate(scenario, load_gains(tmp_path / ns / "gains.yaml"))
        for topic in contract.DATA_TOPICS:
            np.testing.assert_array_equal(bag.topics[topic].values, cores[topic], err_msg=topic)


def test_bag_records_the_plant_parameters_the_run_used(tmp_path):
    """A plant override in the scenario reaches the bag, and floors use it."""
    import json

    import yaml

    from etv_bringup.scenario import SCENARIO_DIR
    from etv_bringup.summary import bag_plant_params, edge_floor

    doc = yaml.safe_load((SCENARIO_DIR / "paper.yaml").read_text())
    doc["plant"]["Kt"] = 0.7 * load_scenario("paper").physical().Kt
    path = tmp_path / "weak.yaml"
    path.write_text(yaml.safe_dump(doc))
    scenario = load_scenario(str(path)).with_overrides(duration=0.2)
    result = run(scenario, out=tmp_path / "bag", domain_id=next_domain_id(), progress=False)
    bag = read_bag(result.bag)
    recorded = json.loads(bag.custom_data["plant_params"])
    assert recorded["Kt"] == pytest.approx(doc["plant"]["Kt"])
    params = bag_plant_params(bag)
    assert params.Kt == pytest.approx(doc["plant"]["Kt"])
    weak = edge_floor(params, 0.1, 1.2)
    nominal = edge_floor("dv-e5", 0.1, 1.2)
    assert weak > nominal  # a weaker motor cannot move as fast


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
    # long enough (in wall time, at several x real time) for discovery to find the other run
    cmd = [str(Path(sys.executable).parent / "etv-run"), "--duration", "30", "--no-plots"]
    cmd += ["--quiet", "--domain-id", domain, "--out"]
    procs = [
        subprocess.Popen(
            cmd + [str(tmp_path / name)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        for name in ("a", "b")
    ]
    codes = []
    try:
        for name, p in zip(("a", "b"), procs):
            _, err = finish(p, 240)
            err = err.decode()
            assert "Traceback" not in err
            codes.append(p.returncode)
            if p.returncode == 0:
                bag = read_bag(tmp_path / name)
                assert all(bag.topics[t].count == 30000 for t in contract.DATA_TOPICS)
                continue
            assert p.returncode == 2, err[-2000:]
            line = next(x for x in err.splitlines() if x.startswith("etv-run: error:"))
            if "stalled" in line:  # the other run left before this one's next look
                assert "while a node not yet discovered" in line or "while /etv_" in line
            elif "another process sent messages on this run's topics (" in line:
                assert f"ROS_DOMAIN_ID {domain} is not this run's alone: " in line
            else:
                assert f"ROS_DOMAIN_ID {domain} is not this run's alone: /etv/" in line
                assert "publishers, expected 1: " in line and "(gid " in line
            assert "--isolate" in line
    finally:
        _kill(procs)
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


@pytest.mark.parametrize("processes", ["one", "two"])
def test_etv_run_on_the_local_bus_equals_the_pure_cores(tmp_path, processes):
    """The etv-run command: its process's nodes talk without DDS (etv_ros.local_bus), still
    bit for bit the pure cores, every message of the process stamped with its tick."""
    scenario = PAPER.with_overrides(duration=0.5, seed=4)
    out = tmp_path / processes
    cmd = [str(Path(sys.executable).parent / "etv-run"), "--duration", "0.5", "--seed", "4"]
    cmd += ["--processes", processes, "--out", str(out), "--no-plots", "--quiet"]
    cmd += ["--domain-id", str(next_domain_id())]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "talk without DDS" in proc.stderr
    values = _values(out)
    cores = simulate(scenario, load_gains(out / "gains.yaml"))
    for topic in contract.DATA_TOPICS:
        assert len(values[topic]) == 500, topic
        np.testing.assert_array_equal(values[topic], cores[topic], err_msg=topic)
    bag = read_bag(out)
    local = contract.DATA_TOPICS + contract.SAFETY_TOPICS if processes == "one" else ()
    for topic in local:  # recorded at the publish (Recorder.tap), on the bus too
        np.testing.assert_array_equal(
            bag.topics[topic].log_time, np.arange(500, dtype=np.int64) * 1_000_000, topic
        )
    assert len(bag.topics[contract.DIAGNOSTICS].log_time) > 0  # the nodes' own, tapped
    assert sum(json.loads(bag.custom_data["lost_messages"]).values()) == 0
