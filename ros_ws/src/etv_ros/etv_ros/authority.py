"""Command authority: accept a topic from one publisher only.

rclpy 7.1.6 (the PyPI Jazzy build) hands a subscription callback a message info
without the publisher's gid (its keys: ``source_timestamp``, ``received_timestamp``,
``publication_sequence_number``, ``reception_sequence_number``), so a message
cannot be attributed to a writer directly. What is there: the graph (every
publisher's node name and gid) and each writer's own publication sequence
number, which rises by one per message. :class:`CommandAuthority` locks onto
one publisher, the only one on the topic when the first message arrives, or
the node named by ``source`` (``/namespace/name``), and then

* while it is the only publisher, accepts every message (and follows its
  sequence number);
* while others are on the topic, accepts only the message that continues the
  owner's sequence (``last + 1``) and rejects every other (counted in
  ``rejected``), naming the intruders (``intruders``: node and gid);
* once the owner has left and another publisher remains, accepts nothing.

A second publisher present before the first message leaves nothing to lock onto:
every message is rejected until one publisher remains (the plant's watchdog then
keeps the bridge off).
"""

from __future__ import annotations


def _name(info) -> str:
    ns = info.node_namespace.rstrip("/")
    gid = ".".join(f"{b:02x}" for b in info.endpoint_gid)
    return f"{ns}/{info.node_name} (gid {gid})"


class CommandAuthority:
    """Gate for one topic's messages: ``accept(message_info) -> bool``."""

    def __init__(self, node, topic: str, source: str = ""):
        self._node, self.topic, self.source = node, topic, source
        self.owner: str | None = None  # name of the accepted publisher
        self._owner_gid: tuple | None = None
        self._seq: int | None = None
        self._count = -1  # publishers on the topic when last looked
        self._others: list[str] = []
        self._owner_present = False
        self.intruders: list[str] = []  # every other publisher seen on the topic
        self.rejected = 0

    def _look(self) -> None:
        """Refresh owner and intruders from the graph (only when the count changed)."""
        n = self._node.count_publishers(self.topic)
        if n == self._count:
            return
        self._count = n
        infos = self._node.get_publishers_info_by_topic(self.topic)
        if self._owner_gid is None:
            mine = [
                i
                for i in infos
                if not self.source or f"{i.node_namespace.rstrip('/')}/{i.node_name}" == self.source
            ]
            if len(mine) == 1 and (self.source or len(infos) == 1):
                self._owner_gid, self.owner = tuple(mine[0].endpoint_gid), _name(mine[0])
        self._others = [_name(i) for i in infos if tuple(i.endpoint_gid) != self._owner_gid]
        self.intruders += [name for name in self._others if name not in self.intruders]
        self._owner_present = any(tuple(i.endpoint_gid) == self._owner_gid for i in infos)

    def accept(self, info: dict) -> bool:
        self._look()
        seq = info.get("publication_sequence_number")
        if self._owner_gid is None:
            ok = False
        elif not self._others:
            ok = self._owner_present or self._count == 0
        else:
            ok = self._owner_present and self._seq is not None and seq == self._seq + 1
        if ok:
            self._seq = seq
        else:
            self.rejected += 1
        return ok

    @property
    def contested(self) -> bool:
        """Others are (or were, at the last look) publishing on the topic."""
        return bool(self._others)
