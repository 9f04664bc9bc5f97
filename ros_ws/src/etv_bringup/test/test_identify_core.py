"""The identification core: kernel filtering, accuracy on a simulated body, bad records."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from etv_bringup.identify import (
    IdentificationError,
    Kernel,
    Record,
    _current_held,
    _lag_held,
    identify,
)
from etv_bringup.identify_sim import excitation_run, record_of
from etv_core.parameters import PhysicalParams
from etv_design.synthesis import loop_gains


def test_kernel_derivatives_are_the_filtered_derivatives():
    dt = 1e-3
    k = Kernel(dt)
    t = np.arange(2000) * dt
    x = np.sin(7 * t) + 0.3 * np.cos(31 * t)
    dx = 7 * np.cos(7 * t) - 0.3 * 31 * np.sin(31 * t)
    ddx = -49 * np.sin(7 * t) - 0.3 * 31**2 * np.cos(31 * t)
    inside = slice(k.w + 1, -k.w - 1)  # equal up to the sums standing for the integrals
    np.testing.assert_allclose(
        k.apply(x, k.g1)[inside], k.apply(dx, k.g)[inside], atol=1e-3 * np.abs(dx).max()
    )
    np.testing.assert_allclose(
        k.apply(x, k.g2)[inside], k.apply(ddx, k.g)[inside], atol=1e-3 * np.abs(ddx).max()
    )


def test_held_lag_filter_is_the_integral_of_the_continuous_signal():
    """g * G[u] for a held u, against the same integral on a 100x finer grid."""
    dt, tau, fine = 1e-3, 1e-3, 100
    rng = np.random.default_rng(3)
    u = np.repeat(rng.uniform(-12, 12, 25), 8)  # steps every 8 ms
    k = Kernel(dt)
    got = k.held(*_lag_held(u, tau, dt))
    h = dt / fine
    v, ys = u[0], []
    e = math.exp(-h / tau)
    for value in np.repeat(u, fine):  # exact on the fine grid, midpoint samples
        ys.append(value + (v - value) * tau / h * (1 - e))
        v = value + (v - value) * e
    ys = np.array(ys)
    s_mid = (np.arange(ys.size) + 0.5) * h
    for n in range(k.w + 1, u.size - k.w - 1):
        s = n * dt - s_mid
        x = s / (k.w * dt)
        g = np.where(np.abs(x) < 1, (1 - x**2) ** 4, 0.0) * k.g[k.w] / dt
        ref = np.sum(g * ys) * h
        assert got[n] == pytest.approx(ref, abs=1e-3 * np.abs(u).max())


def test_current_filter_is_the_integral_of_a_lagging_current():
    """g * i for a current relaxing between its samples (held voltage, time constant tau),
    against the same integral on a 100x finer grid; the plain sum of samples is off."""
    dt, tau, fine = 1e-3, 0.6e-3, 100
    rng = np.random.default_rng(5)
    target = np.repeat(rng.uniform(-8, 8, 25), 8)  # u / R, changing every 8 ms
    e, h = math.exp(-dt / tau), dt / fine
    i = np.empty(target.size + 1)
    i[0] = 0.0
    for n, x in enumerate(target):
        i[n + 1] = x + (i[n] - x) * e
    k = Kernel(dt)
    got = k.held(*_current_held(i[:-1], tau, dt))
    plain = k.apply(i[:-1], k.g)
    worst_plain = 0.0
    for n in range(k.w + 1, target.size - k.w - 1):
        s = np.arange(fine) * h + h / 2
        ref = 0.0
        for m in range(n - k.w, n + k.w):
            x = (n * dt - (m * dt + s)) / (k.w * dt)
            g = np.where(np.abs(x) < 1, (1 - x**2) ** 4, 0.0) * k.g[k.w] / dt
            ref += np.sum(g * (target[m] + (i[m] - target[m]) * np.exp(-s / tau))) * h
        assert got[n] == pytest.approx(ref, abs=1e-3 * np.abs(target).max())
        worst_plain = max(worst_plain, abs(plain[n] - ref))
    assert worst_plain > 1e-2 * np.abs(target).max()  # what the exact form is for


@pytest.fixture(scope="module")
def dv_e5_run():
    return excitation_run(PhysicalParams(), loop_gains("dv-e5"))


def test_identifies_dv_e5_from_angle_and_voltage(dv_e5_run):
    p = PhysicalParams()
    result = identify(record_of(dv_e5_run))
    truth = {
        "b": p.Kt / (p.R * p.J),
        "a": (p.Kt * p.Kv / p.R + p.B) / p.J,
        "k": p.m1 / p.J,
        "lam": p.D / p.J,
        "mu": p.Fs / p.J,
        "theta0": p.theta0,
    }
    for name, value in truth.items():
        assert result.estimates[name].value == pytest.approx(value, rel=0.05), name
        assert result.estimates[name].std > 0.0
    assert result.fit_residual < 0.05
    assert result.validation_rms < result.nominal_validation_rms * 2 + 0.01
    assert any("convention" in n for n in result.notes)


def test_identifies_the_physical_parameters_with_the_current():
    body = dataclasses.replace(
        PhysicalParams(), J=0.0026, Kt=0.33, Kv=0.33, R=1.8, m1=0.11, D=0.33, Fs=0.31
    )
    result = identify(record_of(excitation_run(body, loop_gains("dv-e5"), seed=4)), True)
    assert result.mode == "current"
    for name in ("J", "B", "Kt", "R", "L", "m1", "D", "Fs", "theta0"):
        assert result.estimates[name].value == pytest.approx(getattr(body, name), rel=0.05), name
    assert result.params.Kv == result.params.Kt


def _record(n: int, u, y) -> Record:
    return Record(1e-3, np.broadcast_to(u, (n,)).astype(float), np.asarray(y, float))


@pytest.mark.parametrize(
    ("record", "message"),
    [
        (_record(500, 1.0, np.linspace(0.1, 0.5, 500)), "record too short"),
        (_record(5000, 0.0, np.full(5000, 0.1)), "no excitation"),
        (_record(5000, 12.0, np.linspace(0.1, 1.5, 5000)), "saturated"),
        (_record(5000, 0.0, np.linspace(0.1, 1.5, 5000)), "the voltage stayed within 0 V"),
        (
            _record(
                5000, np.arange(5000) % 2, np.r_[np.full(4990, 0.1), np.linspace(0.1, 0.2, 10)]
            ),
            "motion",
        ),
    ],
)
def test_bad_records_say_what_is_missing(record, message):
    with pytest.raises(IdentificationError, match=message):
        identify(record)


def test_current_mode_needs_a_current():
    with pytest.raises(IdentificationError, match="no current"):
        identify(_record(5000, 1.0, np.linspace(0.1, 1.0, 5000)), use_current=True)


def test_identify_scenario_is_short_and_keeps_off_the_stops(dv_e5_run):
    from pathlib import Path

    from etv_bringup.scenario import load_scenario
    from etv_core import contract

    scenario = load_scenario("identify")
    csv = Path(scenario.sections["reference"]["csv_path"])
    assert csv.is_absolute() and csv.is_file()  # resolved beside the scenario file
    assert scenario.duration < 10.0
    p = PhysicalParams()
    theta = dv_e5_run[contract.TRUTH_ANGLE]
    assert p.theta_min + 0.03 < theta.min() and theta.max() < p.theta_max - 0.2
