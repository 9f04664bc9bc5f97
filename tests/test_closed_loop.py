"""The closed loop reaches the issue's figures: on the cores (full paper scenario) and
through the four real nodes in one executor (a shorter scenario)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import next_domain_id

from etv_bag.bag_reader import read_bag
from etv_bringup.loop_figures import loop_figures
from etv_bringup.run import run
from etv_bringup.scenario import load_scenario
from etv_bringup.simulate import simulate
from etv_core import contract
from etv_core.gains_format import load_gains
from etv_design.synthesis import loop_gains

PAPER = load_scenario("paper")


@pytest.fixture(scope="module")
def gains():
    return loop_gains("dv-e5")


def _assert_goals(fig, recovery_ms=100.0):  # issue 10: knock recovery <= 100 ms
    assert fig["edges"] and fig["unsettled"] == 0
    assert fig["max_ratio"] <= 1.15, fig["edges"]
    assert fig["max_overshoot_pct"] <= 2.0
    assert fig["steady_state_error_max"] <= 1e-3
    assert -12.0 <= fig["voltage_min"] and fig["voltage_max"] <= 12.0
    assert fig["recovery"]["recovery_time"] is not None
    assert fig["recovery"]["recovery_time"] <= recovery_ms * 1e-3


def _perturbation(scenario):
    return scenario.perturbation_time


def test_paper_scenario_on_the_cores_meets_the_figures(gains):
    sig = simulate(PAPER, gains)
    fig = loop_figures(sig, PAPER.physical(), 1.0 / PAPER.rate_hz, _perturbation(PAPER))
    assert len(fig["edges"]) == 3  # 2.5 s, 5 s, 7.5 s (the 6 s knock is not an edge)
    _assert_goals(fig)
    assert fig["observer_angle_max"] < 2e-3


def test_papers_own_law_20_does_not_track(gains):
    sections = {**PAPER.sections, "controller": {"strategy": "paper"}}
    sig = simulate(dataclasses.replace(PAPER, sections=sections, duration=5.0), gains)
    err = np.abs(sig[contract.REFERENCE] - sig[contract.TRUTH_ANGLE])
    assert np.mean(err) > 0.3  # u = -(K x_hat + y_d) drives the plate away


def test_four_real_nodes_in_one_executor_follow_the_pwm(tmp_path):
    sections = {
        **PAPER.sections,
        "reference": {**PAPER.sections["reference"], "frequency": 0.5},
        "plant": {**PAPER.sections["plant"], "disturbance.step_time": 2.7},
    }
    scenario = dataclasses.replace(PAPER, sections=sections, duration=2.8)
    result = run(scenario, out=tmp_path / "bag", domain_id=next_domain_id(), progress=False)
    bag = read_bag(result.bag)
    sig = {t: bag.topics[t].values for t in contract.DATA_TOPICS}
    assert all(len(v) == 2800 for v in sig.values())
    fig = loop_figures(sig, scenario.physical(), 1.0 / scenario.rate_hz, _perturbation(scenario))
    assert [round(e["time"], 3) for e in fig["edges"]] == [1.0, 2.0]
    _assert_goals(fig)
    np.testing.assert_array_equal(
        sig[contract.VOLTAGE],
        simulate(scenario, load_gains(result.bag / "gains.yaml"))[contract.VOLTAGE],
    )


def test_plant_20_percent_off_design_stays_stable(gains):
    nominal = PAPER.physical()
    change = {
        n: getattr(nominal, n) * 1.2 for n in ("J", "B", "Kt", "Kv", "R", "L", "m1", "D", "Fs")
    }
    sections = {**PAPER.sections, "plant": {**PAPER.sections["plant"], **change}}
    sig = simulate(dataclasses.replace(PAPER, sections=sections), gains)
    fig = loop_figures(sig, dataclasses.replace(nominal, **change), 1e-3, _perturbation(PAPER))
    assert fig["unsettled"] == 0 and fig["steady_state_error_max"] < 5e-3
    assert np.all(np.isfinite(sig[contract.ESTIMATE_VELOCITY]))
