"""Campaign specs: validation with one-line errors, reproducible draws, targets and scores."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from etv_bringup import envelope
from etv_bringup.sweep import meets
from etv_bringup.sweep_report import score
from etv_bringup.sweep_spec import jobs, parse_spec
from etv_core.errors import ParameterError

BASE = {
    "cases": ["limp-home 0.1 -> 0.05", "knock at 0.8 rad"],
    "strategies": ["ts-pdc", "pid"],
    "samples": 4,
    "seeds": 2,
    "seed": 7,
    "vary": {
        "J": {"spread": 0.2},
        "Kv": {"same_as": "J"},
        "v_supply": {"uniform": [9.0, 16.0]},
        "R": {"normal": [1.0, 0.3], "relative": True, "clip": [0.7, 1.3]},
        "sensor.noise_std": {"list": [1e-4, 4e-4]},
        "theta0": {"grid": [0.09, 0.11]},
    },
}


@pytest.mark.parametrize(
    "change, words",
    [
        ({"cases": []}, "cases"),
        ({"cases": ["nope"]}, "unknown case 'nope'"),
        ({"cases": ["large-steps"]}, "an envelope case name, a group"),
        ({"strategies": ["lqr"]}, "unknown ['lqr']"),
        ({"samples": 0}, "samples"),
        ({"seeds": 1.5}, "seeds"),
        ({"colour": 1}, "unknown key(s) colour"),
        ({"vary": {"Q": {"uniform": [0, 1]}}}, "cannot vary 'Q'"),
        ({"vary": {"J": {"uniform": [2, 1]}}}, "vary.J.uniform: needs low < high"),
        ({"vary": {"J": {"uniform": [1, 2], "normal": [1, 2]}}}, "exactly one of"),
        ({"vary": {"J": {"normal": [1, 0]}}}, "std must be > 0"),
        ({"vary": {"J": {"spread": 1.5}}}, "fraction in (0, 1)"),
        ({"vary": {"J": {"list": []}}}, "non-empty list"),
        ({"vary": {"J": {"same_as": "R"}}}, "must name a drawn parameter"),
        ({"targets": {"speed": 1}}, "unknown figure 'speed'"),
        ({"duration": -1}, "duration"),
    ],
)
def test_bad_specs_raise_one_line_naming_the_key(change, words):
    with pytest.raises(ParameterError) as err:
        parse_spec({**BASE, **change}, "spec.yaml")
    assert words in str(err.value)
    assert "\n" not in str(err.value)


def test_jobs_cross_samples_grid_seeds_and_cases_and_draws_follow_the_spec():
    spec = parse_spec(BASE, "spec.yaml")
    all_jobs = list(jobs(spec))
    assert len(all_jobs) == spec.n_jobs == 4 * 2 * 2 * 2
    assert spec.n_cases == 2 * spec.n_jobs
    nominal = {"J": 0.0021, "Kv": 0.383, "R": 1.5}
    for job in all_jobs:
        v = job.values
        assert 0.8 * nominal["J"] <= v["J"] <= 1.2 * nominal["J"]
        assert v["Kv"] / nominal["Kv"] == pytest.approx(v["J"] / nominal["J"])  # same draw
        assert 9.0 <= v["v_supply"] <= 16.0
        assert 0.7 * nominal["R"] <= v["R"] <= 1.3 * nominal["R"]
        assert v["sensor.noise_std"] in (1e-4, 4e-4)
        assert v["theta0"] in (0.09, 0.11)
        assert job.scenario.sections["plant"]["J"] == v["J"]  # what the plant runs
    # one body per sample: the same draws on every grid point, noise seed and case
    by_sample = {}
    for job in all_jobs:
        drawn = {k: x for k, x in job.values.items() if k != "theta0"}
        assert by_sample.setdefault(job.sample, drawn) == drawn
    assert len({str(b) for b in by_sample.values()}) == 4
    # noise seeds differ between samples and noise realisations, not between cases
    seeds = {(j.sample, j.rep): j.scenario.seed for j in all_jobs}
    assert len(set(seeds.values())) == 8


def test_draws_depend_only_on_seed_sample_and_name():
    spec = parse_spec(BASE, "spec.yaml")
    more = list(jobs(dataclasses.replace(spec, samples=6)))
    assert [j.values for j in jobs(spec)] == [j.values for j in more[: spec.n_jobs]]
    # adding a parameter leaves the others' draws alone
    extra = parse_spec({**BASE, "vary": {**BASE["vary"], "B": {"spread": 0.1}}}, "spec.yaml")
    for a, b in zip(jobs(spec), jobs(extra)):
        assert {k: b.values[k] for k in a.values} == a.values
    other = list(jobs(dataclasses.replace(spec, seed=8)))
    assert [j.values for j in other] != [j.values for j in jobs(spec)]
    draws = np.array([j.values["v_supply"] for j in jobs(dataclasses.replace(spec, samples=200))])
    assert draws.min() < 9.5 and draws.max() > 15.5  # the whole range is sampled


def test_spec_targets_override_and_drop_the_cases_targets():
    spec = parse_spec(
        {**BASE, "targets": {"overshoot_band_max": 3.0, "recovery_time": None}}, "spec.yaml"
    )
    limp, knock = next(jobs(spec)), list(jobs(spec))[1]
    assert limp.case == "limp-home 0.1 -> 0.05" and limp.targets["overshoot_band_max"] == 3.0
    assert limp.targets["ratio_large_max"] == envelope.GOALS["ratio_large_max"]
    assert knock.case == "knock at 0.8 rad" and "recovery_time" not in knock.targets
    assert "ratio_large_max" not in knock.targets  # no edges: no edge goals


def test_cases_are_envelope_names_groups_or_all_each_once():
    names = [c.name for c in envelope.cases()]
    knocks = [c.name for c in envelope.cases() if c.group == "knock"]
    spec = parse_spec({**BASE, "cases": ["knock at 0.8 rad", "knock"]}, "spec.yaml")
    assert spec.cases == tuple(knocks) and knocks[0] == "knock at 0.8 rad"
    assert parse_spec({**BASE, "cases": "all"}, "spec.yaml").cases == tuple(names)
    sine = next(j for j in jobs(parse_spec({**BASE, "cases": ["sine 1 Hz"]}, "spec.yaml")))
    assert sine.targets == envelope.goals(
        next(c for c in envelope.cases() if c.name == "sine 1 Hz")
    )


def test_a_varied_supply_is_the_ecus_too():
    for job in jobs(parse_spec(BASE, "spec.yaml")):
        v = job.values["v_supply"]
        params = job.scenario.node_parameters()
        assert params["etv_plant"]["v_supply"] == v
        assert params["etv_controller"]["v_supply"] == v  # its saturation
        assert params["etv_observer"]["v_supply"] == v  # its command clamp
    fixed = parse_spec({**BASE, "vary": {"J": {"spread": 0.2}}}, "spec.yaml")
    assert "v_supply" not in next(jobs(fixed)).scenario.sections["controller"]


def test_meets_and_score_judge_every_target_and_skip_missing_figures():
    targets = {"overshoot_pct_max": 2.0, "stable": True, "unsettled": 0, "recovery_time": 0.1}
    good = {"overshoot_pct_max": 1.0, "stable": True, "unsettled": 0, "recovery_time": None}
    good["error"] = ""
    assert meets(good, targets) and score(good, targets) == 0.5
    assert not meets({**good, "overshoot_pct_max": 2.5}, targets)
    assert score({**good, "overshoot_pct_max": 3.0}, targets) == 1.5
    assert not meets({**good, "stable": False}, targets)
    assert score({**good, "unsettled": 1}, targets) == math.inf
    assert not meets({**good, "recovery_time": math.inf}, targets)
    assert score({**good, "error": "boom"}, targets) == math.inf


def test_the_documented_example_and_the_shipped_spec_are_valid():
    import textwrap

    import yaml

    from etv_bringup import sweep_spec
    from etv_bringup.sweep_spec import available_specs, load_spec

    example = sweep_spec.__doc__.split("A spec (YAML)::")[1].split("Every body")[0]
    assert parse_spec(yaml.safe_load(textwrap.dedent(example)), "doc").grid_points == 3
    assert "dv-e5-spread" in available_specs()
    spec = load_spec("dv-e5-spread")
    assert spec.samples == 200 and spec.strategies == ("ts-pdc", "switched-uio", "pid")
    spread = {v.name: v for v in spec.vary}
    assert all(spread[n].args == (0.8, 1.2) for n in ("J", "B", "Kt", "R", "L", "m1", "D", "Fs"))
    assert spread["v_supply"].args == (9.0, 16.0)
    with pytest.raises(ParameterError, match="unknown spec 'nope'"):
        load_spec("nope")
