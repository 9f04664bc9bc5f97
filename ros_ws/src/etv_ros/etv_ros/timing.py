"""Timer jitter, deadline misses and step cost of a realtime loop, in constant memory.

:class:`TickTiming` is fed the wall-clock instant each timer callback starts and
ends. The release time of tick ``k`` is ``anchor + k * period``; the anchor is
the earliest ``start_k - k * period`` seen, so a late first callback does not
hide the lateness of the others. Per tick:

* jitter (lateness): ``start - release``, >= 0;
* deadline miss: a release that got no callback before the next release (the
  rcl timer then skips that period), so each skipped period counts once;
* step cost: ``end - start`` of the callback.

Lateness and cost go into histograms of :data:`BIN_US` microsecond bins (the
maximum is exact), so a node can run for days with the same memory.
The clock is ``time.time_ns`` (CLOCK_REALTIME), the clock rcl timers run on
when simulated time is off, so the schedule does not drift from the timer's.
"""

from __future__ import annotations

import time

BIN_US = 10
BINS = 2000  # 0 .. 20 ms; later samples go into the last bin (max stays exact)


class _Histogram:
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


class TickTiming:
    """Lateness, deadline misses and callback cost of a fixed-period loop."""

    def __init__(self, period: float, clock=time.time_ns):
        self.period_ns = int(round(period * 1e9))
        self._clock = clock
        self.ticks = 0
        self.deadline_misses = 0
        self.jitter = _Histogram()
        self.cost = _Histogram()
        self._anchor: int | None = None
        self._slot = 0  # release index of the next expected tick
        self._start = 0

    def start(self) -> None:
        now = self._clock()
        self._start = now
        p = self.period_ns
        if self._anchor is None:
            self._anchor = now
        late = now - (self._anchor + self._slot * p)
        if late < 0:  # earlier than any release so far: move the anchor
            self._anchor += late
            late = 0
        if late >= p:  # periods without a callback: missed deadlines
            missed = late // p
            self.deadline_misses += missed
            self._slot += missed
            late -= missed * p
        self._slot += 1
        self.ticks += 1
        self.jitter.add(late / 1000.0)

    def end(self) -> None:
        self.cost.add((self._clock() - self._start) / 1000.0)

    @property
    def releases(self) -> int:
        """Periods elapsed since the first tick (ticks + misses)."""
        return self._slot

    def summary(self) -> dict[str, float]:
        """Figures for ``/diagnostics`` and the benchmarks (microseconds)."""
        return {
            "ticks": self.ticks,
            "deadline_misses": self.deadline_misses,
            "jitter_p50_us": self.jitter.percentile(50),
            "jitter_p99_us": self.jitter.percentile(99),
            "jitter_max_us": round(self.jitter.max_us, 1),
            "step_p50_us": self.cost.percentile(50),
            "step_p99_us": self.cost.percentile(99),
            "step_max_us": round(self.cost.max_us, 1),
        }
