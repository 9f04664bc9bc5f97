"""``etv-report``: every strategy through the node suite (lockstep), bags, markdown, figures."""

from __future__ import annotations

import numpy as np
import pytest

from etv_bringup.report import generate, main
from etv_bringup.report_claims import NOT_REPRODUCED, NOT_TESTABLE, REPRODUCED, STRATEGIES
from etv_bringup.run import CONTROLLERS, build_parser, with_controller
from etv_bringup.scenario import load_scenario
from etv_core import contract

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from conftest import next_domain_id

    root = tmp_path_factory.mktemp("report")
    result = generate(
        "paper",
        duration=1.0,
        bags_dir=root / "bags",
        out=root / "docs" / "REPRODUCTION.md",
        domain_id=next_domain_id(),
        progress=False,
        command="etv-report --duration 1",
    )
    return root, result


def test_with_controller_sets_both_strategies():
    s = load_scenario("paper")
    assert CONTROLLERS == STRATEGIES
    expect = {
        "ts-pdc": ("tracking", "nuio"),
        "switched-uio": ("switched-uio", "switched-uio"),
        "pid": ("pid", "nuio"),
    }
    for name, (ctl, obs) in expect.items():
        params = with_controller(s, name).node_parameters()
        assert params["etv_controller"]["strategy"] == ctl
        assert params["etv_observer"]["strategy"] == obs
    assert "strategy" not in s.sections["controller"]  # the original is untouched
    with pytest.raises(ValueError, match="controller"):
        with_controller(s, "lqr")
    assert build_parser().parse_args(["--controller", "pid"]).controller == "pid"


def test_report_writes_markdown_figures_and_bags(report):
    root, result = report
    text = result.markdown.read_text()
    assert result.markdown == root / "docs" / "REPRODUCTION.md"
    for k in STRATEGIES:
        assert (root / "bags" / f"report-{k}" / "metadata.yaml").exists()
        assert f"`{k}`" in text
    assert "| claim | paper |" in text and "minimum-time floor" in text
    assert "## Where the proposed method beats the baselines" in text
    assert "The paper's gains on its own model" in text
    names = {p.name for p in result.figures}
    assert {
        "compare_angle.png",
        "compare_tracking_error.png",
        "compare_voltage.png",
        "compare_velocity.png",
        "compare_observer_error.png",
    } <= names
    for p in result.figures:
        assert p.read_bytes()[:8] == PNG
        assert f"](figures/{p.name})" in text  # linked relative to the md
    assert {c.verdict for c in result.claims} <= {REPRODUCED, NOT_REPRODUCED, NOT_TESTABLE}


def test_report_verdicts_on_a_short_run(report):
    _, result = report
    v = {c.what: c.verdict for c in result.claims}
    # 1 s holds the initial move to pi/2 only: settling is measurable, the knock is not
    assert v["Settling time, T-S fuzzy control (2 % band)"] == REPRODUCED
    assert (
        v["Step perturbation at t = 6 s (here a knock, a torque pulse): good tracking, small error"]
        == NOT_TESTABLE
    )
    assert v["Published K_TS,1..4 with X1 (35) satisfy Theorem 2 (24)-(25)"] == NOT_REPRODUCED
    assert v["ECU output voltage, T-S"] == NOT_REPRODUCED  # the supply saturates
    for _k, m in result.measured.items():
        assert m.perturbation is None
        assert [e["initial"] for e in m.edges] == [True]
        assert m.edges[0]["settling_time"] < 0.25
        assert m.voltage_max == pytest.approx(12.0)


def test_recorded_runs_match_the_cores_bit_for_bit(report):
    """Each strategy's node suite ran the same cores as the no-ROS closed loop."""
    from etv_bag.bag_reader import read_bag
    from etv_bringup.metrics import aligned_signals
    from etv_bringup.simulate import simulate
    from etv_core.gains_format import load_gains

    root, result = report
    gains = load_gains(result.bags["ts-pdc"] / "gains.yaml")
    base = load_scenario("paper").with_overrides(duration=1.0)
    volts = {}
    for k in STRATEGIES:
        _, sig = aligned_signals(read_bag(result.bags[k]))
        sim = simulate(with_controller(base, k), gains)
        for topic in (contract.VOLTAGE, contract.ESTIMATE_VELOCITY, contract.TRUTH_ANGLE):
            np.testing.assert_array_equal(sig[topic], sim[topic][: sig[topic].size])
        assert sig[contract.VOLTAGE].size == 1000
        volts[k] = sig[contract.VOLTAGE]
    # and the three strategies really are different laws
    assert not np.array_equal(volts["ts-pdc"], volts["switched-uio"])
    assert not np.array_equal(volts["ts-pdc"], volts["pid"])


def test_cli_refuses_a_bags_dir_that_is_not_ours(tmp_path, capsys):
    foreign = tmp_path / "bags" / "report-ts-pdc"
    foreign.mkdir(parents=True)
    (foreign / "notes.txt").write_text("keep me")
    rc = main(
        [
            "--duration",
            "0.1",
            "--bags-dir",
            str(tmp_path / "bags"),
            "--out",
            str(tmp_path / "R.md"),
            "--quiet",
        ]
    )
    assert rc == 2
    assert "is not a bag" in capsys.readouterr().err
    assert (foreign / "notes.txt").read_text() == "keep me"
    assert not (tmp_path / "R.md").exists()
