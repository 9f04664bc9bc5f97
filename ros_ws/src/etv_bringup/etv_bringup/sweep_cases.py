"""The reference cases a robustness campaign runs, and the targets each case is judged by.

:func:`case_scenario` is the one place a campaign turns a case name into a scenario:
a name of :data:`CASES` (short envelope-like cases built on the paper scenario, in the
spirit of issue 10's envelope benchmark), a shipped scenario name, or a scenario file.
When the envelope case library (``etv_bringup.envelope``) lands, this function is the
one to switch to it.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from etv_bringup.scenario import SCENARIO_DIR, Scenario, available_scenarios, load_scenario
from etv_core.errors import ParameterError

EDGE_TARGETS = {
    "ratio_large_max": 1.15,  # edges >= LARGE_EDGE: settling / bang-bang floor
    "small_excess_max": 0.020,  # [s] smaller edges: settling - floor
    "overshoot_pct_max": 2.0,  # [% of the step]
    "steady_state_error_max": 1e-3,  # [rad] max |y_d - theta| over the last 20 % of each hold
    "unsettled": 0,
}
"""Targets of the step cases (issue 10, dv-e5 nominal goals)."""
COMMON_TARGETS = {"stable": True, "sensor_fault": False, "fallbacks": 0}
"""Targets every case is judged by."""
LARGE_EDGE = 0.3
"""[rad] edges at least this large are judged by their ratio to the floor, smaller ones
by the time they take beyond it."""


def _pwm(low: float, high: float, frequency: float) -> dict:
    return {"kind": "pwm", "offset": low, "amplitude": high - low, "frequency": frequency}


# name -> (description, duration [s], reference section, plant overrides, targets)
CASES: dict[str, tuple] = {
    "large-steps": (
        "PWM 0 <-> pi/2 at 1 Hz (supply-limited moves)",
        2.0,
        _pwm(0.0, math.pi / 2, 1.0),
        {},
        EDGE_TARGETS,
    ),
    "mid-steps": (
        "PWM 0.3 <-> 0.6 rad at 1 Hz",
        2.0,
        _pwm(0.3, 0.6, 1.0),
        {},
        EDGE_TARGETS,
    ),
    "small-steps": (
        "PWM 0.50 <-> 0.52 rad at 2 Hz (pedal-sized moves)",
        1.5,
        _pwm(0.50, 0.52, 2.0),
        {},
        EDGE_TARGETS,
    ),
    "limp-home": (
        "PWM 0.05 <-> 0.15 rad at 1 Hz (across limp-home, where spring and preload flip)",
        2.0,
        _pwm(0.05, 0.15, 1.0),
        {},
        EDGE_TARGETS,
    ),
    "sine-1hz": (
        "sine 0.2 .. 0.8 rad at 1 Hz (tracking)",
        2.0,
        {"kind": "sine", "offset": 0.2, "amplitude": 0.6, "frequency": 1.0},
        {},
        {"tracking_rms": 5e-3},
    ),
    "knock": (
        "hold 0.8 rad, a -0.05 N m s knock (torque pulse) at 0.5 s (recovery into the 4 mrad band)",
        1.2,
        {"kind": "step", "offset": 0.8, "amplitude": 0.0},
        {
            "disturbance.step_time": 0.5,
            "disturbance.step_kind": "knock",
            "disturbance.step_amplitude": -0.05,
            "theta_init": 0.8,
        },
        {"recovery_time": 0.1},
    ),
}


def known_cases() -> list[str]:
    return list(CASES) + available_scenarios()


def case_scenario(name: str) -> tuple[Scenario, dict]:
    """``(scenario, targets)`` of a case name, a shipped scenario or a scenario file."""
    if name in CASES:
        description, duration, reference, plant, targets = CASES[name]
        base = load_scenario("paper")
        sections = dict(base.sections)
        plant_section = {
            k: v for k, v in base.sections["plant"].items() if not k.startswith("disturbance.step")
        }
        sections["plant"] = {**plant_section, **plant}
        sections["reference"] = dict(reference)
        scenario = dataclasses.replace(
            base, name=name, description=description, duration=duration, sections=sections
        )
        return scenario, {**COMMON_TARGETS, **targets}
    if Path(name).suffix or (SCENARIO_DIR / f"{name}.yaml").exists():
        scenario = load_scenario(name)
        plant = scenario.sections.get("plant", {})
        kind = scenario.sections.get("reference", {}).get("kind", "pwm")
        targets = dict(EDGE_TARGETS) if kind in ("pwm", "step") else {}
        if plant.get("disturbance.step_amplitude"):
            targets["recovery_time"] = 0.05  # the README's nominal goal
        return scenario, {**COMMON_TARGETS, **targets}
    raise ParameterError(f"unknown case {name!r}; known: {', '.join(known_cases())} or a file path")
