"""``std_msgs/Float64`` as the bytes on the wire, for the 1 kHz publishes and inputs.

A publish of the serialised message skips building a ``Float64`` object and its
conversion (about 2.5 us of CPU each, 11 times a tick), a raw subscription skips
building one per message (about 5 us a callback); the messages on the wire are the
same (``test_wire_and_clock`` checks the bytes against rclpy's serialisation).
"""

from __future__ import annotations

import struct

_FLOAT64 = struct.Struct("<4sd")
_DATA = {True: struct.Struct("<d"), False: struct.Struct(">d")}
_CDR_LE = b"\x00\x01\x00\x00"  # CDR encapsulation header: little endian, no options


def float64_cdr(value: float) -> bytes:
    """The serialised ``std_msgs/msg/Float64`` with ``data = value``."""
    return _FLOAT64.pack(_CDR_LE, value)


def publish_float(publisher, value: float) -> None:
    """Publish ``Float64(data=value)`` on a ``Float64`` publisher."""
    publisher.publish(_FLOAT64.pack(_CDR_LE, value))


def float64_value(data: bytes) -> float:
    """``data`` of a serialised ``std_msgs/msg/Float64`` (byte 1 of the header: endianness)."""
    return _DATA[data[1] == 1].unpack_from(data, 4)[0]
