"""TickTiming against rcl's timer semantics: releases on a grid, late periods skipped."""

from __future__ import annotations

import pytest

from etv_ros.timing import TickTiming

P = 1_000_000  # 1 ms in ns


class FakeTimer:
    """rcl_timer_call: the next call moves one period on, or past ``now`` on the grid."""

    def __init__(self, first: int):
        self.next = first
        self.now = 0

    def call(self, now: int) -> None:
        self.now = now
        self.next += P
        if self.next < now:
            self.next += (1 + (now - self.next - 1) // P) * P


def run(callbacks):
    """``callbacks``: (start, duration) in ns; the executor calls the timer at ``start``."""
    timer = FakeTimer(first=9 * P)
    timing = TickTiming(P / 1e9, lambda: timer.next, clock=lambda: timer.now)
    for start, duration in [(9 * P + 400_000, 10_000)] + callbacks:  # late start-up: not counted
        timer.call(start)
        timing.start()
        timer.now = start + duration
        timing.end()
    return timing


def test_on_time_ticks():
    t = run([((10 + k) * P + 50_000, 100_000) for k in range(100)])
    s = t.summary()
    assert (s["ticks"], s["releases"], s["deadline_misses"]) == (101, 101, 0)
    assert s["jitter_p50_us"] == s["jitter_max_us"] == 50.0 and s["step_p99_us"] == 100.0


def test_lateness_is_unfolded_and_skipped_releases_are_misses():
    # release 11 is served 2.5 periods late; rcl skips releases 12 and 13
    t = run([(10 * P, 10_000), (13 * P + 500_000, 10_000), (14 * P, 10_000), (15 * P, 10_000)])
    assert t.jitter.max_us == pytest.approx(2500.0)  # not 500
    assert (t.skipped_releases, t.late_ticks, t.deadline_misses) == (2, 1, 3)
    assert (t.ticks, t.releases) == (5, 7)


def test_a_tick_that_overruns_its_period_is_a_miss():
    # tick 0 runs 1.2 ms: it finishes after release 11, whose callback then starts 0.2 ms late
    t = run([(10 * P, 1_200_000), (11 * P + 200_000, 10_000), (12 * P, 10_000)])
    assert (t.late_ticks, t.skipped_releases) == (1, 0)
    assert t.jitter.max_us == pytest.approx(200.0)


def test_a_tick_a_whole_period_late_is_a_miss_even_if_short():
    # release 11 served at 12P (exactly a period late); rcl then has release 12 due at
    # once, served 20 us late: nothing skipped, one late tick
    t = run([(10 * P, 10_000), (12 * P, 10_000), (12 * P + 20_000, 10_000), (13 * P, 10_000)])
    assert t.jitter.max_us == pytest.approx(1000.0)
    assert (t.late_ticks, t.skipped_releases, t.releases) == (1, 0, 5)
