"""Metrics against signals with known answers."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from etv_bringup.metrics import (
    MetricsError,
    detect_step,
    edge_responses,
    error_stats,
    find_edges,
    find_perturbation,
    hold,
    integral_errors,
    period_stats,
    recovery,
    step_response,
)
from etv_core import contract

DT = 1e-3


def _first_order(t, t_edge, before, after, tau):
    """Response of 1/(tau s + 1) to a step from ``before`` to ``after`` at ``t_edge``."""
    y = np.full_like(t, before)
    on = t >= t_edge
    y[on] = after + (before - after) * np.exp(-(t[on] - t_edge) / tau)
    return y


def test_first_order_settling_time_is_tau_ln50():
    tau = 0.05
    t = np.arange(0.0, 1.0, DT)
    y = _first_order(t, 0.0, 0.0, 1.0, tau)
    r = step_response(t, y, 0.0, 0.0, 1.0, band=0.02)
    assert r.settling_time == pytest.approx(tau * math.log(50.0), abs=DT)
    assert r.overshoot_pct == 0.0
    tail = t[-round(t.size / 3) :]  # the steady-state window: the segment's last third
    assert r.steady_state_error == pytest.approx(np.mean(np.exp(-tail / tau)), rel=1e-9)
    r5 = step_response(t, y, 0.0, 0.0, 1.0, band=0.05)
    assert r5.settling_time == pytest.approx(tau * math.log(20.0), abs=DT)


def test_absolute_band_floor_applies_to_small_steps_only():
    tau, t = 0.05, np.arange(0.0, 1.0, DT)
    small = _first_order(t, 0.0, 0.5, 0.52, tau)  # 2 % of 0.02 rad is 0.4 mrad < 1 mrad
    r = step_response(t, small, 0.0, 0.5, 0.52, band=0.02)
    assert r.settling_time == pytest.approx(tau * math.log(20.0), abs=DT)  # 1 mrad = 5 %
    large = _first_order(t, 0.0, 0.0, 1.0, tau)
    r = step_response(t, large, 0.0, 0.0, 1.0, band=0.02)
    assert r.settling_time == pytest.approx(tau * math.log(50.0), abs=DT)


def test_underdamped_overshoot_and_settling():
    zeta, wn = 0.5, 20.0
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.arange(0.0, 3.0, DT)
    y = 1 - np.exp(-zeta * wn * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )
    r = step_response(t, y, 0.0, 0.0, 1.0)
    expected_os = 100.0 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert r.overshoot_pct == pytest.approx(expected_os, rel=1e-3)
    fine = np.arange(0.0, 3.0, 1e-6)  # brute-force definition on a fine grid
    yf = 1 - np.exp(-zeta * wn * fine) * (
        np.cos(wd * fine) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * fine)
    )
    ts = fine[np.flatnonzero(np.abs(yf - 1) > 0.02)[-1]]
    assert r.settling_time == pytest.approx(ts, abs=DT)


def test_square_wave_edges_both_directions():
    tau, period = 0.04, 5.0  # the paper's 0.2 Hz PWM between 0 and pi/2
    t = np.arange(0.0, 10.0, DT)
    ref = np.where((t % period) < period / 2, math.pi / 2, 0.0)
    ref[t < 0.5] = 0.0
    edges = find_edges(ref)
    assert t[edges].tolist() == pytest.approx([0.5, 2.5, 5.0, 7.5])
    y = np.zeros_like(t)
    for i, j in zip(edges, list(edges[1:]) + [t.size]):
        y[i:j] = _first_order(t[i:j], t[i], ref[i - 1], ref[i], tau)
    responses = edge_responses(t, y, ref)
    assert [r.step for r in responses] == pytest.approx([math.pi / 2, -math.pi / 2] * 2)
    for r in responses:
        assert r.settling_time == pytest.approx(tau * math.log(50.0), abs=DT)
        assert r.overshoot_pct == 0.0
        assert abs(r.steady_state_error) < 1e-12


def test_steady_state_error_and_unsettled_edge():
    t = np.arange(0.0, 2.0, DT)
    y = _first_order(t, 0.0, 0.0, 0.9, 0.05)  # converges 10 % short of the target
    r = step_response(t, y, 0.0, 0.0, 1.0)
    assert r.settling_time is None
    assert r.steady_state_error == pytest.approx(0.1, abs=1e-9)
    wobble = 1.0 + 0.1 * np.cos(2 * math.pi * 3 * t)  # still 10 % off at the end
    assert step_response(t, wobble, 0.0, 0.0, 1.0).settling_time is None


def test_an_edge_segment_ends_where_a_ramp_begins():
    t = np.arange(0.0, 2.0, DT)
    ref = np.where(t < 0.5, 0.9, 0.05)  # a step down at 0.5 s, then a ramp up from 1.2 s
    ref = np.where(t >= 1.2, 0.05 + 2.0 * (t - 1.2), ref)
    ramp = (t > 1.2) & (ref > 0.05)
    y = np.where(ramp, ref - 0.02, _first_order(t, 0.5, 0.9, 0.05, 0.01))  # lags the ramp
    [r] = edge_responses(t, y, ref)
    assert r.settling_time == pytest.approx(0.01 * math.log(0.85 / 0.017), abs=DT)
    assert abs(r.steady_state_error) < 1e-9  # over the hold, not the ramp's 20 mrad lag


def test_no_edges_in_ramps_sines_and_constants():
    t = np.arange(0.0, 5.0, DT)
    assert find_edges(0.3 * t).size == 0
    assert find_edges(0.5 * np.sin(2 * math.pi * 0.2 * t)).size == 0
    assert find_edges(np.ones_like(t)).size == 0


def test_integral_errors():
    t = np.arange(0.0, 2.0 + DT / 2, DT)
    iae, ise = integral_errors(t, np.full_like(t, -0.3))
    assert iae == pytest.approx(0.6) and ise == pytest.approx(0.18)
    tau = 0.1
    iae, ise = integral_errors(t, np.exp(-t / tau))
    assert iae == pytest.approx(tau * (1 - math.exp(-2 / tau)), rel=1e-4)
    assert ise == pytest.approx(tau / 2 * (1 - math.exp(-4 / tau)), rel=1e-4)


def test_error_stats_and_hold():
    t = np.arange(0.0, 1.0, DT)
    stats = error_stats(np.zeros_like(t), 0.2 * np.sin(2 * math.pi * 5 * t))
    assert stats["rms"] == pytest.approx(0.2 / math.sqrt(2), rel=1e-6)
    assert stats["max_abs"] == pytest.approx(0.2, rel=1e-6)
    assert stats["without_estimate"] == 0
    # NaN estimates (the observer before its first measurement) are no estimate, not an error
    x_hat = np.array([np.nan, np.nan, 0.1, -0.3])
    stats = error_stats(np.zeros(4), x_hat)
    assert stats["rms"] == pytest.approx(math.sqrt((0.01 + 0.09) / 2))
    assert stats["max_abs"] == pytest.approx(0.3)
    assert stats["without_estimate"] == 2
    assert error_stats(np.zeros(2), [np.nan, np.nan]) == {
        "rms": None,
        "max_abs": None,
        "without_estimate": 2,
    }
    assert hold([0.0, 1.0, 2.0], [10, 11, 12], [-1.0, 0.0, 0.5, 1.0, 5.0]).tolist() == [
        10,
        10,
        10,
        11,
        12,
    ]


def test_detect_step_in_noise():
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 10.0, DT)
    noise = rng.normal(0.0, 1.0, t.size)
    assert detect_step(t, noise) is None
    stepped = noise + np.where(t >= 6.0, 5.0, 0.0)
    assert 6.0 <= detect_step(t, stepped) <= 6.02
    assert detect_step(t, np.where(t >= 6.0, 0.2, 0.0)) == pytest.approx(6.0, abs=DT / 2)


def test_recovery_after_perturbation():
    tau, tp, band = 0.1, 6.0, 0.01
    t = np.arange(0.0, 8.0, DT)
    e = np.where(t >= tp, 0.2 * np.exp(-(t - tp) / tau), 0.0)
    rec = recovery(t, e, tp, band)
    assert rec["peak_abs_error"] == pytest.approx(0.2)
    assert rec["recovery_time"] == pytest.approx(tau * math.log(0.2 / band), abs=DT)
    assert recovery(t, 0.1 + 0 * t, tp, band)["recovery_time"] is None


def test_period_stats():
    stats = period_stats(np.array([0, 1_000_000, 2_000_000, 4_000_000]))
    assert stats["mean"] == pytest.approx(4e-3 / 3) and stats["max"] == pytest.approx(2e-3)
    assert period_stats(np.array([5])) is None


def test_bad_input_is_a_value_error():
    t = np.arange(0.0, 1.0, DT)
    with pytest.raises(MetricsError):
        step_response(t, t, 0.0, 0.0, 1.0, band=0.0)
    with pytest.raises(MetricsError):
        step_response(t, t, 0.0, 1.0, 1.0)
    with pytest.raises(MetricsError):
        integral_errors(t, t[:-1])
    with pytest.raises(MetricsError):
        integral_errors(np.empty(0), np.empty(0))
    with pytest.raises(MetricsError):
        recovery(t, t, 5.0, 0.1)
    assert issubclass(MetricsError, ValueError)


def test_segment_stops_at_a_perturbation():
    tau = 0.05
    t = np.arange(0.0, 3.0, DT)
    ref = np.where(t >= 0.5, 1.0, 0.0)
    y = _first_order(t, 0.5, 0.0, 1.0, tau) + np.where(t >= 2.0, 0.3, 0.0)
    [whole] = edge_responses(t, y, ref)
    assert whole.settling_time is None  # the offset after 2 s never goes away
    [cut] = edge_responses(t, y, ref, stops=(2.0,))
    assert cut.settling_time == pytest.approx(tau * math.log(50.0), abs=DT)


def test_bands_are_two_percent_or_one_mrad_and_recovery_is_absolute():
    from etv_bringup.metrics import RECOVERY_BAND, settling_band, steady_window

    assert settling_band(0.6) == pytest.approx(0.012)
    assert settling_band(-0.02) == 1e-3  # 2 % would be 0.4 mrad, the sensor's resolution
    assert RECOVERY_BAND == 4e-3
    t = np.arange(0.0, 1.0, DT)
    y = _first_order(t, 0.0, 0.0, 0.02, 0.01)  # a 20 mrad step: 1 mrad band, not 0.4
    r = step_response(t, y, 0.0, 0.0, 0.02)
    assert r.band == 1e-3
    assert r.settling_time == pytest.approx(0.01 * math.log(20.0), abs=DT)
    assert steady_window(0, 299, DT) is None  # a hold under 0.3 s has no steady state
    assert steady_window(0, 300, DT) == slice(200, 300)


def test_recorded_perturbation_is_the_plant_tick_on_the_log_base():
    """A starved realtime plant publishes every 2 ms: its tick 500 (t = 0.5 s of plant
    time) is at 1.0 s of log time; on the index base it stays 0.5 s."""
    bag = SimpleNamespace(custom_data={"perturbation_time": "0.5", "loop_rate_hz": "1000"})
    t_log = np.arange(800) * 2e-3
    assert find_perturbation(bag, t_log, {}, base="log") == (1.0, "recorded")
    assert find_perturbation(bag, np.arange(800) * 1e-3, {}, base="index") == (0.5, "recorded")
    assert find_perturbation(bag, t_log[:400], {}, base="log") == (None, "after the run")


def test_realtime_signals_align_on_publish_time_not_on_a_bursty_recorder():
    """The recorder got the estimate in 100 ms bursts; the estimate was sent every tick
    and equals the angle: on publish_time (auto) the error is 0, on log_time it is not."""
    from etv_bringup.metrics import aligned_signals, time_base

    n = 1000
    pub = 10**9 + np.arange(n, dtype=np.int64) * 1_000_000
    burst = pub - pub % 100_000_000 + 100_000_000  # received at the end of each 100 ms
    angle = np.sin(np.arange(n) * 0.01)

    def topic(log):
        return SimpleNamespace(values=angle, count=n, log_time=log, publish_time=pub)

    bag = SimpleNamespace(
        custom_data={"log_time_clock": "system"},
        topics={contract.ANGLE: topic(pub), contract.ESTIMATE_ANGLE: topic(burst)},
    )
    assert time_base(bag) == "publish"
    t, sig = aligned_signals(bag)
    assert t[0] == 0.0 and np.array_equal(sig[contract.ESTIMATE_ANGLE], angle)
    _, late = aligned_signals(bag, "log")
    assert np.max(np.abs(late[contract.ESTIMATE_ANGLE] - angle)) > 0.5
