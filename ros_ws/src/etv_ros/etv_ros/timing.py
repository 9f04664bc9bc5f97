"""Lateness, deadline misses and step cost of a realtime loop's timer, in constant memory.

The loop's timer runs on the steady clock (rcl's steady time is CLOCK_MONOTONIC, the
clock of ``time.monotonic_ns``). rcl keeps the releases on the grid ``first + k *
period``; a callback that comes a period or more late is called once and the releases
that passed meanwhile are skipped, not queued. :class:`TickTiming` reads the timer's
next release (``next_release()``) at the start of every callback, so it knows which
release each callback serves: the one that was next when the previous callback
started (the first callback sets the schedule off). Per tick:

* lateness: start minus the release it serves, unfolded (a callback 2.5 periods late
  is 2.5 periods late, not half a period);
* a late tick (a missed deadline): it started a period or more late, or it finished
  after the next release;
* skipped releases: releases that got no callback at all (missed deadlines too);
* step cost: end minus start of the callback.

``deadline_misses = late_ticks + skipped_releases``, out of ``releases = ticks +
skipped_releases``. Lateness and cost go into histograms of :data:`BIN_US`
microsecond bins (the maximum is exact), so a node can run for days in the same memory.
"""

from __future__ import annotations

import time
from collections.abc import Callable

BIN_US = 10
BINS = 2000  # 0 .. 20 ms; later samples go into the last bin (max stays exact)


class Histogram:
    """Microsecond samples in :data:`BIN_US` bins (constant memory; the maximum is exact)."""

    def __init__(self):
        self.bins = [0] * (BINS + 1)
        self.count = 0
        self.max_us = 0.0

    def add(self, us: float) -> None:
        i = int(us) // BIN_US
        self.bins[i if i < BINS else BINS] += 1
        self.count += 1
        if us > self.max_us:
            self.max_us = us

    def percentile(self, q: float) -> float:
        """Upper edge of the bin holding the q-th percentile [us] (0 when empty)."""
        if not self.count:
            return 0.0
        target = q / 100.0 * self.count
        acc = 0
        for i, n in enumerate(self.bins):
            acc += n
            if acc >= target and n:
                return min(float((i + 1) * BIN_US), self.max_us)
        return self.max_us


def timer_next_release(timer, clock: Callable[[], int] = time.monotonic_ns) -> Callable[[], int]:
    """``next_release()`` of an rclpy timer on the steady clock [ns, ``clock``'s time]."""
    return lambda: clock() + timer.time_until_next_call()


class TickTiming:
    """Lateness, deadline misses and callback cost of a fixed-period timer."""

    def __init__(
        self,
        period: float,
        next_release: Callable[[], int],
        clock: Callable[[], int] = time.monotonic_ns,
    ):
        self.period_ns = int(round(period * 1e9))
        self._next_release = next_release
        self._clock = clock
        self.ticks = 0
        self.late_ticks = 0
        self.skipped_releases = 0
        self.jitter = Histogram()  # lateness [us]
        self.cost = Histogram()
        self._due: int | None = None  # the release the next callback serves
        self._start = 0
        self._release: int | None = None

    def start(self) -> None:
        now = self._clock()
        release, nxt = self._due, self._next_release()
        self._start, self._release, self._due = now, release, nxt
        self.ticks += 1
        if release is None:  # the first tick: the schedule starts here (start-up is not late)
            return
        skipped = (nxt - release) // self.period_ns - 1
        if skipped > 0:
            self.skipped_releases += skipped
        self.jitter.add(max(0, now - release) / 1000.0)

    def end(self) -> None:
        now = self._clock()
        self.cost.add((now - self._start) / 1000.0)
        p, release = self.period_ns, self._release
        if release is not None and (self._start - release >= p or now > release + p):
            self.late_ticks += 1

    @property
    def deadline_misses(self) -> int:
        return self.late_ticks + self.skipped_releases

    @property
    def releases(self) -> int:
        """Releases since the first tick (ticks + skipped releases)."""
        return self.ticks + self.skipped_releases

    def summary(self) -> dict[str, float]:
        """Figures for ``/diagnostics`` and the benchmarks (microseconds)."""
        return {
            "ticks": self.ticks,
            "releases": self.releases,
            "deadline_misses": self.deadline_misses,
            "late_ticks": self.late_ticks,
            "skipped_releases": self.skipped_releases,
            "jitter_p50_us": self.jitter.percentile(50),
            "jitter_p99_us": self.jitter.percentile(99),
            "jitter_max_us": round(self.jitter.max_us, 1),
            "step_p50_us": self.cost.percentile(50),
            "step_p99_us": self.cost.percentile(99),
            "step_max_us": round(self.cost.max_us, 1),
        }
