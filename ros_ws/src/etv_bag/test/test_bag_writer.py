"""Rosbag2McapWriter: rosbag2 (Jazzy, v9) layout, read back by independent readers."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from etv_bag.bag_reader import read_bag
from etv_bag.bag_writer import (
    BagWriteError,
    Rosbag2McapWriter,
    dump_qos_profiles,
    message_definition,
    qos_profile,
    share_dirs,
    type_description_hash,
)
from etv_core import contract

N = 50
QOS = [qos_profile("keep_last", contract.QOS.depth, "reliable", "volatile")]
TOPICS = {t: (ty, QOS) for t, ty in contract.TOPIC_TYPES.items()}


def _diag(k: int) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp.sec = k
    msg.status = [
        DiagnosticStatus(
            name="etv_plant",
            message=f"tick {k}",
            hardware_id="etv",
            values=[KeyValue(key="misses", value=str(k))],
        )
    ]
    return msg


def _write(bag_dir: Path, n: int = N, **kwargs) -> dict:
    """Write n ticks (every data topic + /diagnostics); return what was written per topic."""
    written = {t: [] for t in TOPICS}
    with Rosbag2McapWriter(bag_dir, TOPICS, **kwargs) as writer:
        for k in range(n):
            log, pub = 1_000_000 * k + 5, 2_000_000_000 + 1_000_000 * k
            for i, topic in enumerate(contract.DATA_TOPICS + contract.SAFETY_TOPICS):
                value = k + i / 100.0
                writer.add_message(topic, serialize_message(Float64(data=value)), log, pub)
                written[topic].append((log, pub, value))
            writer.add_message(contract.DIAGNOSTICS, serialize_message(_diag(k)), log, pub)
            written[contract.DIAGNOSTICS].append((log, pub, k))
    return written


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> tuple[Path, dict]:
    bag_dir = tmp_path_factory.mktemp("bags") / "run1"
    return bag_dir, _write(bag_dir)


def _metadata(bag_dir: Path) -> dict:
    return yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_layout_and_metadata_fields(bag):
    bag_dir, written = bag
    assert sorted(p.name for p in bag_dir.iterdir()) == ["metadata.yaml", "run1_0.mcap"]
    meta = _metadata(bag_dir)
    assert list(meta) == [
        "version",
        "storage_identifier",
        "duration",
        "starting_time",
        "message_count",
        "topics_with_message_count",
        "compression_format",
        "compression_mode",
        "relative_file_paths",
        "files",
        "custom_data",
        "ros_distro",
    ]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy"
    assert meta["compression_format"] == "" and meta["compression_mode"] == ""
    assert meta["relative_file_paths"] == ["run1_0.mcap"]
    assert meta["message_count"] == N * len(TOPICS)
    assert meta["starting_time"] == {"nanoseconds_since_epoch": 5}
    assert meta["duration"] == {"nanoseconds": 1_000_000 * (N - 1)}
    assert meta["files"] == [
        {
            "path": "run1_0.mcap",
            "starting_time": meta["starting_time"],
            "duration": meta["duration"],
            "message_count": N * len(TOPICS),
        }
    ]
    assert meta["custom_data"] is None
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert list(topics) == list(TOPICS)
    for name, entry in topics.items():
        tm = entry["topic_metadata"]
        assert list(tm) == [
            "name",
            "type",
            "serialization_format",
            "offered_qos_profiles",
            "type_description_hash",
        ]
        assert tm["type"] == contract.TOPIC_TYPES[name]
        assert tm["serialization_format"] == "cdr"
        assert tm["offered_qos_profiles"] == QOS  # v9: a YAML list, not a string
        assert tm["type_description_hash"].startswith("RIHS01_")
        assert entry["message_count"] == len(written[name])


def test_yaml_text_as_yaml_cpp_emits_it(bag):
    text = (bag[0] / "metadata.yaml").read_text()
    assert text.startswith(
        "rosbag2_bagfile_information:\n  version: 9\n"
        "  storage_identifier: mcap\n  duration:\n    nanoseconds: "
    )
    assert (
        "  topics_with_message_count:\n    - topic_metadata:\n"
        "        name: /etv/reference\n        type: std_msgs/msg/Float64\n"
        "        serialization_format: cdr\n        offered_qos_profiles:\n"
        f"          - history: keep_last\n            depth: {contract.QOS.depth}\n"
    ) in text
    assert '  compression_format: ""\n  compression_mode: ""\n' in text
    assert text.endswith("  custom_data: ~\n  ros_distro: jazzy")


def test_channel_qos_string_is_rosbag2s():
    assert dump_qos_profiles(QOS) == (
        f"- history: keep_last\n  depth: {contract.QOS.depth}\n  reliability: reliable\n"
        "  durability: volatile\n"
        "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  liveliness: automatic\n"
        "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  avoid_ros_namespace_conventions: false"
    )
    assert dump_qos_profiles([]) == "[]"


def test_mcap_records(bag):
    bag_dir, _ = bag
    meta = _metadata(bag_dir)
    with open(bag_dir / "run1_0.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == N * len(TOPICS)
        assert summary.chunk_indexes and all(
            ci.message_index_offsets for ci in summary.chunk_indexes
        )
        assert all(ci.compression == "" for ci in summary.chunk_indexes)
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == set(contract.TOPIC_TYPES.values())
        assert all(s.encoding == "ros2msg" for s in schemas.values())
        by_name = {
            t["topic_metadata"]["name"]: t["topic_metadata"]
            for t in meta["topics_with_message_count"]
        }
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            # rosbags returns no message when these two differ in any way
            assert (
                yaml.safe_load(channel.metadata["offered_qos_profiles"])
                == by_name[channel.topic]["offered_qos_profiles"]
            )
            assert (
                channel.metadata["topic_type_hash"]
                == by_name[channel.topic]["type_description_hash"]
            )
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        assert len(records) == 2 and set(records[-1].metadata) == {"serialized_metadata"}
        assert yaml.safe_load(records[-1].metadata["serialized_metadata"]) == meta
        assert yaml.safe_load(records[0].metadata["serialized_metadata"])["message_count"] == 0
        assert {m.sequence for _, _, m in reader.iter_messages()} == {0}


def test_message_definitions_as_rosbag2_builds_them():
    share = next(d for d in share_dirs() if (d / "std_msgs/msg/Float64.msg").is_file())
    assert message_definition(contract.FLOAT64) == (share / "std_msgs/msg/Float64.msg").read_text()
    text = message_definition(contract.DIAGNOSTIC_ARRAY)
    parts = text.split("\n" + "=" * 80 + "\n")
    assert parts[0] == (share / "diagnostic_msgs/msg/DiagnosticArray.msg").read_text()
    headers = [p.split("\n", 1)[0] for p in parts[1:]]
    assert headers == [
        "MSG: diagnostic_msgs/DiagnosticStatus",
        "MSG: diagnostic_msgs/KeyValue",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    assert parts[4].split("\n", 1)[1] == (share / "builtin_interfaces/msg/Time.msg").read_text()
    clock = message_definition(contract.CLOCK).split("\n" + "=" * 80 + "\n")
    assert [p.split("\n", 1)[0] for p in clock[1:]] == ["MSG: builtin_interfaces/Time"]


def test_type_hashes():
    assert type_description_hash(contract.FLOAT64).startswith("RIHS01_705ba9c3")
    with pytest.raises(BagWriteError):
        type_description_hash("std_msgs/msg/NoSuchType")


def test_rosbags_reads_every_message(bag):
    from rosbags.highlevel import AnyReader

    bag_dir, written = bag
    got = {t: [] for t in TOPICS}
    with AnyReader([bag_dir]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {
            t: len(v) for t, v in written.items()
        }
        for conn, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            value = msg.data if conn.msgtype == contract.FLOAT64 else msg.header.stamp.sec
            got[conn.topic].append((timestamp, value))
    for topic, rows in written.items():
        assert got[topic] == [(log, value) for log, _, value in rows]


def test_mcap_ros2_decodes_every_message(bag):
    from mcap_ros2.decoder import DecoderFactory

    bag_dir, written = bag
    got = {t: [] for t in TOPICS}
    with open(bag_dir / "run1_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            value = msg.data if schema.name == contract.FLOAT64 else msg.header.stamp.sec
            got[channel.topic].append((message.log_time, message.publish_time, value))
    assert got == {t: [tuple(r) for r in rows] for t, rows in written.items()}


def test_bag_reader_matches_writer(bag):
    bag_dir, written = bag
    data = read_bag(bag_dir)
    assert data.complete and data.statistics_counts == {t: N for t in TOPICS}
    for topic in contract.DATA_TOPICS:
        td = data.topics[topic]
        assert td.log_time.tolist() == [r[0] for r in written[topic]]
        assert td.publish_time.tolist() == [r[1] for r in written[topic]]
        assert td.values.tolist() == [r[2] for r in written[topic]]
    assert [m.status[0].message for m in data.topics[contract.DIAGNOSTICS].messages] == [
        f"tick {k}" for k in range(N)
    ]


def test_provisional_metadata_and_truncation_after_flush(tmp_path):
    bag_dir = tmp_path / "killed"
    writer = Rosbag2McapWriter(bag_dir, TOPICS, chunk_size=2048, flush_period=3600.0)
    provisional = _metadata(bag_dir)
    assert provisional["message_count"] == 0
    assert provisional["starting_time"] == {"nanoseconds_since_epoch": 2**63 - 1}
    mcap_path = bag_dir / "killed_0.mcap"
    for k in range(40):
        writer.add_message(contract.ANGLE, serialize_message(Float64(data=float(k))), k, k)
    writer.flush()
    flushed = mcap_path.stat().st_size
    for k in range(40, 400):
        writer.add_message(contract.ANGLE, serialize_message(Float64(data=float(k))), k, k)
    writer.flush()
    whole = mcap_path.read_bytes()  # what a killed writer leaves: no summary, no footer
    writer.close()
    assert len(whole) > flushed + 4096
    cut_dir = tmp_path / "cut"
    cut_dir.mkdir()
    for cut in (
        flushed,
        flushed + 1,
        flushed + 100,
        (flushed + len(whole)) // 2,
        len(whole) - 1,
        len(whole),
    ):
        (cut_dir / "cut_0.mcap").write_bytes(whole[:cut])
        got = read_bag(cut_dir / "cut_0.mcap")
        assert not got.complete
        values = got.topics[contract.ANGLE].values.tolist()
        assert values[:40] == [float(k) for k in range(40)]
        assert values == [float(k) for k in range(len(values))]
    assert len(values) == 400


def test_errors(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "metadata.yaml").write_text("x")
    with pytest.raises(BagWriteError, match="already holds a bag"):
        Rosbag2McapWriter(tmp_path / "full", TOPICS)
    (tmp_path / "file").write_text("x")
    with pytest.raises(BagWriteError, match="is a file"):
        Rosbag2McapWriter(tmp_path / "file", TOPICS)
    (tmp_path / "with_params" / "params").mkdir(parents=True)  # other files may be there
    Rosbag2McapWriter(tmp_path / "with_params", TOPICS).close()
    with pytest.raises(BagWriteError, match="no .* file for"):
        Rosbag2McapWriter(tmp_path / "bad_type", {"/x": ("std_msgs/msg/Nope", QOS)})
    with pytest.raises(BagWriteError, match="chunk_size"):
        Rosbag2McapWriter(tmp_path / "bad_chunk", TOPICS, chunk_size=0)
    with Rosbag2McapWriter(tmp_path / "ok", TOPICS) as writer:
        with pytest.raises(BagWriteError, match="not declared"):
            writer.add_message("/undeclared", b"", 0, 0)
    writer.flush()  # no-op once closed
    with pytest.raises(BagWriteError, match="closed"):
        writer.add_message(contract.ANGLE, b"", 0, 0)


def test_batches_write_the_same_file_as_single_messages(tmp_path):
    """add_messages (the recorder's batch path) = add_message per message, byte for byte,
    also when a batch crosses chunk boundaries."""
    batches = {
        topic: [
            (1_000_000 * k + 5, 2_000_000_000 + k, serialize_message(Float64(data=k + i / 10)))
            for k in range(300)
        ]
        for i, topic in enumerate(contract.DATA_TOPICS)
    }
    files = []
    for name, batched in (("single", False), ("batched", True)):
        with Rosbag2McapWriter(
            tmp_path / name / "bag", TOPICS, chunk_size=2048, flush_period=1e6
        ) as writer:
            for start in range(0, 300, 70):
                for topic, messages in batches.items():
                    part = messages[start : start + 70]
                    if batched:
                        writer.add_messages(topic, part)
                    else:
                        for log, pub, data in part:
                            writer.add_message(topic, data, log, pub)
        files.append((tmp_path / name / "bag" / "bag_0.mcap").read_bytes())
    assert files[0] == files[1]
    assert read_bag(tmp_path / "batched" / "bag").topics[contract.ANGLE].count == 300
