"""etv-bag reindex: a bag cut mid-chunk becomes readable by rosbags with every complete chunk."""

from __future__ import annotations

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from etv_bag.bag_reader import read_bag
from etv_bag.bag_writer import Rosbag2McapWriter, qos_profile
from etv_bag.reindex import ReindexError, reindex
from etv_core import contract

TOPICS = {t: (contract.FLOAT64, [qos_profile()]) for t in (contract.ANGLE, contract.VOLTAGE)}


def _rosbags_counts(bag_dir) -> dict:
    from rosbags.highlevel import AnyReader

    counts = {}
    with AnyReader([bag_dir]) as reader:
        for conn, _, raw in reader.messages():
            assert reader.deserialize(raw, conn.msgtype).data >= 0.0
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def test_a_bag_cut_mid_chunk_is_rebuilt_for_rosbags(tmp_path):
    bag_dir = tmp_path / "run"
    writer = Rosbag2McapWriter(bag_dir, TOPICS, chunk_size=1 << 20, custom_data={"seed": "7"})
    file = bag_dir / writer.file_name
    for k in range(300):
        for topic in TOPICS:
            writer.add_message(topic, serialize_message(Float64(data=float(k))), k + 1, k + 1)
        if k == 199:
            writer.flush()  # the first 200 ticks: one complete chunk on disk
            writer._stream.flush()
            complete = file.stat().st_size
    writer.flush()
    writer._stream.close()  # the process dies: no summary, no footer
    with open(file, "r+b") as f:
        f.truncate(complete + 1000)  # and the second chunk is cut
    with pytest.raises(Exception):  # noqa: B017 - whatever rosbags raises for a cut file
        _rosbags_counts(bag_dir)
    cut = read_bag(bag_dir)
    assert not cut.complete
    done = reindex(bag_dir)
    assert not done["had_footer"] and done["counts"] == {t: cut.topics[t].count for t in TOPICS}
    assert done["counts"] == {t: 200 for t in TOPICS}  # every message of the complete chunk
    assert _rosbags_counts(bag_dir) == done["counts"]
    again = read_bag(bag_dir)
    assert again.complete and again.custom_data["seed"] == "7"
    assert again.statistics_counts == done["counts"]
    assert (bag_dir / (writer.file_name + ".cut")).exists()


def test_not_a_bag_is_one_error(tmp_path):
    with pytest.raises(ReindexError, match="not a bag directory"):
        reindex(tmp_path)
    (tmp_path / "x.mcap").write_bytes(b"hello")
    with pytest.raises(ReindexError, match="not an MCAP file"):
        reindex(tmp_path)
