"""Read a rosbag2 ``sqlite3`` bag (``.db3``, the storage before Jazzy) into the reader's types.

The tables are ``topics(id, name, type, ...)`` and ``messages(topic_id, timestamp,
data)``; bags from Iron on also hold ``message_definitions``, which decode any type
with ``mcap_ros2``. Older bags carry no definitions: ``std_msgs/msg/Float64`` and
``sensor_msgs/msg/JointState`` are decoded from definitions kept here. sqlite3 stores
one time per message (the recorder's receive time): it serves as both log and
publish time.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
from mcap.records import Schema

KNOWN_DEFINITIONS = {
    "sensor_msgs/msg/JointState": "\n".join(
        [
            "std_msgs/Header header",
            "string[] name",
            "float64[] position",
            "float64[] velocity",
            "float64[] effort",
            "=" * 80,
            "MSG: std_msgs/Header",
            "builtin_interfaces/Time stamp",
            "string frame_id",
            "=" * 80,
            "MSG: builtin_interfaces/Time",
            "int32 sec",
            "uint32 nanosec",
        ]
    ),
    "std_msgs/msg/Float64": "float64 data",
}


def read_sqlite_file(file: Path, decode_all: bool, decode_float64, error) -> dict:
    """``{topic: (type, log_ns, values, messages)}`` of one ``.db3`` file.

    ``decode_float64`` is the reader's bulk Float64 decoder; ``error`` its exception type.
    """
    from mcap_ros2.decoder import DecoderFactory

    try:
        conn = sqlite3.connect(f"file:{file}?mode=ro", uri=True)
        try:
            topics = conn.execute(
                "SELECT id, name, type, serialization_format FROM topics"
            ).fetchall()
            definitions = _definitions(conn)
            rows = conn.execute(
                "SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id"
            ).fetchall()
        finally:
            conn.close()
    except sqlite3.DatabaseError as exc:
        raise error(f"{str(file)!r} is not a rosbag2 sqlite3 file ({exc})") from None
    by_topic: dict[int, tuple[list, list]] = {tid: ([], []) for tid, *_ in topics}
    for tid, stamp, data in rows:
        if tid in by_topic:
            by_topic[tid][0].append(stamp)
            by_topic[tid][1].append(bytes(data))
    factory = DecoderFactory()
    out = {}
    for tid, name, kind, encoding in topics:
        stamps, datas = by_topic[tid]
        log = np.asarray(stamps, dtype=np.int64)
        values, messages = None, []
        if kind == "std_msgs/msg/Float64":
            values = decode_float64(datas)
        if values is None and (decode_all or kind == "std_msgs/msg/Float64") and datas:
            text = definitions.get(kind) or KNOWN_DEFINITIONS.get(kind)
            decoder = None
            if text is not None:
                schema = Schema(id=tid, name=kind, encoding="ros2msg", data=text.encode())
                decoder = factory.decoder_for(encoding or "cdr", schema)
            if decoder is None:
                raise error(f"cannot decode topic {name!r} ({kind}): the bag holds no definition")
            messages = [decoder(d) for d in datas]
            if kind == "std_msgs/msg/Float64":
                values, messages = np.array([m.data for m in messages], dtype=float), []
        out[name] = (kind, log, values, messages)
    return out


def _definitions(conn) -> dict[str, str]:
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if "message_definitions" not in tables:
        return {}
    rows = conn.execute(
        "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
    )
    return {kind: text for kind, enc, text in rows if enc == "ros2msg" and text}
