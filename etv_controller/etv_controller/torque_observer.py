"""An extended-state observer of the plate with the lumped torque error as its third state.

The velocity equation of the reduced model (12) on a body that is not the design's has a
torque the model does not know (a weaker motor, a stiffer spring, a shifted limp-home
angle): ``x2' = a21 (x1 - x10) + av x2 + p(x1) + b u + d``, with ``p`` the preload
``-lam sgn(x1 - x10)`` and ``d`` [rad/s^2] everything else, friction included. The NUIO's
unknown-input direction ``D = 1e3 (1, 1)`` is not matched to ``B``, so a constant ``d``
leaves its velocity estimate ``d / 51.8 1/s`` off; here ``d`` is a state (``d' = 0``), so a
constant torque error leaves no velocity bias. The command enters through the current's
lag ``L / R`` (as in the NUIO), and so does the back-EMF's share of the current: the
model is fed ``Kv (omega_hat - lag(omega_hat))`` besides (``kv``, as in the NUIO); the
preload at the measured angle. The observer is the exact
zero-order-hold discretisation in current-estimator form (this tick's angle corrects this
tick's estimate) with its three error poles at ``exp(-bandwidth dt)``: a constant ``d``
is estimated with the step response of ``(bandwidth / (s + bandwidth))^3``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from etv_core.errors import ParameterError
from etv_core.parameters import as_parameter_set


def _ackermann(phi: np.ndarray, h: np.ndarray, pole: float) -> np.ndarray:
    """``L`` such that ``phi - L h`` has the characteristic polynomial ``(z - pole)^n``."""
    n = phi.shape[0]
    eye = np.eye(n)
    obs = np.vstack([h @ np.linalg.matrix_power(phi, k) for k in range(n)])
    return np.linalg.matrix_power(phi - pole * eye, n) @ np.linalg.solve(obs, eye[:, -1])


class TorqueObserver:
    """``update(dt, y, u_prev, preload)``; ``x`` is ``[theta, omega, d]`` (None before the
    first angle)."""

    def __init__(
        self,
        a21: float,
        av: float,
        b: float,
        x10: float,
        bandwidth: float,
        tau: float = 0.0,
        kv: float = 0.0,
    ):
        for name, v in (("bandwidth", bandwidth), ("tau", tau)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ParameterError(f"{name} must be a finite number >= 0, got {v!r}")
        self.a21, self.av, self.b, self.x10 = float(a21), float(av), float(b), float(x10)
        self.bandwidth, self.tau, self.kv = float(bandwidth), float(tau), float(kv)
        self._disc: dict[float, tuple] = {}
        self._rows: dict[float, tuple] = {}  # per dt: rows (phi_i0, phi_i1, phi_i2, gamma_i, L_i)
        self.x: list[float] | None = None
        self._lag = self._wlag = 0.0  # the command's and the velocity's lag states

    @classmethod
    def for_gains(cls, gains, bandwidth: float) -> TorqueObserver:
        """The observer on the model the T-S gains were designed for."""
        body = as_parameter_set(gains.params)
        plate = body.reduced()
        return cls(
            float(gains.A[0, 1, 0]),
            float(gains.A[0, 1, 1]),
            float(gains.B[0, 1, 0]),
            plate.x10,
            bandwidth,
            body.L / body.R,
            -plate.a32,
        )

    def matrices(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Phi, Gamma, L)`` for the period ``dt`` (cached); ``Gamma`` takes an acceleration
        held over the period into the state."""
        m = self._disc.get(dt)
        if m is None:
            aug = np.zeros((4, 4))
            aug[:3, :3] = [[0.0, 1.0, 0.0], [self.a21, self.av, 1.0], [0.0, 0.0, 0.0]]
            aug[1, 3] = 1.0
            ex = expm(aug * dt)
            phi, gamma = ex[:3, :3], ex[:3, 3]
            m = (phi, gamma, _ackermann(phi, phi[0:1, :], math.exp(-self.bandwidth * dt)))
            self._disc[dt] = m
        return m

    def noise_gains(self, dt: float) -> np.ndarray:
        """Standard deviations of the ``(theta, omega, d)`` estimates per unit standard
        deviation of white angle noise (the stationary covariance of the error system)."""
        phi, _, gain = self.matrices(dt)
        c = np.array([[1.0, 0.0, 0.0]])
        m = (np.eye(3) - np.outer(gain, c)) @ phi
        p = np.outer(gain, gain)  # sum_k m^k L L^T m^k^T by doubling (the triple pole near 1
        for _ in range(40):  # makes the direct Lyapunov solve ill-conditioned)
            p, m = p + m @ p @ m.T, m @ m
        return np.sqrt(np.diag(p))

    def update(self, dt: float, y: float, u_prev: float, preload: float) -> None:
        """Predict over ``dt`` with the command ``u_prev`` [V] held since the last tick and the
        model's ``preload`` [rad/s^2], correct with the angle ``y``; the first call (or
        ``dt == 0`` before any) starts at ``(y, 0, 0)``."""
        if self.x is None:
            self.x, self._lag, self._wlag = [float(y), 0.0, 0.0], 0.0, 0.0
            return
        if dt <= 0.0:
            return
        u = u_prev
        if self.tau > 0.0:  # mean over the period of u through 1 / (tau s + 1)
            a = math.exp(-dt / self.tau)
            f = (1.0 - a) * self.tau / dt
            start, self._lag = self._lag, u_prev + (self._lag - u_prev) * a
            u = u_prev + (start - u_prev) * f
            w = self.x[1]  # and the back-EMF's voltage: kv (w - lag(w))
            start, self._wlag = self._wlag, w + (self._wlag - w) * a
            u -= self.kv * (start - w) * f
        rows = self._rows.get(dt)
        if rows is None:  # plain floats: numpy costs more than the arithmetic at 1 kHz
            phi, gamma, gain = self.matrices(dt)
            rows = tuple(tuple(float(v) for v in (*phi[i], gamma[i], gain[i])) for i in range(3))
            self._rows[dt] = rows
        w = self.b * u + preload - self.a21 * self.x10
        x0, x1, x2 = self.x
        (a0, b0, c0, g0, l0), (a1, b1, c1, g1, l1), (a2, b2, c2, g2, l2) = rows
        p0 = a0 * x0 + b0 * x1 + c0 * x2 + g0 * w
        p1 = a1 * x0 + b1 * x1 + c1 * x2 + g1 * w
        p2 = a2 * x0 + b2 * x1 + c2 * x2 + g2 * w
        r = y - p0
        self.x = [p0 + l0 * r, p1 + l1 * r, p2 + l2 * r]
