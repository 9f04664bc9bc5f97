"""LocalBus.deliver: an unattached publisher's message to this process's subscribers."""

from __future__ import annotations

from etv_ros.local_bus import LocalBus


def test_deliver_reaches_every_subscriber_of_the_topic_only():
    bus = LocalBus()
    got: list = []
    bus.subscribe("/etv/start", lambda data, info: got.append(("a", data, info)))
    bus.subscribe("/etv/start", lambda data, info: got.append(("b", data, info)))
    bus.subscribe("/etv/other", lambda data, info: got.append(("other", data, info)))
    bus.deliver("/etv/start", b"t0")
    assert [(who, data) for who, data, _ in got] == [("a", b"t0"), ("b", b"t0")]
    assert got[0][2]["source_timestamp"] > 0
    bus.deliver("/etv/nobody", b"x")  # no subscriber: nothing, no error
    assert len(got) == 2


def test_deliver_inside_a_delivery_is_queued_not_nested():
    bus = LocalBus()
    order: list = []

    def first(data, _info):
        order.append(("first", data))
        if data == b"1":
            bus.deliver("/etv/start", b"2")  # runs after this delivery returns
            order.append(("first done", data))

    bus.subscribe("/etv/start", first)
    bus.deliver("/etv/start", b"1")
    assert order == [("first", b"1"), ("first done", b"1"), ("first", b"2")]
