"""The recorder node: nothing lost, bags readable by rosbags, signals finalise the bag."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from conftest import spin_until
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from etv_bag.bag_reader import read_bag
from etv_bag.bag_writer import qos_profile
from etv_bag.recorder_node import Recorder, main, offered_qos
from etv_core import contract
from etv_ros.entry import make_executor
from etv_ros.env import prepare_ros_env
from etv_ros.qos import clock_qos, topic_qos
from etv_ros.timing import BIN_US

N = 300
TOTAL = N * len(contract.TOPIC_TYPES)


def _publishers(node) -> dict:
    floats = contract.DATA_TOPICS + contract.SAFETY_TOPICS
    pubs = {t: node.create_publisher(Float64, t, topic_qos()) for t in floats}
    pubs[contract.DIAGNOSTICS] = node.create_publisher(
        DiagnosticArray, contract.DIAGNOSTICS, topic_qos()
    )
    return pubs


def _publish_tick(pubs: dict, k: int) -> None:
    for i, topic in enumerate(contract.DATA_TOPICS + contract.SAFETY_TOPICS):
        pubs[topic].publish(Float64(data=k + i / 100.0))
    diag = DiagnosticArray(status=[DiagnosticStatus(name="test", message=str(k))])
    pubs[contract.DIAGNOSTICS].publish(diag)


def _publish_all(executor, pubs: dict, done, n: int = N) -> None:
    """Publish n ticks, never more than a few ticks ahead of ``done(published)``."""
    assert spin_until(
        executor, lambda: all(p.get_subscription_count() for p in pubs.values()), timeout=20.0
    ), "recorder never matched the publishers"
    for k in range(n):
        _publish_tick(pubs, k)
        published = (k + 1) * len(pubs)
        assert spin_until(executor, lambda: done(published - 5 * len(pubs)), timeout=10.0)
    assert spin_until(executor, lambda: done(n * len(pubs)), timeout=10.0)


def _rosbags_counts_and_values(bag_dir: Path) -> tuple[dict, dict]:
    from rosbags.highlevel import AnyReader

    counts, values = {}, {}
    with AnyReader([bag_dir]) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.msgtype == contract.FLOAT64:
                values.setdefault(conn.topic, []).append(msg.data)
            elif conn.msgtype == contract.DIAGNOSTIC_ARRAY:
                values.setdefault(conn.topic, []).append(int(msg.status[0].message))
    return counts, values


@pytest.mark.parametrize("executor_kind", ["events", "single_threaded", "polling"])
def test_recorded_equals_published(ros_context, tmp_path, executor_kind):
    polling = executor_kind == "polling"  # its own thread, in no executor (etv-run's way)
    recorder = Recorder(tmp_path / "run", context=ros_context, polling=polling)
    node = rclpy.create_node("etv_test_publisher", context=ros_context)
    pubs = _publishers(node)
    executor = (
        SingleThreadedExecutor(context=ros_context)
        if executor_kind == "single_threaded"
        else make_executor(ros_context)
    )
    if polling:
        recorder.start()
    else:
        executor.add_node(recorder)
    executor.add_node(node)
    try:
        _publish_all(executor, pubs, lambda n: recorder.recorded() >= n)
        hashes = {t: str(node.get_publishers_info_by_topic(t)[0].topic_type_hash) for t in pubs}
    finally:
        executor.shutdown()
        recorder.destroy_node()
        node.destroy_node()
    assert recorder.counts == {t: N for t in contract.TOPIC_TYPES}
    assert recorder.recorded() == TOTAL and sum(recorder.lost.values()) == 0
    counts, values = _rosbags_counts_and_values(recorder.bag_dir)
    assert counts == recorder.counts
    for i, topic in enumerate(contract.DATA_TOPICS):
        assert values[topic] == [k + i / 100.0 for k in range(N)]
    assert values[contract.DIAGNOSTICS] == list(range(N))
    bag = read_bag(recorder.bag_dir)
    by_topic = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
        for t in bag.metadata["topics_with_message_count"]
    }
    assert by_topic == hashes  # RIHS01 as rclpy reports it for the publishers
    assert bag.custom_data["log_time_clock"] == "system"
    angle = bag.topics[contract.ANGLE]
    assert (angle.log_time >= angle.publish_time).all()  # both system clock: receipt after send
    delays = json.loads(bag.custom_data["transport_delay_us"])  # every topic came through DDS
    assert sorted(delays) == sorted(contract.TOPIC_TYPES)
    log_delay = float(np.median(angle.log_time - angle.publish_time)) / 1e3
    assert 0 < delays[contract.ANGLE] <= log_delay + BIN_US  # the middleware's receipt: no later


def test_tapped_publishers_are_recorded_without_a_reader(ros_context, tmp_path):
    """Recorder.tap (etv-run's way): the single-publisher topics of in-process publishers go
    to the bag from publish() itself, with no DDS reader; /diagnostics (every node
    publishes there) is still read through DDS. Every message, in order, nothing lost."""
    recorder = Recorder(tmp_path / "tap", context=ros_context, polling=True)
    node = rclpy.create_node("etv_test_tapped", context=ros_context)
    pubs = _publishers(node)
    tapped = recorder.tap(node.publishers)
    floats = contract.DATA_TOPICS + contract.SAFETY_TOPICS
    assert sorted(tapped) == sorted(floats) and sorted(recorder.tapped) == sorted(floats)
    assert [s.topic_name for s in recorder.subscriptions] == [contract.DIAGNOSTICS]
    assert all(recorder.matched()[t] == 1 for t in floats)
    executor = make_executor(ros_context)
    executor.add_node(node)
    recorder.start()
    try:
        diag = pubs[contract.DIAGNOSTICS]
        assert spin_until(executor, lambda: diag.get_subscription_count() > 0, timeout=20.0)
        for k in range(N):
            _publish_tick(pubs, k)
        assert spin_until(executor, lambda: recorder.recorded() >= TOTAL, timeout=10.0)
    finally:
        executor.shutdown()
        recorder.destroy_node()
        node.destroy_node()
    assert recorder.counts == {t: N for t in contract.TOPIC_TYPES}
    assert sum(recorder.lost.values()) == 0
    counts, values = _rosbags_counts_and_values(recorder.bag_dir)
    assert counts == recorder.counts
    for i, topic in enumerate(floats):
        assert values[topic] == [k + i / 100.0 for k in range(N)], topic
    assert values[contract.DIAGNOSTICS] == list(range(N))
    bag = read_bag(recorder.bag_dir)
    angle = bag.topics[contract.ANGLE]
    assert (angle.log_time <= angle.publish_time).all()  # both taken at the publish, in order
    assert list(json.loads(bag.custom_data["transport_delay_us"])) == [contract.DIAGNOSTICS]


def test_log_time_is_sim_time(ros_context, tmp_path):
    recorder = Recorder(
        tmp_path / "sim",
        context=ros_context,
        use_sim_time=True,
        topics={contract.ANGLE: contract.FLOAT64, contract.CLOCK_TOPIC: contract.CLOCK},
    )
    node = rclpy.create_node("etv_test_clock", context=ros_context)
    clock_pub = node.create_publisher(Clock, contract.CLOCK_TOPIC, clock_qos())
    pub = node.create_publisher(Float64, contract.ANGLE, topic_qos())
    executor = make_executor(ros_context)
    executor.add_node(recorder)
    executor.add_node(node)
    sim_ns = 5_250_000_000
    try:
        assert spin_until(
            executor,
            lambda: clock_pub.get_subscription_count() > 0 and pub.get_subscription_count() > 0,
            timeout=20.0,
        )
        clock_pub.publish(Clock(clock=Time(nanoseconds=sim_ns).to_msg()))
        assert spin_until(executor, lambda: recorder.get_clock().now().nanoseconds == sim_ns)
        wall_before = time.time_ns()
        for k in range(10):
            pub.publish(Float64(data=float(k)))
        assert spin_until(
            executor,
            lambda: (
                recorder.recorded(contract.ANGLE) == 10
                and recorder.recorded(contract.CLOCK_TOPIC) == 1
            ),
        )
        clock_hash = str(node.get_publishers_info_by_topic(contract.CLOCK_TOPIC)[0].topic_type_hash)
    finally:
        executor.shutdown()
        recorder.destroy_node()
        node.destroy_node()
    bag = read_bag(recorder.bag_dir)
    angle = bag.topics[contract.ANGLE]
    assert angle.log_time.tolist() == [sim_ns] * 10  # node clock: simulated time
    assert (angle.publish_time >= wall_before).all()  # source timestamp: system clock
    assert bag.custom_data["log_time_clock"] == "ros_time_sim"
    assert bag.topics[contract.CLOCK_TOPIC].messages[0].clock.sec == 5
    assert bag.topics[contract.CLOCK_TOPIC].log_time.tolist() == [sim_ns]  # the time it carries
    meta = {
        t["topic_metadata"]["name"]: t["topic_metadata"]
        for t in bag.metadata["topics_with_message_count"]
    }
    assert meta[contract.CLOCK_TOPIC]["type_description_hash"] == clock_hash
    counts, _ = _rosbags_counts_and_values(recorder.bag_dir)
    assert counts == {contract.ANGLE: 10, contract.CLOCK_TOPIC: 1}


def _recorder_env(domain_id: int) -> dict:
    env = prepare_ros_env(dict(os.environ))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


def _on_disk(bag_dir: Path) -> int:
    try:
        return read_bag(bag_dir, allow_empty=True, decode_all=False).message_count
    except ValueError:
        return 0


@pytest.mark.parametrize(
    "sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL], ids=["SIGTERM", "SIGINT", "SIGKILL"]
)
def test_signal_leaves_readable_bag(ros_context, domain_id, tmp_path, sig):
    bag_dir = tmp_path / "proc"
    exe = Path(sys.executable).with_name("etv-record")
    proc = subprocess.Popen(
        [str(exe), "--out", str(bag_dir), "--flush-period", "0.1"],
        env=_recorder_env(domain_id),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    node = rclpy.create_node("etv_test_signal", context=ros_context)
    pubs = _publishers(node)
    executor = make_executor(ros_context)
    executor.add_node(node)
    n = 100
    try:
        last = {"t": 0.0, "n": 0}

        def flushed(count: int) -> bool:  # what the recorder has put on disk
            if last["n"] < count and time.monotonic() - last["t"] > 0.1:
                last["t"], last["n"] = time.monotonic(), _on_disk(bag_dir)
            return last["n"] >= count

        _publish_all(executor, pubs, flushed, n)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        executor.shutdown()
        node.destroy_node()
    assert "Traceback" not in err, err
    bag = read_bag(bag_dir)
    assert {t: d.count for t, d in bag.topics.items()} == {t: n for t in contract.TOPIC_TYPES}
    if sig == signal.SIGKILL:  # no footer: etv-bag reindex rebuilds it for every reader
        assert proc.returncode == -signal.SIGKILL and not bag.complete
        from etv_bringup.bag_cli import main as bag_main

        assert bag_main(["reindex", str(bag_dir)]) == 0
        assert read_bag(bag_dir).complete and (bag_dir / f"{bag_dir.name}_0.mcap.cut").exists()
    else:
        assert proc.returncode == 0 and bag.complete
    counts, _ = _rosbags_counts_and_values(bag_dir)
    assert counts == {t: n for t in contract.TOPIC_TYPES}


def test_offered_qos_is_the_contract_profile():
    assert offered_qos(topic_qos()) == [
        qos_profile("keep_last", contract.QOS.depth, "reliable", "volatile")
    ]
    assert offered_qos(clock_qos())[0]["reliability"] == "reliable"


def test_cli_help_and_bad_output(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0 and "--out DIR" in capsys.readouterr().out
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "metadata.yaml").write_text("x")
    assert main(["--out", str(tmp_path / "taken")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
def test_disk_full_is_one_line_naming_the_path_and_keeps_what_was_flushed(ros_context, tmp_path):
    recorder = Recorder(tmp_path / "bag", context=ros_context, flush_period=0.05)
    node = rclpy.create_node("etv_test_full", context=ros_context)
    pubs = _publishers(node)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(recorder)
    executor.add_node(node)
    try:
        _publish_all(executor, pubs, lambda n: recorder.recorded() >= n, 20)
        recorder.flush()  # 20 ticks on disk
        # the disk fills up: every further write fails with ENOSPC, as on a full disk
        recorder._writer._writer._Writer__stream = open("/dev/full", "wb")  # noqa: SIM115
        for k in range(20, 40):
            _publish_tick(pubs, k)
        assert spin_until(executor, lambda: recorder.write_error is not None, 10)
    finally:
        executor.shutdown()
        recorder.destroy_node()  # no traceback: nothing more to write
        node.destroy_node()
    mcap = tmp_path / "bag" / "bag_0.mcap"
    assert recorder.write_error.startswith(f"cannot write {mcap}: No space left on device;")
    assert "etv-bag reindex" in recorder.write_error
    from etv_bag.reindex import reindex

    done = reindex(tmp_path / "bag")
    assert all(n >= 20 for n in done["counts"].values())  # what was flushed is kept
    assert read_bag(tmp_path / "bag").complete
