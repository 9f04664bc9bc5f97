"""Unit tests of the reference core (etv_reference.profiles) against analytic values."""

from __future__ import annotations

import math

import pytest

from etv_core.errors import ParameterError
from etv_reference.profiles import Reference, ReferenceConfig, check_profile, load_profile

HALF_PI = math.pi / 2


def values(ref: Reference, times):
    return [ref.value(t)[0] for t in times]


def test_default_is_the_papers_pwm():
    ref = Reference(ReferenceConfig())
    # 0.2 Hz, duty 0.5: high on [0, 2.5), low on [2.5, 5), high again at 5 s.
    assert values(ref, [0.0, 1.0, 2.499, 2.5, 4.0, 4.999, 5.0, 7.5, 10.0]) == [
        HALF_PI,
        HALF_PI,
        HALF_PI,
        0.0,
        0.0,
        0.0,
        HALF_PI,
        0.0,
        HALF_PI,
    ]
    assert not any(ref.value(t)[1] for t in (0.0, 2.5, 5.0))


def test_pwm_edges_on_a_tick_grid_fall_exactly():
    ref = Reference(ReferenceConfig())
    period = 1.0 / 1000.0
    highs = [ref.value(k * period)[0] == HALF_PI for k in range(10001)]
    edges = [k for k in range(1, 10001) if highs[k] != highs[k - 1]]
    assert edges == [2500, 5000, 7500, 10000]


@pytest.mark.parametrize(
    "duty, expected",
    [(0.25, [1, 0, 0, 0]), (0.75, [1, 1, 1, 0]), (0.0, [0, 0, 0, 0]), (1.0, [1, 1, 1, 1])],
)
def test_pwm_duty(duty, expected):
    ref = Reference(ReferenceConfig(frequency=1.0, duty=duty, offset=0.2, amplitude=1.0))
    levels = values(ref, [0.1, 0.35, 0.6, 0.85])
    assert levels == [0.2 + 1.0 * e for e in expected]


def test_pwm_phase_shifts_the_edges():
    # A quarter period of phase advance: the first falling edge at 1.25 s instead of 2.5 s.
    ref = Reference(ReferenceConfig(phase=math.pi / 2))
    assert values(ref, [0.0, 1.2, 1.3, 3.7, 3.8]) == [HALF_PI, HALF_PI, 0.0, 0.0, HALF_PI]


def test_sine_values():
    cfg = ReferenceConfig(kind="sine", offset=0.2, amplitude=1.0, frequency=0.5)
    ref = Reference(cfg)
    for t in (0.0, 0.3, 0.5, 1.0, 1.7, 2.0, 3.25):
        expected = 0.2 + 1.0 * (1.0 - math.cos(2.0 * math.pi * 0.5 * t)) / 2.0
        assert ref.value(t) == (pytest.approx(expected, abs=1e-12), False)
    assert ref.value(0.0)[0] == pytest.approx(0.2)  # starts at the low level
    assert ref.value(1.0)[0] == pytest.approx(1.2)  # high level at half a period


def test_sine_phase():
    ref = Reference(ReferenceConfig(kind="sine", amplitude=1.0, phase=math.pi))
    assert ref.value(0.0)[0] == pytest.approx(1.0)


def test_step():
    ref = Reference(ReferenceConfig(kind="step", offset=0.1, amplitude=0.9, start_time=2.0))
    assert values(ref, [0.0, 1.999, 2.0, 100.0]) == [
        0.1,
        0.1,
        pytest.approx(1.0),
        pytest.approx(1.0),
    ]


def test_ramp_rises_at_rate_then_holds():
    ref = Reference(
        ReferenceConfig(kind="ramp", offset=0.1, amplitude=1.0, rate=0.5, start_time=1.0)
    )
    assert values(ref, [0.0, 1.0, 1.5, 2.0, 3.0, 4.0]) == pytest.approx(
        [0.1, 0.1, 0.35, 0.6, 1.1, 1.1]
    )


def test_ramp_down_with_negative_amplitude():
    ref = Reference(
        ReferenceConfig(kind="ramp", offset=1.5, amplitude=-1.0, rate=2.0, start_time=0.0)
    )
    assert values(ref, [0.0, 0.25, 0.5, 10.0]) == pytest.approx([1.5, 1.0, 0.5, 0.5])


def test_clamping_and_count():
    # Sine from -0.5 to 2.5 rad sampled at 1 kHz for one period: both ends clamped.
    cfg = ReferenceConfig(kind="sine", offset=-0.5, amplitude=3.0, frequency=1.0)
    ref = Reference(cfg)
    samples = [ref.value(k / 1000.0) for k in range(1000)]
    assert all(0.0 <= a <= HALF_PI for a, _ in samples)
    for k, (a, clamped) in enumerate(samples):
        request = -0.5 + 3.0 * (1.0 - math.cos(2.0 * math.pi * k / 1000.0)) / 2.0
        assert clamped == (request < 0.0 or request > HALF_PI)
        assert a == pytest.approx(min(max(request, 0.0), HALF_PI), abs=1e-12)
    # Analytic count: request < 0 while cos(x) > 2/3,
    # request > pi/2 while cos(x) < 1 - 2(pi/2+0.5)/3.
    low = 2.0 * math.acos(2.0 / 3.0) / (2.0 * math.pi)
    high = 1.0 - 2.0 * math.acos(1.0 - 2.0 * (HALF_PI + 0.5) / 3.0) / (2.0 * math.pi)
    assert sum(c for _, c in samples) == pytest.approx(1000 * (low + high), abs=2)


def test_step_request_above_range_is_clamped():
    ref = Reference(ReferenceConfig(kind="step", amplitude=2.0, start_time=0.5))
    assert ref.value(0.0) == (0.0, False)
    assert ref.value(1.0) == (HALF_PI, True)
    assert ref.request(1.0) == 2.0


def test_custom_clamp_range():
    ref = Reference(ReferenceConfig(angle_min=0.1, angle_max=1.2))
    assert ref.value(0.0) == (1.2, True)
    assert ref.value(3.0) == (0.1, True)


@pytest.mark.parametrize("t", [-1e-9, -1.0, math.nan, math.inf, -math.inf])
def test_bad_time_raises(t):
    with pytest.raises(ValueError, match="reference time"):
        Reference(ReferenceConfig()).value(t)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"kind": "square"}, "kind"),
        ({"kind": 3}, "kind"),
        ({"amplitude": math.nan}, "amplitude"),
        ({"offset": math.inf}, "offset"),
        ({"offset": "0.1"}, "offset"),
        ({"duty": True}, "duty"),
        ({"frequency": 0.0}, "frequency"),
        ({"frequency": -0.2}, "frequency"),
        ({"duty": -0.1}, "duty"),
        ({"duty": 1.5}, "duty"),
        ({"start_time": -1.0}, "start_time"),
        ({"rate": 0.0}, "rate"),
        ({"angle_min": 1.0, "angle_max": 1.0}, "angle_min"),
        ({"kind": "csv"}, "csv_path"),
        ({"csv_path": 5}, "csv_path"),
    ],
)
def test_bad_config(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        ReferenceConfig(**kwargs)


def test_parameter_error_is_a_value_error():
    assert issubclass(ParameterError, ValueError)


def write(tmp_path, text: str):
    path = tmp_path / "profile.csv"
    path.write_text(text)
    return path


def test_csv_interpolates_and_holds(tmp_path):
    path = write(tmp_path, "time,angle\n0.5,0.2\n1.5,1.2\n\n2.0,0.7\n")
    ref = Reference(ReferenceConfig(kind="csv", csv_path=str(path)))
    assert values(ref, [0.0, 0.5, 1.0, 1.5, 1.75, 2.0, 99.0]) == pytest.approx(
        [0.2, 0.2, 0.7, 1.2, 0.95, 0.7, 0.7]
    )


def test_csv_without_header_and_clamped(tmp_path):
    path = write(tmp_path, "0, -0.3\n1, 2.0\n")
    ref = Reference(ReferenceConfig(kind="csv", csv_path=str(path)))
    assert ref.value(0.0) == (0.0, True)
    assert ref.value(0.5) == (pytest.approx(0.85), False)
    assert ref.value(1.0) == (HALF_PI, True)


def test_csv_single_row_is_constant(tmp_path):
    ref = Reference(ReferenceConfig(kind="csv", csv_path=str(write(tmp_path, "0,0.4"))))
    assert values(ref, [0.0, 10.0]) == [0.4, 0.4]


def test_csv_two_rows_at_one_time_are_a_step(tmp_path):
    path = write(tmp_path, "0,0.3\n1,0.3\n1,0.9\n2,0.9\n2,0.5\n")
    ref = Reference(ReferenceConfig(kind="csv", csv_path=str(path)))
    assert values(ref, [0.5, 1.0 - 1e-9, 1.0, 1.5, 2.0 - 1e-9, 2.0, 9.0]) == [
        0.3,
        pytest.approx(0.3),
        0.9,
        0.9,
        pytest.approx(0.9),
        0.5,
        0.5,
    ]
    check_profile(load_profile(path), path, 0.0, 1.6)  # the step is no acceleration


def test_reference_reuses_a_loaded_profile(tmp_path):
    path = write(tmp_path, "0,0.4\n1,0.6\n")
    profile = load_profile(path)
    path.unlink()
    ref = Reference(ReferenceConfig(kind="csv", csv_path=str(path)), profile=profile)
    assert ref.value(0.5)[0] == pytest.approx(0.5)


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "no data rows"),
        ("\n\n", "no data rows"),
        ("time,angle\n", "no data rows"),
        ("0,0.1\n1,abc\n", "line 2: non-numeric"),
        ("time,angle\n0,0.1\nx,y\n", "line 3: non-numeric"),
        ("0,0.1\n1,nan\n", "line 2: non-finite"),
        ("0,0.1\n1,0.2\n1,0.3\n1,0.4\n", "line 4: a third row at time 1.0"),
        ("0,0.1\n2,0.2\n1,0.3\n", "line 3: time 1.0 decreases"),
        ("0,0.1\n1\n", "line 2: expected 2 columns"),
        ("0,0.1\n1,0.2,0.3\n", "line 2: expected 2 columns"),
        ("0,0.1\n1,\n", "line 2: missing value"),
    ],
)
def test_csv_errors(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ParameterError, match=message) as info:
        Reference(ReferenceConfig(kind="csv", csv_path=str(path)))
    assert str(path) in str(info.value)


def test_csv_missing_file(tmp_path):
    path = tmp_path / "absent.csv"
    with pytest.raises(ParameterError, match="file not found"):
        Reference(ReferenceConfig(kind="csv", csv_path=str(path)))


def test_csv_unreadable_path(tmp_path):
    with pytest.raises(ParameterError, match="cannot read"):
        load_profile(tmp_path)
