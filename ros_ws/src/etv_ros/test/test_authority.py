"""CommandAuthority on a fake graph: the owner's run of sequence numbers is followed,
any other writer's messages are rejected, an indistinguishable one stops everything."""

from __future__ import annotations

from types import SimpleNamespace

from etv_ros.authority import SEQUENCE, CommandAuthority


class FakeGraph:
    """The two graph queries the gate uses, on a list of publishers (node name, gid)."""

    def __init__(self):
        self.publishers: list[tuple[str, int]] = []
        self.queries = 0

    def resolve_topic_name(self, name: str) -> str:
        return "/" + name

    def count_publishers(self, topic: str) -> int:
        self.queries += 1
        return len(self.publishers)

    def get_publishers_info_by_topic(self, topic: str):
        return [
            SimpleNamespace(node_name=n, node_namespace="/", endpoint_gid=[g] * 16)
            for n, g in self.publishers
        ]


def info(seq):
    return {SEQUENCE: seq}


def test_owner_followed_without_graph_queries_and_intruder_rejected():
    graph = FakeGraph()
    graph.publishers = [("controller", 1)]
    gate = CommandAuthority(graph, "etv/voltage", holdoff=5)
    assert all(gate.accept(info(s)) for s in range(1, 101))
    assert gate.owner.startswith("/controller (gid 01.01")
    assert graph.queries == 1  # the first message only
    graph.publishers.append(("intruder", 2))
    owner, intruder = iter(range(101, 1000)), iter(range(1, 1000))
    for _ in range(200):  # interleaved: the intruder's numbers are far below the owner's
        assert gate.accept(info(next(intruder))) is False
        assert gate.accept(info(next(owner))) is True
    assert gate.rejected == 200 and gate.following
    assert gate.intruders == ["/intruder (gid " + ".".join(["02"] * 16) + ")"]
    graph.publishers.pop()  # the intruder leaves; some of its messages are still queued
    assert gate.accept(info(next(intruder))) is False
    assert gate.accept(info(next(owner))) is True  # the owner's run goes on meanwhile
    assert [gate.accept(info(next(intruder))) for _ in range(4)] == [False] * 4  # holdoff
    assert gate.rejected == 205


def test_an_intruder_inside_the_owners_range_stops_everything_until_it_leaves():
    graph = FakeGraph()
    graph.publishers = [("controller", 1)]
    gate = CommandAuthority(graph, "etv/voltage", holdoff=3)
    assert all(gate.accept(info(s)) for s in range(1, 51))
    graph.publishers.append(("intruder", 2))
    assert gate.accept(info(51)) is True  # the intruder's 51st message: not yet distinguishable
    assert gate.accept(info(51)) is False  # the owner's 51st repeats it: contested
    assert not gate.following
    assert not any(gate.accept(info(s)) for s in (52, 52, 53, 53))  # neither is followed
    graph.publishers.pop()
    assert [gate.accept(info(s)) for s in (54, 55, 56, 57, 58)] == [False] * 3 + [True] * 2
    assert gate.following


def test_gap_resynchronises_while_alone_and_a_restarted_owner_takes_over():
    graph = FakeGraph()
    graph.publishers = [("controller", 1)]
    gate = CommandAuthority(graph, "etv/voltage")
    assert all(gate.accept(info(s)) for s in range(1, 11))
    assert gate.accept(info(500)) is True  # 489 messages dropped by the reader, owner alone
    assert gate.accept(info(501)) is True
    graph.publishers = [("controller", 1), ("controller", 3)]  # restarted, old lease alive
    assert gate.accept(info(1)) is False
    graph.publishers = [("controller", 3)]  # the old one's lease expired
    assert gate.accept(info(2)) is True and gate.owner.startswith("/controller (gid 03")


def test_named_source_and_no_sequence_numbers():
    graph = FakeGraph()
    graph.publishers = [("probe", 1)]
    gate = CommandAuthority(graph, "etv/voltage", source="/controller")
    assert gate.accept(info(1)) is False and gate.owner is None  # not the named node
    graph.publishers = [("controller", 2)]
    assert gate.accept(info(1)) is True
    blind = CommandAuthority(graph, "etv/voltage", holdoff=1)  # an RMW without numbers
    assert blind.accept(None) and blind.accept({SEQUENCE: None})
    graph.publishers.append(("intruder", 4))
    assert not blind.accept(None) and not blind.following
    graph.publishers.pop()
    assert [blind.accept(None) for _ in range(3)] == [False, True, True]


def test_a_skip_beyond_the_window_while_an_intruder_is_on_contests():
    """The reader dropped messages of both writers (a lagging, full queue): the intruder's
    count skipped into the owner's window, the owner's beyond it; the intruder must not
    take over (it did: the owner's numbers were rejected as not continuing, the
    intruder's accepted as continuing)."""
    graph = FakeGraph()
    graph.publishers = [("controller", 1)]
    gate = CommandAuthority(graph, "etv/voltage")
    assert all(gate.accept(info(s)) for s in range(1, 51))
    graph.publishers.append(("intruder", 2))
    for owner, intruder in zip(range(51, 61), range(1, 41, 4)):  # 4 x the owner's rate
        assert gate.accept(info(owner)) is True
        assert not any(gate.accept(info(s)) for s in range(intruder, intruder + 4))
    # 30 rounds dropped: the intruder's next numbers continue the owner's 60, the owner's skip
    assert gate.accept(info(61)) is True  # the one landing the design cannot tell apart
    assert gate.accept(info(91)) is False and not gate.following  # the owner's: contested
    assert not any(gate.accept(info(s)) for s in (62, 63, 92, 64))
