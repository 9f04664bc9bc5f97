"""The campaign summary's sensitivity ranking (etv_bringup.sweep_report.drivers)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from etv_bringup.sweep_report import drivers

TARGETS = {"tracking_rms": 0.01}


def _record(rms: float, **params) -> dict:
    return {"error": None, "tracking_rms": rms, **{f"p.{k}": v for k, v in params.items()}}


def test_a_monotone_parameter_ranks_first_with_its_sign_and_constants_are_left_out():
    rng = np.random.default_rng(3)
    noise = rng.permutation(20)
    records = [
        _record(0.001 * (1 + i), J=1e-3 * (1 + i), R=float(noise[i]), L=1.5e-3) for i in range(20)
    ]
    records.append(_record(math.inf, J=1.0, R=0.5, L=1.5e-3))  # unsettled: the worst score
    records.append({**_record(0.0, J=-1.0, R=0.0, L=1.5e-3), "error": "J must be > 0"})
    ranked = drivers(records, ["R", "J", "L"], TARGETS)
    assert [n for n, _ in ranked] == ["J", "R"]
    assert ranked[0][1] == pytest.approx(1.0)
    assert abs(ranked[1][1]) < 0.5
    falling = [_record(0.001 * (1 + i), Fs=-float(i)) for i in range(10)]
    assert drivers(falling, ["Fs"], TARGETS)[0][1] == pytest.approx(-1.0)
