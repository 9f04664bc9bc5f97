"""Gaussian noise for the 1 kHz cores, a block of draws per numpy call.

``Gaussian(seed).draw(std)`` returns, one at a time, the numbers that
``numpy.random.default_rng(seed).normal(0.0, std)`` returns call by call (the same bits:
the generator's standard normals scaled by ``std``), but asks numpy for ``BLOCK``
standard normals at once: a numpy call per draw costs more than the rest of a plant step.
"""

from __future__ import annotations

import numpy as np

BLOCK = 1024


class Gaussian:
    """``draw(std)``: the next normal draw of mean 0 and standard deviation ``std``."""

    def __init__(self, seed: int | None):
        self._rng = np.random.default_rng(seed)
        self._block: list[float] = []
        self._next = 0

    def draw(self, std: float) -> float:
        if self._next == len(self._block):
            self._block, self._next = self._rng.standard_normal(BLOCK).tolist(), 0
        z = self._block[self._next]
        self._next += 1
        return std * z
