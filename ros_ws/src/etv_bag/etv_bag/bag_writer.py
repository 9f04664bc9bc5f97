"""A rosbag2-compatible (Jazzy, metadata version 9) MCAP bag writer, free of rclpy.

Layout, as ``ros2 bag record -s mcap`` writes it::

    <bag_dir>/metadata.yaml
    <bag_dir>/<name>_0.mcap        # <name> = basename of bag_dir

The MCAP file has profile ``ros2``, one ``ros2msg`` schema per type holding the
full definition text as rosbag2 builds it (root ``.msg`` verbatim, then each
dependency once, depth-first in sorted order, behind an 80 ``=`` delimiter),
``cdr`` channels carrying ``offered_qos_profiles`` and ``topic_type_hash``
metadata, a ``rosbag2`` metadata record with key ``serialized_metadata``
(written at open and again at close; the last one wins), small uncompressed
chunks, message indexes, chunk indexes and statistics.

Crash behaviour: ``metadata.yaml`` is written (provisionally) at open and
rewritten at close. A chunk goes to disk when it reaches ``chunk_size``, on
:meth:`flush`, and with the first message written ``flush_period`` seconds
(wall time) after the previous flush, so a writer killed outright leaves a
file whose complete chunks can be read sequentially (see
:mod:`etv_bag.bag_reader`); only :meth:`close` writes the summary and footer.

Timestamps: ``log_time`` and ``publish_time`` are whatever the caller passes
(nanoseconds); the recorder documents which clock each one is.
"""

from __future__ import annotations

import json
import os
import re
import struct
import sys
import time
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import accumulate, chain
from pathlib import Path

import yaml
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import CompressionType, IndexType, Writer

VERSION = 9
ROS_DISTRO = "jazzy"
STORAGE_ID = "mcap"
INFINITE = {"sec": 9223372036, "nsec": 854775807}
"""RMW_DURATION_INFINITE as rosbag2 writes it."""
TIME_MAX = 2**63 - 1
"""rosbag2's starting_time before the first message (time_point max)."""

QosProfile = dict
"""One offered QoS profile in rosbag2 v9 form (see :func:`qos_profile`)."""


class BagWriteError(ValueError):
    """The bag cannot be written (bad directory, unknown type or topic)."""


def qos_profile(
    history: str = "keep_last",
    depth: int = 10,
    reliability: str = "reliable",
    durability: str = "volatile",
) -> QosProfile:
    """A QoS profile in the key order and v9 names of rosbag2's ``qos.cpp``.

    Deadline, lifespan and liveliness lease are infinite, liveliness automatic,
    as for every rclpy profile that does not set them.
    """
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(INFINITE),
        "lifespan": dict(INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


# --- YAML as yaml-cpp emits it (block style, 2-space indent, "" for empty strings) ---

_PLAIN = re.compile(r"^[A-Za-z0-9_/][A-Za-z0-9_/.\-]*$")


def _scalar(value) -> str:
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    text = str(value)
    if text == "":
        return '""'
    if _PLAIN.match(text) and yaml.safe_load(text) == text:
        return text
    return json.dumps(text)


def _is_block(value) -> bool:
    return isinstance(value, (dict, list)) and len(value) > 0


def _emit_map(node: Mapping, indent: int, lines: list[str], first_prefix: str | None = None):
    pad = " " * indent
    for i, (key, value) in enumerate(node.items()):
        lead = first_prefix if (i == 0 and first_prefix is not None) else pad
        if _is_block(value):
            lines.append(f"{lead}{key}:")
            _emit_block(value, indent + 2, lines)
        elif isinstance(value, (dict, list)):
            lines.append(f"{lead}{key}: {'{}' if isinstance(value, dict) else '[]'}")
        else:
            lines.append(f"{lead}{key}: {_scalar(value)}")


def _emit_block(value, indent: int, lines: list[str]):
    if isinstance(value, dict):
        _emit_map(value, indent, lines)
        return
    pad = " " * indent
    for item in value:
        if isinstance(item, dict) and item:
            _emit_map(item, indent + 2, lines, first_prefix=pad + "- ")
        elif _is_block(item):
            lines.append(pad + "-")
            _emit_block(item, indent + 2, lines)
        else:
            lines.append(f"{pad}- {_scalar(item)}")


def yaml_dump(value) -> str:
    """``YAML::Dump`` of a dict or list: block style, no trailing newline."""
    lines: list[str] = []
    _emit_block(value, 0, lines)
    return "\n".join(lines)


def dump_qos_profiles(profiles: Sequence[QosProfile]) -> str:
    """The channel's ``offered_qos_profiles`` string (``serialize_rclcpp_qos_vector``)."""
    return yaml_dump(list(profiles)) if profiles else "[]"


# --- message definitions and type hashes from the installed interface packages ---

_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
}


def share_dirs() -> list[Path]:
    """``<prefix>/share`` for every prefix on AMENT_PREFIX_PATH, then the interpreter's."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return list(dict.fromkeys(Path(p) / "share" for p in prefixes))


def _split_type(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise BagWriteError(f"invalid ROS type name {type_name!r}")


def _interface_file(type_name: str, suffix: str) -> Path:
    pkg, ns, name = _split_type(type_name)
    for share in share_dirs():
        path = share / pkg / ns / f"{name}{suffix}"
        if path.is_file():
            return path
    raise BagWriteError(f"no {suffix} file for {type_name!r} under AMENT_PREFIX_PATH")


def _msg_dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` full text of ``type_name`` (rosbag2's LocalMessageDefinitionSource)."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagWriteError(f"max recursion depth resolving {type_name!r}")
        text = _interface_file(name, ".msg").read_text(encoding="utf-8")
        result = text
        for dep in _msg_dependencies(text, _split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + "=" * 80 + "\n" + f"MSG: {dep}\n" + append(dep, depth - 1)
        return result

    return append(type_name, 50)


def type_description_hash(type_name: str) -> str:
    """The RIHS01 type hash, from the installed type description (``<Type>.json``)."""
    data = json.loads(_interface_file(type_name, ".json").read_text(encoding="utf-8"))
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return entry["hash_string"]
    raise BagWriteError(f"no type hash for {type_name!r} in its type description")


# --- the writer ---


def bag_dir_problem(path: Path) -> str | None:
    """Why ``path`` cannot receive a new bag (it is a file, or already holds a bag), or None.

    Other files (a run's parameter files, say) may already be there.
    """
    if not path.exists():
        return None
    if not path.is_dir():
        return f"bag directory {str(path)!r} is a file"
    if (path / "metadata.yaml").exists() or any(path.glob("*.mcap")):
        return f"bag directory {str(path)!r} already holds a bag"
    return None


_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""An MCAP Message record up to its data: opcode 0x05, length, channel, sequence, times."""


class _MessageIndex(MessageIndex):
    """mcap's MessageIndex, its records packed in one call (mcap packs 2 per entry)."""

    def write(self, stream) -> None:
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(self.records) * 16)
        stream.write(struct.pack(f"<{2 * len(self.records)}Q", *chain.from_iterable(self.records)))
        stream.finish_record()


class _BatchWriter(Writer):
    """mcap's Writer plus :meth:`add_messages`: a batch of one channel's messages in one
    call (mcap's ``add_message`` builds a record object per message: about 4 x the cost).
    It fills the same chunk, index and statistics state as ``add_message`` does
    (mcap 1.x internals; ``test_bag_writer`` checks the files are byte-identical)."""

    def add_messages(self, channel_id: int, messages: Sequence[tuple[int, int, bytes]]) -> None:
        """Append ``(log_time, publish_time, data)`` messages, ``sequence`` 0; a chunk is
        closed after the message that takes it past ``chunk_size``, as ``add_message`` does."""
        limit = self._Writer__chunk_size
        ends = list(accumulate(31 + len(m[2]) for m in messages))  # bytes after each message
        i, base = 0, 0
        while i < len(messages):
            room = limit - self._Writer__chunk_builder.count + base
            j = min(max(bisect_right(ends, room, lo=i) + 1, i + 1), len(messages))
            self._append(channel_id, messages[i:j])
            self._Writer__maybe_finalize_chunk()
            base, i = ends[j - 1], j

    def _append(self, channel_id: int, messages) -> None:
        chunk = self._Writer__chunk_builder
        stats = self._Writer__statistics
        times = [m[0] for m in messages]
        first, last, n = min(times), max(times), len(messages)
        stats.message_start_time = (
            first if stats.message_count == 0 else min(first, stats.message_start_time)
        )
        stats.message_end_time = max(last, stats.message_end_time)
        stats.channel_message_counts[channel_id] += n
        stats.message_count += n
        chunk.message_start_time = (
            first if chunk.num_messages == 0 else min(chunk.message_start_time, first)
        )
        chunk.message_end_time = max(chunk.message_end_time, last)
        index = chunk.message_indices.get(channel_id)
        if not index:
            index = chunk.message_indices[channel_id] = _MessageIndex(
                channel_id=channel_id, records=[]
            )
        records = index.records
        buffer = chunk.record_writer._buffer
        offset = buffer.tell()
        head = _MESSAGE_HEAD.pack
        parts = []
        for log_time, publish_time, data in messages:
            size = len(data)
            records.append((log_time, offset))
            parts.append(head(5, 22 + size, channel_id, 0, log_time, publish_time))
            parts.append(data)
            offset += 31 + size
        buffer.write(b"".join(parts))
        chunk.num_messages += n


@dataclass
class _Topic:
    name: str
    type: str
    qos: list
    type_hash: str
    channel_id: int = 0
    count: int = 0


class Rosbag2McapWriter:
    """Writes one rosbag2 bag directory with a single MCAP file.

    ``topics`` maps topic name -> ``(type_name, qos_profiles)``, where
    ``qos_profiles`` is a list of :func:`qos_profile` dicts (one per publisher,
    as rosbag2 records the offers it saw). The directory may exist but must not
    hold a bag already. Not thread-safe: call from one thread.
    """

    def __init__(
        self,
        bag_dir: str | os.PathLike,
        topics: Mapping[str, tuple[str, Sequence[QosProfile]]],
        *,
        chunk_size: int = 128 * 1024,
        flush_period: float = 0.5,
        custom_data: Mapping[str, str] | None = None,
    ):
        if chunk_size <= 0:
            raise BagWriteError(f"chunk_size must be > 0, got {chunk_size!r}")
        if not flush_period > 0.0:
            raise BagWriteError(f"flush_period must be > 0, got {flush_period!r}")
        self.path = Path(bag_dir)
        problem = bag_dir_problem(self.path)
        if problem:
            raise BagWriteError(problem)
        if not topics:
            raise BagWriteError("a bag needs at least one topic")
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._topics = {
            name: _Topic(name, type_name, [dict(q) for q in qos], type_description_hash(type_name))
            for name, (type_name, qos) in topics.items()
        }
        definitions = {t.type: message_definition(t.type) for t in self._topics.values()}
        self.file_name = f"{self.path.name}_0.mcap"
        try:
            self._open(definitions, chunk_size, flush_period)
        except OSError as exc:
            raise BagWriteError(
                f"cannot write {self.path / self.file_name}: {exc.strerror or exc}"
            ) from None

    def _open(self, definitions: dict, chunk_size: int, flush_period: float) -> None:
        """Create the directory and the file, write the header, schemas and channels."""
        self.path.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.path / self.file_name, "wb")
        self._writer = _BatchWriter(
            self._stream,
            chunk_size=chunk_size,
            compression=CompressionType.NONE,
            index_types=IndexType.ALL,
        )
        self._writer.start(profile="ros2", library="etv-suite rosbag2-mcap writer")
        schema_ids = {
            type_name: self._writer.register_schema(type_name, "ros2msg", text.encode("utf-8"))
            for type_name, text in definitions.items()
        }
        for topic in self._topics.values():
            topic.channel_id = self._writer.register_channel(
                topic.name,
                "cdr",
                schema_ids[topic.type],
                {
                    "offered_qos_profiles": dump_qos_profiles(topic.qos),
                    "topic_type_hash": topic.type_hash,
                },
            )
        self._channel_of = {t.name: t for t in self._topics.values()}
        self.message_count = 0
        self._start = TIME_MAX
        self._end = 0
        self._flush_period = float(flush_period)
        self._next_flush = time.monotonic() + self._flush_period
        self.closed = False
        self._write_metadata_record()
        self._write_metadata_yaml()
        self._stream.flush()

    # -- writing --

    def add_message(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Append one CDR-serialised message (``sequence`` 0, as rosbag2 writes)."""
        if self.closed:
            raise BagWriteError(f"bag {str(self.path)!r} is closed")
        entry = self._channel_of.get(topic)
        if entry is None:
            raise BagWriteError(f"topic {topic!r} was not declared when the bag was opened")
        self._writer.add_message(entry.channel_id, log_time_ns, data, publish_time_ns)
        entry.count += 1
        self.message_count += 1
        if log_time_ns < self._start:
            self._start = log_time_ns
        if log_time_ns > self._end:
            self._end = log_time_ns
        now = time.monotonic()
        if now >= self._next_flush:
            self._next_flush = now + self._flush_period
            self._writer.flush()

    def add_messages(self, topic: str, messages: Sequence[tuple[int, int, bytes]]) -> None:
        """Append a batch of ``(log_time_ns, publish_time_ns, data)`` messages of one topic,
        in order; the same bag as :meth:`add_message` once per message."""
        if self.closed:
            raise BagWriteError(f"bag {str(self.path)!r} is closed")
        entry = self._channel_of.get(topic)
        if entry is None:
            raise BagWriteError(f"topic {topic!r} was not declared when the bag was opened")
        if not messages:
            return
        self._writer.add_messages(entry.channel_id, messages)
        entry.count += len(messages)
        self.message_count += len(messages)
        self._start = min(self._start, min(m[0] for m in messages))
        self._end = max(self._end, max(m[0] for m in messages))
        now = time.monotonic()
        if now >= self._next_flush:
            self._next_flush = now + self._flush_period
            self._writer.flush()

    def flush(self) -> None:
        """Close the chunk in progress and push everything written so far to the OS.

        A no-op once the bag is closed.
        """
        if not self.closed:
            self._writer.flush()

    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write the final metadata.yaml."""
        if self.closed:
            return
        self.closed = True
        self._writer.flush()
        self._write_metadata_record()
        self._writer.finish()
        self._stream.close()
        self._write_metadata_yaml()

    def __enter__(self) -> Rosbag2McapWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- bookkeeping --

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {name: t.count for name, t in self._topics.items()}

    def metadata(self) -> dict:
        """The BagMetadata (rosbag2 v9 key order) for what has been written so far."""
        start = self._start if self.message_count else TIME_MAX
        duration = self._end - self._start if self.message_count else 0
        return {
            "version": VERSION,
            "storage_identifier": STORAGE_ID,
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": t.qos,
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.count,
                }
                for t in self._topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [
                {
                    "path": self.file_name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": self.message_count,
                }
            ],
            "custom_data": self.custom_data or None,
            "ros_distro": ROS_DISTRO,
        }

    def _write_metadata_record(self) -> None:
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml_dump(self.metadata())})

    def _write_metadata_yaml(self) -> None:
        text = yaml_dump({"rosbag2_bagfile_information": self.metadata()})
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, self.path / "metadata.yaml")
