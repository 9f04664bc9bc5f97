"""The PID's ``omega`` sweep on the physical plant core (docs/BASELINES.md)."""

from __future__ import annotations

import math

import numpy as np

from etv_controller.pid import PIDController
from etv_core.parameters import PhysicalParams, as_parameter_set
from etv_design.pid_design import design_pid

TUNING_OMEGAS = (20.0, 40.0, 60.0, 80.0, 100.0, 150.0, 200.0, 300.0)


TUNING_PROFILE = ((0.0, 0.8), (0.4, 0.3), (0.8, 1.2), (1.2, 0.05))
"""(time [s], reference [rad]) steps of the tuning run (1.6 s): up, down, up across and
down to near the lower end. Not the report's PWM 0 <-> pi/2."""


def tuning_run(
    params: PhysicalParams,
    omega: float,
    profile=TUNING_PROFILE,
    duration: float = 1.6,
    dt: float = 1e-3,
    noise_std: float = 2e-4,
    resolution: float = 4e-4,
    seed: int = 7,
) -> dict:
    """Closed loop of the PID on the physical plant core over ``profile``; ITAE etc."""
    from etv_plant.plant import Sensor, ThrottlePlant

    plant = ThrottlePlant(
        params, sensor=Sensor(noise_std, resolution, seed), theta_init=params.theta0
    )
    ctl = PIDController(design_pid(params, omega))
    times = np.array([t for t, _ in profile])
    refs = np.array([r for _, r in profile])
    n = int(round(duration / dt))
    u, itae, peak_over = 0.0, 0.0, 0.0
    volts = np.empty(n)
    for k in range(n):
        t = k * dt
        plant.step(dt if k else 0.0, u)
        s = plant.sample()
        i = int(np.searchsorted(times, t, side="right")) - 1
        r = refs[max(i, 0)]
        u = ctl.update(dt if k else 0.0, s.angle_measured, r)
        volts[k] = u
        itae += (t - times[max(i, 0)]) * abs(r - s.theta) * dt
        if i > 0:
            step = refs[i] - refs[i - 1]
            peak_over = max(peak_over, (s.theta - r) * math.copysign(1.0, step) / abs(step))
    return {
        "omega": float(omega),
        "itae": itae,
        "max_overshoot_pct": 100.0 * peak_over,
        "rest_voltage_std": float(np.std(volts[int(0.3 / dt) : int(0.4 / dt)])),
    }


def tune_omega(params="dv-e5", omegas=TUNING_OMEGAS, **kwargs) -> tuple[float, list[dict]]:
    """The ``omega`` of ``omegas`` with the least ITAE on :func:`tuning_run`, and the sweep."""
    params = as_parameter_set(params)
    rows = [tuning_run(params, w, **kwargs) for w in omegas]
    best = min(rows, key=lambda r: r["itae"])
    return best["omega"], rows
