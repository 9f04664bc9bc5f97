"""Command authority: follow a topic only while one known publisher is on it.

A message cannot be attributed to its writer here: rclpy 7.1.6 (the PyPI Jazzy
build) gives a subscription callback a message info without the publisher's gid
(its keys: ``source_timestamp``, ``received_timestamp``,
``publication_sequence_number``, ``reception_sequence_number``; the suite's
EventsExecutor passes it as one ``(msg, info)`` tuple, and a two-argument callback
fails there with ``SystemError: null argument to internal routine``). Sequence
numbers could tell two writers apart but not which is which, and a forged one
would pass. What is there is the graph: every publisher's node name and gid.
:class:`CommandAuthority` locks onto
one publisher, the only one on the topic when the first message arrives (and the
node named by ``source``, ``/namespace/name``, if given), and accepts messages only
while that owner is the topic's only publisher. An owner that has left the graph
is replaced by the next publisher alone on the topic (a restarted controller; a
process killed with SIGKILL leaves the graph only when its DDS lease expires, up
to 20 s with Fast DDS's defaults, and until then the two are a contest). While any
other publisher is on the topic
every message is rejected and counted (``rejected``) and the others are named
(``intruders``): the commands cannot be told apart, so none is followed and the
plant's watchdog opens the bridge, the safe state. Once the intruder has gone, the
owner's commands are followed again after ``holdoff`` more messages (default the
QoS depth, the most the reader can hold: so every message of the intruder still
queued is rejected too, at the price of up to a second of the owner's commands).
"""

from __future__ import annotations

from etv_core import contract


def publisher_name(info) -> str:
    """``/namespace/node (gid ..)`` of a graph endpoint (``a node not yet discovered``
    while its participant has not announced the node)."""
    gid = ".".join(f"{b:02x}" for b in info.endpoint_gid)
    if info.node_name.startswith("_NODE_NAME_UNKNOWN_"):
        return f"a node not yet discovered (gid {gid})"
    return f"{info.node_namespace.rstrip('/')}/{info.node_name} (gid {gid})"


class CommandAuthority:
    """Gate for one topic's messages: ``accept() -> bool``, called once per message."""

    def __init__(self, node, topic: str, source: str = "", holdoff: int = contract.QOS.depth):
        self._node, self.source = node, source
        self.topic = node.resolve_topic_name(contract.relative(topic))  # in the namespace
        self.owner: str | None = None  # the accepted publisher
        self._owner_gid: tuple | None = None
        self._count = -1  # publishers on the topic at the last look
        self._alone = False  # the owner is the only publisher
        self.holdoff = holdoff
        self.pending = 0  # messages still to reject after a contest
        self.intruders: list[str] = []  # every other publisher seen on the topic
        self.rejected = 0

    def _look(self) -> None:
        """Owner and intruders from the graph (again only when the count changed)."""
        n = self._node.count_publishers(self.topic)
        if n == self._count:
            return
        self._count = n
        infos = self._node.get_publishers_info_by_topic(self.topic)
        if self._owner_gid not in {tuple(i.endpoint_gid) for i in infos}:
            self._owner_gid = None  # gone (or none yet): a new sole publisher may take over
        if self._owner_gid is None:
            mine = [
                i
                for i in infos
                if not self.source or f"{i.node_namespace.rstrip('/')}/{i.node_name}" == self.source
            ]
            if len(infos) == 1 and len(mine) == 1:
                self._owner_gid, self.owner = tuple(mine[0].endpoint_gid), publisher_name(mine[0])
        others = [publisher_name(i) for i in infos if tuple(i.endpoint_gid) != self._owner_gid]
        self.intruders += [name for name in others if name not in self.intruders]
        alone = self._owner_gid is not None and not others and len(infos) == 1
        if alone and not self._alone and self.intruders:
            self.pending = self.holdoff
        self._alone = alone

    def accept(self) -> bool:
        self._look()
        ok = self._alone and self.pending == 0
        if not ok:
            self.rejected += 1
            self.pending = max(0, self.pending - 1) if self._alone else self.pending
        return ok

    @property
    def contested(self) -> bool:
        """Commands are not followed: no owner, or another publisher on the topic."""
        return not self._alone
