"""The ``identify`` scenario on the pure cores with any body as the plant (benchmarks, tests)."""

from __future__ import annotations

import dataclasses

from etv_bringup.identify import Record
from etv_bringup.scenario import load_scenario
from etv_bringup.simulate import simulate
from etv_core import contract
from etv_core.parameters import PhysicalParams, as_dict


def excitation_run(body: PhysicalParams, gains, seed: int = 1, **plant) -> dict:
    """Every topic of ``etv-run --scenario identify`` with ``body`` as the plant, at rest at
    its limp-home angle at t = 0; controller and observer keep the scenario's nominal
    design, as on a rig. ``plant`` overrides plant parameters (e.g. sensor noise)."""
    base = load_scenario("identify")
    section = {**base.sections["plant"], **as_dict(body), "theta_init": body.theta0, **plant}
    scenario = dataclasses.replace(base, sections={**base.sections, "plant": section}, seed=seed)
    out = simulate(scenario, gains)
    out["rate_hz"] = scenario.rate_hz
    return out


def record_of(out: dict) -> Record:
    """What identification sees of a run: voltage, measured angle, the current."""
    return Record(
        1.0 / out["rate_hz"],
        out[contract.VOLTAGE],
        out[contract.ANGLE],
        out[contract.TRUTH_CURRENT],
    )
