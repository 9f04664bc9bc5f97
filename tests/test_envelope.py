"""The envelope case library (etv_bringup.envelope): every strategy stays finite and
fault-free on every benchmark case; the T-S loop tracks a fast sine and small steps."""

from __future__ import annotations

import pytest

from etv_bringup import envelope
from etv_core.parameters import load_parameter_set
from etv_design.synthesis import loop_gains

CASES = envelope.cases()


@pytest.fixture(scope="module")
def gains():
    return loop_gains("dv-e5")


def test_library_covers_the_envelope():
    groups = {c.group for c in CASES}
    assert groups == {"step", "limp-home", "staircase", "sine", "ramp", "pedal", "knock", "pwm"}
    assert len({c.name for c in CASES}) == len(CASES)
    for c in CASES:
        assert 0.0 <= c.profile.angles.min() and c.profile.angles.max() <= 1.6
        assert c.duration == pytest.approx(c.profile.times[-1])


@pytest.mark.parametrize("controller", envelope.CONTROLLERS)
def test_no_strategy_emits_a_non_finite_value_or_faults_on_any_case(gains, controller):
    bad = []
    for case in CASES:
        r = envelope.run_case(case, controller, gains, floors=False)
        if not r["finite"] or r["fault_time"] is not None:
            bad.append((case.name, r["finite"], r["fault_time"]))
    assert not bad


def test_ts_loop_tracks_a_5_hz_sine_and_settles_small_steps(gains):
    by_name = {c.name: c for c in CASES}
    sine = envelope.run_case(by_name["sine 5 Hz"], "ts-pdc", gains, floors=False)
    assert sine["tracking_rms"] < 15e-3  # was 63 mrad without reference feed-forward
    step = envelope.run_case(by_name["step 0.01 mid"], "ts-pdc", gains)
    for e in step["edges"]:
        assert e["settling_time"] is not None and e["settling_time"] <= e["floor"] + 0.02


def test_a_case_through_etv_run_lockstep_equals_the_pure_cores(tmp_path):
    """The benchmark's pure-core figures are what `etv-run --mode lockstep --reference`
    records: one step case, its profile written as a CSV, bit for bit."""
    import dataclasses

    import numpy as np
    from conftest import next_domain_id

    from etv_bag.bag_reader import read_bag
    from etv_bringup.run import run
    from etv_bringup.simulate import simulate
    from etv_core import contract
    from etv_core.gains_format import load_gains

    case = next(c for c in CASES if c.name == "limp-home 0.1 -> 0.05")
    path = tmp_path / "profile.csv"
    path.write_text(
        "".join(
            f"{float(t)!r},{float(a)!r}\n" for t, a in zip(case.profile.times, case.profile.angles)
        )
    )
    scenario = envelope.scenario(case, "ts-pdc").with_reference_file(path)
    scenario = dataclasses.replace(scenario, duration=0.5)
    result = run(scenario, out=tmp_path / "bag", domain_id=next_domain_id(), progress=False)
    bag = read_bag(result.bag)
    cores = simulate(scenario, load_gains(result.bag / "gains.yaml"))
    for topic in (contract.VOLTAGE, contract.TRUTH_ANGLE, contract.REFERENCE):
        np.testing.assert_array_equal(bag.topics[topic].values, cores[topic])


@pytest.mark.parametrize("level", [0.3, 1.3])
def test_a_body_stronger_than_designed_does_not_hunt_around_a_hold(gains, level):
    """The strong motor in a light body (Kt = Kv +20 %, the rest -20 %: 1.9 x the torque
    per volt of the design) hunts +-3.5 mrad around a hold without the hunting guard
    (``hunt_cut: 1``); with it the cycle dies and the plate stays within the 1 mrad band."""
    import dataclasses

    import numpy as np

    from etv_core import contract
    from etv_core.parameters import load_parameter_set
    from etv_reference.profiles import Profile

    p = load_parameter_set("dv-e5")
    body = {n: getattr(p, n) * 1.2 for n in ("Kt", "Kv")}
    body |= {n: getattr(p, n) * 0.8 for n in ("J", "B", "R", "m1", "D", "Fs")}
    assert dataclasses.replace(p, **body)  # a valid body
    case = envelope.Case("hold", "step", Profile(np.array([0.0, 0.8]), np.array([level] * 2)), 0.8)
    late = {}
    for cut in (1.0, 0.7):
        sc = envelope.scenario(case, "ts-pdc", body, {"hunt_cut": cut})
        sig = envelope.simulate(sc, gains, profile=case.profile)
        err = np.abs(sig[contract.TRUTH_ANGLE] - sig[contract.REFERENCE])
        late[cut] = float(err[sig["t"] > 0.5].max())
    assert late[1.0] > 2e-3  # the limit cycle the guard exists for
    assert late[0.7] < 1e-3


def test_a_weak_motors_small_steps_settle_sooner_with_the_observer_near_the_set_point(gains):
    """``Kt = Kv`` -30 %, 0.795 <-> 0.805 rad (the law's first edges on this body: nothing
    estimated yet): each edge settles sooner with ``eso_near`` than without."""
    case = next(c for c in envelope.cases() if c.name == "step 0.01 mid")
    p = load_parameter_set("dv-e5")
    weak = {"Kt": 0.7 * p.Kt, "Kv": 0.7 * p.Kv}
    times = {}
    for near in (True, False):
        r = envelope.run_case(
            case, "ts-pdc", gains, changes=weak, floors=False, tuning={"eso_near": near}
        )
        times[near] = [e["settling_time"] for e in r["edges"]]
    assert None not in times[True]
    for on, off in zip(times[True], times[False]):
        assert off is None or on < off
