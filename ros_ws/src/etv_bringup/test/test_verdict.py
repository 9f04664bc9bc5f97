"""The exit status of a run from its metrics: each finding one bit."""

from __future__ import annotations

from etv_bringup.verdict import FALLBACK, FAULT, LOST, WATCHDOG, describe, verdict


def _metrics(diag=None, lost=None, counts=None):
    return {
        "diagnostics": {
            name: {"level": 0, "message": msg, "values": values}
            for name, (msg, values) in (diag or {}).items()
        },
        "lost_reported_by_recorder": lost,
        "messages": {t: {"count": n} for t, n in (counts or {}).items()},
    }


def test_healthy_run_is_zero():
    m = _metrics(
        {"/etv_observer": ("ok", {"sensor_fault": "0"}), "/etv_controller": ("ok", {})},
        {"/etv/angle": 0},
        {"/etv/angle": 1000},
    )
    assert verdict(m, {"/etv/angle": 1000}) == (0, [])
    assert describe(0, []) == "health: ok (exit 0)"


def test_every_finding_sets_its_bit_and_is_named():
    m = _metrics(
        {
            "/etv_observer": ("sensor fault confirmed at tick 1050", {"sensor_fault": "1"}),
            "/etv_controller": ("fallback", {"fallbacks": "2", "fallback_ticks": "300"}),
            "/etv_plant": ("watchdog", {"watchdog_trips": "1", "watchdog_ticks": "80"}),
        },
        {"/etv/angle": 3},
        {"/etv/voltage": 990},
    )
    code, reasons = verdict(m, {"/etv/voltage": 1000})
    assert code == FAULT + FALLBACK + WATCHDOG + LOST == 60
    text = describe(code, reasons)
    assert text.splitlines()[0] == "health: fault + fallback + watchdog + lost samples (exit 60)"
    assert "sensor fault confirmed at tick 1050" in text and "2 time(s), 300 ticks" in text
    assert "/etv/angle: 3 lost" in text and "/etv/voltage: 990 of 1000" in text


def test_foreign_commands_are_named():
    msg = "command authority: 5 commands from other publishers rejected (intruders: /x (gid 01))"
    m = _metrics({"/etv_plant": (msg, {"rejected_foreign_commands": "5"})})
    code, reasons = verdict(m)
    assert code == 64 and "/x (gid 01)" in reasons[0]


def test_watchdog_ticks_before_the_first_command_are_not_a_trip():
    m = _metrics({"/etv_plant": ("ok", {"watchdog_ticks": "40"})})
    assert verdict(m) == (0, [])


def test_more_messages_than_ticks_are_foreign():
    m = _metrics(counts={"/etv/angle": 1013})
    code, reasons = verdict(m, {"/etv/angle": 1000})
    assert code == 64 and reasons == ["foreign messages recorded: /etv/angle: 1013 for 1000 ticks"]
