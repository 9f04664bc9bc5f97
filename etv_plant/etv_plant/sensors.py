"""The second throttle position sensor (pure core, no ROS).

Production throttle bodies carry two position sensors with opposite slopes
(TPS1 rises with the opening, TPS2 falls), so that one fault cannot move both
readings the same way. The plant's sensor 1 is :class:`etv_plant.plant.Sensor`
(``/etv/angle``); sensor 2 reads ``theta_min + theta_max - theta`` in rad, plus
its own offset, noise and quantisation, from its own generator, and is published
on ``/etv/angle/sensor_2``. A healthy pair sums to ``theta_min + theta_max``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from etv_core.errors import ParameterError
from etv_plant.noise import Gaussian


@dataclass(frozen=True)
class SecondSensor:
    """Sensor 2: noise std, resolution and offset [rad], seed of its noise."""

    noise_std: float = 0.0
    resolution: float = 0.0
    offset: float = 0.0
    seed: int = 2

    def __post_init__(self):
        for name in ("noise_std", "resolution", "offset"):
            v = getattr(self, name)
            if not math.isfinite(v) or (name != "offset" and v < 0.0):
                limit = "" if name == "offset" else " and >= 0"
                raise ParameterError(f"sensor2.{name} must be finite{limit}, got {v!r}")


class SecondSensorReader:
    """Reads sensor 2 for a plate angle."""

    def __init__(self, config: SecondSensor, theta_min: float, theta_max: float):
        self.config = config
        self.span = theta_min + theta_max
        self._rng = Gaussian(config.seed)

    def read(self, theta: float) -> float:
        c = self.config
        y = self.span - theta + c.offset
        if c.noise_std > 0.0:
            y += self._rng.draw(c.noise_std)
        if c.resolution > 0.0:
            y = round(y / c.resolution) * c.resolution
        return y
