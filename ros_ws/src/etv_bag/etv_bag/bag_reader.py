"""Read a rosbag2 bag into numpy arrays per topic (pure: mcap + mcap_ros2, no rclpy).

Both storages: ``mcap`` (Jazzy's default) here, ``sqlite3`` (``.db3``) in
:mod:`etv_bag.bag_sqlite`, chosen by the file's suffix.

The file is read sequentially, record by record, so a bag whose recorder was
killed (no summary, no footer, a torn last chunk) still yields every message
of its complete chunks; :attr:`Bag.complete` tells the two cases apart.

``std_msgs/msg/Float64`` payloads are decoded in bulk with numpy (a 4-byte CDR
encapsulation header and one double); every other type is decoded with
``mcap_ros2``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Header, Message, Schema, Statistics
from mcap.stream_reader import StreamReader

from etv_core import contract

FLOAT64 = "std_msgs/msg/Float64"
_CDR_LE = b"\x00\x01\x00\x00"
_CDR_BE = b"\x00\x00\x00\x00"


class BagReadError(ValueError):
    """The bag is missing, empty, or not a readable rosbag2 bag."""


@dataclass
class TopicData:
    """One topic: receive times, source times and values, in file order sorted by log time."""

    name: str
    type: str
    log_time: np.ndarray  # int64 ns, the recorder's clock at receipt
    publish_time: np.ndarray  # int64 ns, the publisher's source timestamp (system clock)
    values: np.ndarray | None  # float64 for Float64 topics, else None
    messages: list = field(default_factory=list)  # decoded messages for other types

    @property
    def count(self) -> int:
        return int(self.log_time.size)


@dataclass
class Bag:
    """The contents of one bag."""

    path: Path
    files: list[Path]
    metadata: dict | None  # rosbag2_bagfile_information, if metadata.yaml was readable
    topics: dict[str, TopicData]
    complete: bool  # every file ended with a footer
    statistics_counts: dict[str, int] | None  # per-topic counts from the Statistics record

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def start_ns(self) -> int | None:
        firsts = [int(t.log_time[0]) for t in self.topics.values() if t.count]
        return min(firsts) if firsts else None

    @property
    def end_ns(self) -> int | None:
        lasts = [int(t.log_time[-1]) for t in self.topics.values() if t.count]
        return max(lasts) if lasts else None

    @property
    def duration_ns(self) -> int:
        start, end = self.start_ns, self.end_ns
        return end - start if start is not None and end is not None else 0

    namespace: str = "/"  # the loop's namespace (custom_data), if it ran in one

    @property
    def custom_data(self) -> dict:
        return dict((self.metadata or {}).get("custom_data") or {})

    def series(self, topic: str) -> tuple[np.ndarray, np.ndarray]:
        """``(t, values)`` of a Float64 topic, ``t`` in seconds from the bag's first message."""
        data = self.topics.get(topic)
        if data is None or data.values is None:
            raise BagReadError(f"bag {str(self.path)!r} has no Float64 topic {topic!r}")
        t0 = self.start_ns or 0
        return (data.log_time - t0) * 1e-9, data.values


def _bag_files(path: Path) -> tuple[list[Path], dict | None, Path]:
    if not path.exists():
        raise BagReadError(f"no bag at {str(path)!r}")
    if path.is_file():
        return [path], None, path.parent
    metadata = None
    meta_path = path / "metadata.yaml"
    if meta_path.is_file():
        try:
            doc = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise BagReadError(
                f"unreadable {str(meta_path)!r}: invalid YAML (truncated?): "
                f"{getattr(exc, 'problem', None) or exc}"
            ) from None
        metadata = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
        if not isinstance(metadata, dict):
            raise BagReadError(
                f"unreadable {str(meta_path)!r}: no 'rosbag2_bagfile_information'"
                " mapping (empty or not a rosbag2 metadata file)"
            )
        rel = metadata.get("relative_file_paths") or []
        if not isinstance(rel, list) or not all(isinstance(p, str) for p in rel):
            raise BagReadError(
                f"unreadable {str(meta_path)!r}: relative_file_paths must be a list of file names"
            )
        files = [path / Path(p).name for p in rel]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise BagReadError(f"bag {str(path)!r} is missing {', '.join(missing)}")
    else:
        files = sorted(path.glob("*.mcap")) or sorted(path.glob("*.db3"))
    if not files:
        raise BagReadError(f"bag {str(path)!r} has no .mcap file (nor a sqlite3 .db3)")
    return files, metadata, path


def _decode_float64(datas: list[bytes]) -> np.ndarray | None:
    if not datas:
        return np.empty(0)
    if any(len(d) != 12 for d in datas):
        return None
    raw = np.frombuffer(b"".join(datas), dtype=np.uint8).reshape(-1, 12)
    header = raw[:, :4]
    little = np.all(header == np.frombuffer(_CDR_LE, np.uint8), axis=1)
    big = np.all(header == np.frombuffer(_CDR_BE, np.uint8), axis=1)
    if not np.all(little | big):
        return None
    values = np.empty(len(datas))
    payload = np.ascontiguousarray(raw[:, 4:])
    values[little] = payload[little].view("<f8").ravel()
    values[big] = payload[big].view(">f8").ravel()
    return values


def read_bag(path, allow_empty: bool = False, decode_all: bool = True) -> Bag:
    """Read a bag directory (or a single ``.mcap`` or ``.db3`` file).

    Raises :class:`BagReadError` when the bag is missing, is not MCAP or sqlite3, or
    holds no message (unless ``allow_empty``). ``decode_all=False`` skips decoding
    non-Float64 messages (their times are still read).
    """
    from mcap_ros2.decoder import DecoderFactory

    path = Path(path)
    files, metadata, bag_dir = _bag_files(path)
    if all(f.suffix == ".db3" for f in files):
        return _read_sqlite(path, files, metadata, bag_dir, allow_empty, decode_all)
    schemas: dict[tuple[Path, int], Schema] = {}
    raw: dict[str, dict] = {}
    complete = True
    stats_counts: dict[str, int] | None = {}
    factory = DecoderFactory()
    for file in files:
        if file.stat().st_size == 0:
            raise BagReadError(f"{str(file)!r} is empty")
        channels: dict[int, Channel] = {}
        header = footer = False
        with open(file, "rb") as stream:
            try:
                for record in StreamReader(stream).records:
                    if isinstance(record, Message):
                        entry = raw[channels[record.channel_id].topic]
                        entry["log"].append(record.log_time)
                        entry["pub"].append(record.publish_time)
                        entry["data"].append(record.data)
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                        schema = schemas.get((file, record.schema_id))
                        raw.setdefault(
                            record.topic,
                            {
                                "type": schema.name if schema else "",
                                "channel": record,
                                "schema": schema,
                                "log": [],
                                "pub": [],
                                "data": [],
                            },
                        )
                    elif isinstance(record, Schema):
                        schemas[(file, record.id)] = record
                    elif isinstance(record, Statistics) and stats_counts is not None:
                        for cid, n in record.channel_message_counts.items():
                            topic = channels[cid].topic
                            stats_counts[topic] = stats_counts.get(topic, 0) + n
                    elif isinstance(record, Header):
                        header = True
                    elif isinstance(record, Footer):
                        footer = True
            except (McapError, struct.error, KeyError, ValueError, EOFError):
                if not header:
                    raise BagReadError(f"{str(file)!r} is not an MCAP file") from None
        complete = complete and footer
    if not complete:
        stats_counts = None
    topics: dict[str, TopicData] = {}
    for name, entry in raw.items():
        log = np.asarray(entry["log"], dtype=np.int64)
        pub = np.asarray(entry["pub"], dtype=np.int64)
        order = np.argsort(log, kind="stable")
        datas = [entry["data"][i] for i in order]
        values, messages = None, []
        if entry["type"] == FLOAT64:
            values = _decode_float64(datas)
        if values is None and (decode_all or entry["type"] == FLOAT64):
            decoder = factory.decoder_for(entry["channel"].message_encoding, entry["schema"])
            if decoder is None:
                kind = entry["type"] or "no schema"
                raise BagReadError(f"cannot decode topic {name!r} ({kind})")
            messages = [decoder(d) for d in datas]
            if entry["type"] == FLOAT64:
                values, messages = np.array([m.data for m in messages], dtype=float), []
        topics[name] = TopicData(name, entry["type"], log[order], pub[order], values, messages)
    bag = Bag(bag_dir if path.is_dir() else path, files, metadata, topics, complete, stats_counts)
    namespace = bag.custom_data.get("namespace")
    if namespace:
        bag.topics = _in_namespace(topics, namespace)
        bag.namespace = namespace
    if not allow_empty and bag.message_count == 0:
        state = "" if complete else " (file truncated before its first complete chunk)"
        raise BagReadError(f"bag {str(path)!r} holds no messages{state}")
    return bag


def _read_sqlite(path, files, metadata, bag_dir, allow_empty, decode_all) -> Bag:
    from etv_bag.bag_sqlite import read_sqlite_file

    parts: dict[str, list] = {}
    for file in files:
        if file.stat().st_size == 0:
            raise BagReadError(f"{str(file)!r} is empty")
        for name, (kind, log, values, messages) in read_sqlite_file(
            file, decode_all, _decode_float64, BagReadError
        ).items():
            parts.setdefault(name, []).append((kind, log, values, messages))
    topics = {}
    for name, chunks in parts.items():
        log = np.concatenate([c[1] for c in chunks])
        order = np.argsort(log, kind="stable")
        values = None
        if all(c[2] is not None for c in chunks):
            values = np.concatenate([c[2] for c in chunks])[order]
        messages = [m for c in chunks for m in c[3]]
        messages = [messages[i] for i in order] if messages else []
        topics[name] = TopicData(name, chunks[0][0], log[order], log[order], values, messages)
    counts = {name: data.count for name, data in topics.items()}
    bag = Bag(bag_dir if path.is_dir() else path, files, metadata, topics, True, counts)
    if not allow_empty and bag.message_count == 0:
        raise BagReadError(f"bag {str(path)!r} holds no messages")
    return bag


def message_counts(path) -> dict[str, int]:
    """Messages per topic in a bag (empty or not closed: what is readable)."""
    bag = read_bag(path, allow_empty=True, decode_all=False)
    return {name: data.count for name, data in bag.topics.items()}


def _in_namespace(topics: dict[str, TopicData], namespace: str) -> dict[str, TopicData]:
    """Topics of a loop recorded in ``namespace`` under their contract names
    (``/bank2/etv/angle`` -> ``/etv/angle``, ``TopicData.name`` keeps the recorded
    name); ``/diagnostics`` keeps only that loop's statuses, without the prefix."""
    prefix = namespace.rstrip("/") + "/"
    out = {}
    for name, data in topics.items():
        if name.startswith(prefix):
            out["/" + name[len(prefix) :]] = data
        elif name == contract.DIAGNOSTICS:
            for msg in data.messages:
                msg.status = [s for s in msg.status if s.name.startswith(prefix)]
                for s in msg.status:
                    s.name = "/" + s.name[len(prefix) :]
            out[name] = data
        else:
            out[name] = data
    return out
