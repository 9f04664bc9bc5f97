"""``std_msgs/Float64`` as the bytes on the wire, for the 1 kHz publishes.

A publish of the serialised message skips building a ``Float64`` object and its
conversion (about 2.5 us of CPU each, 11 times a tick); subscribers see the same
message (``test_wire`` checks the bytes equal rclpy's serialisation).
"""

from __future__ import annotations

import struct

_FLOAT64 = struct.Struct("<4sd")
_CDR_LE = b"\x00\x01\x00\x00"  # CDR encapsulation header: little endian, no options


def float64_cdr(value: float) -> bytes:
    """The serialised ``std_msgs/msg/Float64`` with ``data = value``."""
    return _FLOAT64.pack(_CDR_LE, value)


def publish_float(publisher, value: float) -> None:
    """Publish ``Float64(data=value)`` on a ``Float64`` publisher."""
    publisher.publish(_FLOAT64.pack(_CDR_LE, value))
