"""Whether a recorded run ended healthy, and the exit status that says so.

The verdict is read from the bag alone (every layout records the same): the last
``/diagnostics`` status of each node and the recorder's lost-message count. Each
finding sets one bit of the exit status, so a run with a sensor fault and the
controller's fallback exits 4 + 8 = 12:

====  ======================================================================
code  meaning
====  ======================================================================
0     healthy: no fault, no fallback, no watchdog, no lost samples
1     no metrics for the bag (``etv-run`` could not read what it recorded)
2     the run could not be done (bad input, a node died, discovery timed out)
4     a fault is confirmed at the end (the observer's sensor fault, a level-2 monitor fault)
8     the controller fell back (power stage off, limp-home) at least once
16    the plant's watchdog opened the bridge (the command stopped after it had begun)
32    samples lost: the recorder saw gaps in a topic, or a topic has fewer
      messages than the run had ticks (lockstep)
64    the plant rejected commands from a publisher other than the controller, or a
      topic has more messages than the run had ticks (another run's, lockstep)
130   interrupted (Ctrl-C, SIGTERM)
====  ======================================================================
"""

from __future__ import annotations

FAULT, FALLBACK, WATCHDOG, LOST, INTRUDER = 4, 8, 16, 32, 64
CODES = {
    FAULT: "fault",
    FALLBACK: "fallback",
    WATCHDOG: "watchdog",
    LOST: "lost samples",
    INTRUDER: "foreign commands",
}


def _count(values: dict, key: str) -> int:
    try:
        return int(float(values.get(key, 0)))
    except (TypeError, ValueError):
        return 0


def verdict(metrics: dict, expected: dict[str, int] | None = None) -> tuple[int, list[str]]:
    """(exit status, one reason per finding) from :func:`etv_bringup.metrics.bag_metrics`;
    ``expected``: messages each topic must have (lockstep: one per tick)."""
    code, reasons = 0, []
    for name, status in sorted(metrics.get("diagnostics", {}).items()):
        v, node = status["values"], name.rsplit("/", 1)[-1]
        if _count(v, "sensor_fault") or _count(v, "monitor.fault"):
            code |= FAULT
            reasons.append(f"fault: {node}: {status['message']}")
        if _count(v, "fallbacks"):
            code |= FALLBACK
            reasons.append(
                f"fallback: {node}: {_count(v, 'fallbacks')} time(s), "
                f"{_count(v, 'fallback_ticks')} ticks, {_count(v, 'recoveries')} recovered"
            )
        if _count(v, "watchdog_trips"):
            code |= WATCHDOG
            reasons.append(
                f"watchdog: {node}: tripped {_count(v, 'watchdog_trips')} time(s), "
                f"{_count(v, 'watchdog_ticks')} ticks with the bridge off"
            )
        if _count(v, "rejected_foreign_commands"):
            code |= INTRUDER
            reasons.append(f"foreign commands: {node}: {status['message']}")
    lost = {t: n for t, n in (metrics.get("lost_reported_by_recorder") or {}).items() if n}
    short = {
        t: (metrics["messages"].get(t, {}).get("count", 0), n)
        for t, n in (expected or {}).items()
        if metrics["messages"].get(t, {}).get("count", 0) < n
    }
    extra = {
        t: (metrics["messages"].get(t, {}).get("count", 0), n)
        for t, n in (expected or {}).items()
        if metrics["messages"].get(t, {}).get("count", 0) > n
    }
    if extra:
        code |= INTRUDER
        reasons.append(
            "foreign messages recorded: "
            + ", ".join(f"{t}: {got} for {n} ticks" for t, (got, n) in sorted(extra.items()))
        )
    if lost or short:
        code |= LOST
        parts = [f"{t}: {n} lost" for t, n in sorted(lost.items())]
        parts += [f"{t}: {got} of {n}" for t, (got, n) in sorted(short.items())]
        reasons.append("lost samples: " + ", ".join(parts))
    return code, reasons


def describe(code: int, reasons: list[str]) -> str:
    """The summary's health lines."""
    if code == 0:
        return "health: ok (exit 0)"
    names = " + ".join(CODES[b] for b in CODES if code & b)
    return "\n".join([f"health: {names} (exit {code})"] + [f"  {r}" for r in reasons])
