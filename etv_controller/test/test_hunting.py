"""The hunting guard: the friction compensation's scale, cut by a plate that cycles
around its set point and by nothing else."""

import math

import numpy as np
import pytest

from etv_controller.hunting import CHAIN, FLOOR, HALF, NEAR, SPACING, STALL, HuntingGuard
from etv_controller.pdc import ControllerConfig
from etv_core.errors import ParameterError


def _feed(guard, errors, stuck=False):
    for e in errors:
        guard.update(float(e), True, stuck)


def _cycle(amplitude, period=15e-3, seconds=0.1):
    """The sampled error of a plate hunting ``amplitude`` about its set point (1 kHz)."""
    t = np.arange(0.0, seconds, 1e-3)
    return amplitude * np.sin(2.0 * math.pi * t / period + 0.3)


def test_a_sustained_cycle_cuts_the_compensation_down_to_the_floor():
    g = HuntingGuard(cut=0.7)
    errors = _cycle(1.5e-3)  # +-1.5 mrad, 15 ms: seeded bodies 1.2-1.3 x stronger
    _feed(g, errors[:22])  # the first reversals (3 in 22 ms): not yet a cycle
    assert g.scale == 1.0
    _feed(g, errors[22:])
    assert g.scale == FLOOR


def test_an_arrival_that_rings_a_few_times_or_a_knock_leaves_the_law_alone():
    g = HuntingGuard(cut=0.7)
    g.edge()
    _feed(g, np.linspace(-10e-3, 0.0, 10))  # the approach
    ring = [1.5e-3, -1.5e-3, 1.2e-3]  # CHAIN - 1 reversals
    _feed(g, [x for r in ring[: CHAIN - 1] for x in (r, r)])
    assert g.scale == 1.0
    _feed(g, [20e-3, 20e-3])  # a knock: beyond NEAR, the linear loop's excursion
    _feed(g, [x for r in ring for x in (-r, -r)])
    assert g.scale == 1.0 and 20e-3 > NEAR


@pytest.mark.parametrize("noise", [2e-4, 4e-4])  # the campaign's bodies: 1e-4 .. 4e-4
def test_sensor_noise_at_rest_never_cuts(noise):
    rng = np.random.default_rng(7)
    for offset in (0.0, 3e-4, -6e-4):
        g = HuntingGuard(cut=0.7)
        noisy = offset + rng.normal(0.0, noise, 20000)
        _feed(g, np.round(noisy / 4e-4) * 4e-4)  # the paper's sensor: 0.2 mrad, 0.4 mrad steps
        assert g.scale == 1.0


def _reversals(halves, amplitude=1.5e-3):
    """Excursions alternating across the set point, ``halves[i]`` ticks each."""
    return [amplitude * (-1) ** i for i, n in enumerate(halves) for _ in range(n)]


def test_reversals_that_are_not_periodic_are_no_cycle():
    regular = [7] * (CHAIN + 2)
    g = HuntingGuard(cut=0.7)
    _feed(g, _reversals(regular))
    assert g.scale < 1.0  # the same excursions at a cycle's period cut
    uneven = [4, int(SPACING * 4) + 1] * CHAIN  # each half period SPACING x off the last
    assert max(uneven) <= HALF
    for halves in (uneven, [HALF + 1] * (2 * CHAIN)):
        g = HuntingGuard(cut=0.7)
        _feed(g, _reversals(halves))
        assert g.scale == 1.0


def test_a_new_set_point_restores_the_full_compensation_for_its_approach():
    g = HuntingGuard(cut=0.7)
    _feed(g, _cycle(1.5e-3))
    assert g.scale == FLOOR
    g.edge()
    assert g.scale == 1.0


def test_a_plate_stuck_off_its_set_point_restores_the_compensation():
    g = HuntingGuard(cut=0.7)
    _feed(g, _cycle(1.5e-3))
    assert g.scale == FLOOR
    _feed(g, [2e-3] * (STALL - 1), stuck=True)
    assert g.scale == FLOOR
    _feed(g, [2e-3], stuck=True)
    assert g.scale == pytest.approx(FLOOR / 0.7)
    _feed(g, [2e-3] * 10 * STALL, stuck=True)
    assert g.scale == 1.0


def test_a_moving_reference_or_a_new_set_point_restarts_the_count():
    g = HuntingGuard(cut=0.7)
    errors = _cycle(1.5e-3)
    for e in errors:
        g.update(float(e), True, False)
        g.edge()  # every tick a new set point: no cycle is ever seen
    assert g.scale == 1.0
    for e in errors:
        g.update(float(e), False, False)
    assert g.scale == 1.0


@pytest.mark.parametrize("cut", [0.0, -0.5, 1.5, float("nan")])
def test_hunt_cut_outside_0_1_is_refused(cut):
    with pytest.raises(ParameterError, match="hunt_cut"):
        ControllerConfig(hunt_cut=cut)
