"""Rebuild a bag cut short (SIGKILL, power loss, disk full), as ``ros2 bag reindex`` does.

An MCAP file that never got its summary and footer still holds every chunk that
was flushed before the cut. :func:`reindex` reads the file record by record up to
the first incomplete record, then writes the messages of every complete chunk
into a new file through :class:`etv_bag.bag_writer.Rosbag2McapWriter`, which
writes the summary, the indexes, the footer and a metadata.yaml with the true
counts, so rosbags, Foxglove and every other standard reader open it. Topics keep
their type and offered QoS; ``custom_data`` comes from the old metadata.yaml. The
cut file is kept beside it as ``<file>.cut``.
"""

from __future__ import annotations

import os
import shutil
import struct
import tempfile
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import StreamReader

from etv_bag.bag_writer import Rosbag2McapWriter


class ReindexError(ValueError):
    """The bag cannot be rebuilt (not a bag, not MCAP, nothing recoverable)."""


def _salvage(file: Path) -> tuple[dict, list, bool]:
    """(channel id -> (topic, type, qos), messages, had a footer) of one MCAP file."""
    schemas: dict = {}
    channels: dict = {}
    messages: list = []
    footer = False
    with open(file, "rb") as stream:
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, Message):
                    messages.append(record)
                elif isinstance(record, Channel):
                    qos = yaml.safe_load(record.metadata.get("offered_qos_profiles", "[]")) or []
                    channels[record.id] = (record.topic, schemas.get(record.schema_id, ""), qos)
                elif isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Footer):
                    footer = True
        except (McapError, struct.error, EOFError, ValueError):
            pass  # the cut: everything before it has been read
    return channels, messages, footer


def reindex(bag_dir) -> dict:
    """Rebuild ``bag_dir`` in place; returns what was recovered (messages per topic)."""
    bag_dir = Path(bag_dir)
    files = sorted(bag_dir.glob("*.mcap")) if bag_dir.is_dir() else []
    if not files:
        raise ReindexError(f"{str(bag_dir)!r} is not a bag directory with an .mcap file")
    if len(files) > 1:
        raise ReindexError(f"{str(bag_dir)!r} holds {len(files)} .mcap files; one expected")
    file = files[0]
    with open(file, "rb") as f:
        if f.read(8) != b"\x89MCAP0\r\n":
            raise ReindexError(f"{str(file)!r} is not an MCAP file")
    channels, messages, footer = _salvage(file)
    if not channels:
        raise ReindexError(f"{str(file)!r}: cut before its first channel; nothing to recover")
    custom: dict = {}
    try:
        info = yaml.safe_load((bag_dir / "metadata.yaml").read_text(encoding="utf-8"))
        custom = info["rosbag2_bagfile_information"].get("custom_data") or {}
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        pass
    topics = {topic: (type_name, qos) for topic, type_name, qos in channels.values()}
    with tempfile.TemporaryDirectory(dir=bag_dir.parent) as tmp:
        new_dir = Path(tmp) / bag_dir.name
        with Rosbag2McapWriter(new_dir, topics, custom_data=custom) as writer:
            for m in sorted(messages, key=lambda m: m.log_time):
                writer.add_message(channels[m.channel_id][0], m.data, m.log_time, m.publish_time)
            counts = writer.counts
        os.replace(file, file.with_name(file.name + ".cut"))
        shutil.move(str(new_dir / writer.file_name), str(bag_dir / writer.file_name))
        os.replace(new_dir / "metadata.yaml", bag_dir / "metadata.yaml")
    return {"file": str(bag_dir / writer.file_name), "had_footer": footer, "counts": counts}
