"""Command authority: follow a topic's messages from one publisher only.

rclpy 7.1.6 (the PyPI Jazzy build) gives a subscription no publisher gid with a
message (its message info holds ``source_timestamp``, ``received_timestamp``,
``publication_sequence_number``, ``reception_sequence_number``). What it does give
is the writer's **publication sequence number**: DDS numbers every writer's samples
1, 2, 3, ... by itself (a publisher cannot choose them), so the owner's messages
form one unbroken run and any other writer's do not continue it.

:class:`CommandAuthority` locks onto the only publisher on the topic when the first
message arrives (and the node named by ``source``, ``/namespace/name``, if given),
then accepts a message when its number continues the owner's last one (``last <
seq <= last + window``); that costs a dict lookup, no graph query. Any other
message is looked at against the graph (``get_publishers_info_by_topic``, again
only when the publisher count changed):

* another publisher is on the topic: the message is an intruder's, rejected and
  counted (``rejected``), the others named (``intruders``); the owner's commands
  keep being followed;
* the owner is alone: messages were dropped by the reader (a stalled process), the
  count resynchronises; after an intruder has left, ``holdoff`` (the QoS depth, the
  most the reader can still hold of its messages) non-continuing messages are
  rejected first;
* the owner has left the graph: the next publisher alone on the topic takes over (a
  restarted controller; a process killed with SIGKILL leaves the graph when its DDS
  lease expires, up to 20 s with Fast DDS's defaults).

An intruder whose count reaches the owner's can land one message inside the window
(a few, if the reader dropped messages and its count skipped past the owner's); the
owner's next message then repeats a number already accepted or lies beyond the window.
While another publisher is on the topic, either makes the two streams **contested** and
nothing is followed (the plant's watchdog opens the bridge, the safe state) until the
owner is alone again and ``holdoff`` messages have passed.
Without sequence numbers (another RMW) every message is judged by the graph alone:
followed only while the owner is the topic's only publisher.
"""

from __future__ import annotations

from etv_core import contract

SEQUENCE = "publication_sequence_number"


def publisher_name(info) -> str:
    """``/namespace/node (gid ..)`` of a graph endpoint (``a node not yet discovered``
    while its participant has not announced the node)."""
    gid = ".".join(f"{b:02x}" for b in info.endpoint_gid)
    if info.node_name.startswith("_NODE_NAME_UNKNOWN_"):
        return f"a node not yet discovered (gid {gid})"
    return f"{info.node_namespace.rstrip('/')}/{info.node_name} (gid {gid})"


class CommandAuthority:
    """Gate for one topic's messages: ``accept(info) -> bool``, called once per message
    with its message info (a dict, or None where the executor gives none)."""

    def __init__(
        self,
        node,
        topic: str,
        source: str = "",
        holdoff: int = contract.QOS.depth,
        window: int = 16,
    ):
        self._node, self.source = node, source
        self.topic = node.resolve_topic_name(contract.relative(topic))  # in the namespace
        self.holdoff, self.window = holdoff, window
        self.owner: str | None = None  # the accepted publisher
        self._owner_gid: tuple | None = None
        self._last: int | None = None  # the owner's last accepted sequence number
        self._count = -1  # publishers on the topic at the last look
        self._others = False  # another publisher is on the topic
        self.contested = False  # two streams in the owner's range: nothing is followed
        self.pending = 0  # non-continuing messages still to reject after an intrusion
        self.intruders: list[str] = []  # every other publisher seen on the topic
        self.rejected = 0

    def accept(self, info=None) -> bool:
        seq = info.get(SEQUENCE) if info else None
        last = self._last
        if seq is not None and last is not None and not self.contested:
            if last < seq <= last + self.window:
                self._last = seq
                return True
        ok = self._judge(seq)
        if not ok:
            self.rejected += 1
        return ok

    def _judge(self, seq: int | None) -> bool:
        """A message that does not continue the owner's run, judged by the graph."""
        self._look()
        if self._owner_gid is None:
            return False
        if self._others:
            last = self._last
            if seq is None or (last is not None and seq >= last - self.window):
                # it repeats the owner's range, or skips beyond it (the reader dropped
                # messages: the owner's next one, or an intruder's that passed it)
                self.contested = True  # cannot be told apart
            return False
        if self.pending or self.contested:  # alone again, after an intrusion
            if self.pending:
                self.pending -= 1
                return False
            self.contested = False
        if seq is not None and self._last is not None and seq <= self._last:
            return False  # an old number: not the owner's next message
        self._last = seq
        return True

    def _look(self) -> None:
        """Owner, intruders and whether the owner is alone (again only when the count changed)."""
        n = self._node.count_publishers(self.topic)
        if n == self._count and self._owner_gid is not None:
            return
        self._count = n
        infos = self._node.get_publishers_info_by_topic(self.topic)
        if self._owner_gid not in {tuple(i.endpoint_gid) for i in infos}:
            self._owner_gid, self._last = None, None  # gone (or none yet)
            self.contested, self.pending = False, 0
        if self._owner_gid is None:
            mine = [
                i
                for i in infos
                if not self.source or f"{i.node_namespace.rstrip('/')}/{i.node_name}" == self.source
            ]
            if len(infos) == 1 and len(mine) == 1:
                self._owner_gid, self.owner = tuple(mine[0].endpoint_gid), publisher_name(mine[0])
                self._others = False  # a new owner: what was queued is its own or the old one's
        others = [publisher_name(i) for i in infos if tuple(i.endpoint_gid) != self._owner_gid]
        self.intruders += [name for name in others if name not in self.intruders]
        if self._others and not others:
            self.pending = self.holdoff  # the intruder's messages may still be queued
        self._others = bool(others)

    @property
    def following(self) -> bool:
        """The owner's commands are followed (an owner, and no contest)."""
        return self._owner_gid is not None and not self.contested
