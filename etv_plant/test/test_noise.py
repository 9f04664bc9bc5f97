"""The blocked Gaussian draws are numpy's call-by-call draws, bit for bit."""

from __future__ import annotations

import numpy as np

from etv_plant.noise import BLOCK, Gaussian


def test_draws_equal_numpy_call_by_call_across_blocks_and_std_changes():
    ref, noise = np.random.default_rng(11), Gaussian(11)
    for k in range(3 * BLOCK + 5):
        std = 2e-4 if k % 3 else 1.7
        assert noise.draw(std) == float(ref.normal(0.0, std))
