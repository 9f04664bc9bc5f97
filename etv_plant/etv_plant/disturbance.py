"""The step perturbation of the plant (the paper's "0.2 rad at t = 6 s"), as a plant feels it.

Three kinds (``Disturbances.step_kind``), each switched on at ``step_time`` with
``step_amplitude`` (0 = off). The kind must be named whenever the amplitude is not 0:
its unit depends on it, and a scenario written when the only kind was the
displacement must not silently become a knock of the same number:

* ``knock``: a torque pulse on the plate, ``step_amplitude`` the angular
  impulse [N m s] (positive opening) delivered at constant torque over
  ``step_width`` seconds. It acts through the equation of motion, so stiction,
  the detent and the stops treat it as any torque: a held plate moves only if the
  pulse exceeds the friction band.
* ``unknown-input``: a step of ``step_amplitude`` in the paper's unknown input
  ``d`` (added to the white ``d(t)``), entering along ``D``: what a UIO exists to
  reject. ``D1 d`` is a velocity input, ``D2 d`` a torque ``J D2 d``; a plate held
  by stiction feels only the torque.
* ``teleport``: the old model, an instantaneous displacement of the plate by
  ``step_amplitude`` rad, clamped to the stops. No force acts; kept under this
  name only to reproduce earlier runs.

A load-torque step (airflow) is ``Disturbances.load_torque`` from ``load_time``.
"""

from __future__ import annotations

import math

from etv_core.errors import ParameterError

STEP_KINDS = ("knock", "unknown-input", "teleport")


def check_step(kind: str, width: float, amplitude: float = 0.0) -> None:
    """Raise :class:`ParameterError` for an unknown or missing kind or a bad pulse width."""
    if kind not in STEP_KINDS and (kind or amplitude != 0.0):
        raise ParameterError(
            f"step_kind must be one of {', '.join(STEP_KINDS)} (the unit of step_amplitude "
            f"depends on it; the old displacement is 'teleport'), got {kind!r}"
        )
    if not (isinstance(width, (int, float)) and math.isfinite(width) and width > 0.0):
        raise ParameterError(f"step_width must be a finite number > 0, got {width!r}")


class StepPerturbation:
    """What the step perturbation adds over one control period ``[t, t + dt)``."""

    def __init__(self, kind: str, time: float, amplitude: float, width: float):
        check_step(kind, width, amplitude)
        self.kind, self.time, self.amplitude, self.width = kind, time, amplitude, width
        self._teleported = kind != "teleport" or amplitude == 0.0

    def displacement(self, t: float, dt: float) -> float:
        """The teleport's jump [rad], once, in the period that passes ``time``; else 0."""
        if self._teleported or t + dt <= self.time:
            return 0.0
        self._teleported = True
        return self.amplitude

    def torque(self, t: float, dt: float) -> float:
        """Mean knock torque [N m] over the period (the pulse's overlap with it)."""
        if self.kind != "knock" or self.amplitude == 0.0:
            return 0.0
        overlap = min(t + dt, self.time + self.width) - max(t, self.time)
        if overlap <= 1e-9 * dt:
            return 0.0
        return self.amplitude / self.width * overlap / dt

    def unknown_input(self, t: float, dt: float) -> float:
        """The step in ``d`` held over the period (on from the period whose middle passed
        ``time``)."""
        if self.kind != "unknown-input" or t + 0.5 * dt < self.time:
            return 0.0
        return self.amplitude
