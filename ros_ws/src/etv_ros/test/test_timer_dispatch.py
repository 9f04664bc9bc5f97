"""etv_ros.timer_dispatch: members tick in the order they were built whatever the order
they start in, a period's DDS sends wait for its ticks, deferred work runs one job a
period after them (no ROS: a stand-in node and bus)."""

from __future__ import annotations

from types import SimpleNamespace

from etv_ros.local_bus import LocalBus
from etv_ros.timer_dispatch import TimerDispatch


class _Bus:
    def __init__(self, log):
        self.log = log

    def hold(self):
        self.log.append("hold")

    def release(self):
        self.log.append("release")


def _node(log):
    context = SimpleNamespace()
    context._etv_local_bus = _Bus(log)
    timers = []

    def create_timer(period, callback, clock=None):
        timers.append(callback)
        timer = SimpleNamespace(period=period, callback=callback, log=[])
        timer.cancel = lambda: timer.log.append("cancel")
        timer.reset = lambda: timer.log.append("reset")
        return timer

    return SimpleNamespace(context=context, create_timer=create_timer, timers=timers)


def test_members_tick_in_build_order_then_sends_then_one_deferred_job():
    log: list = []
    node = _node(log)
    assert LocalBus.of(node.context) is not None
    dispatch = TimerDispatch.of(node.context, 0.001)
    assert TimerDispatch.of(node.context, 0.001) is dispatch  # one per context and period
    assert TimerDispatch.running(node.context) is None  # no timer before a member starts
    slots = {name: dispatch.reserve() for name in ("plant", "observer", "controller")}
    for name in ("controller", "plant", "observer"):  # start order != build order
        timer = dispatch.join(node, slots[name], lambda name=name: log.append(name))
    assert len(node.timers) == 1 and timer.period == 0.001  # one timer for all
    assert TimerDispatch.running(node.context) is dispatch
    dispatch.defer(lambda: log.append("report 1"))
    dispatch.defer(lambda: log.append("report 2"))
    node.timers[0]()
    node.timers[0]()
    node.timers[0]()
    period = ["hold", "plant", "observer", "controller", "release"]
    assert log == period + ["report 1"] + period + ["report 2"] + period


def test_a_member_not_started_yet_is_skipped():
    log: list = []
    node = _node(log)
    dispatch = TimerDispatch.of(node.context, 0.002)
    first, second = dispatch.reserve(), dispatch.reserve()
    dispatch.join(node, second, lambda: log.append("second"))
    node.timers[0]()
    dispatch.join(node, first, lambda: log.append("first"))
    node.timers[0]()
    assert log == ["hold", "second", "release", "hold", "first", "second", "release"]


def test_a_held_timer_is_made_stopped_and_runs_from_start():
    log: list = []
    node = _node(log)
    dispatch = TimerDispatch.of(node.context, 0.001)
    dispatch.hold_start()  # before any member: the timer does not exist yet
    timer = dispatch.join(node, dispatch.reserve(), lambda: log.append("tick"))
    assert timer.log == ["cancel"]  # made, then stopped before any executor could fire it
    dispatch.start()
    assert timer.log == ["cancel", "reset"] and log == []  # first period ends a period on
