"""An independent, event-driven reference solution of the throttle model for tests.

Integrates model (8) with ``scipy.integrate.solve_ivp`` (DOP853, tight
tolerances) between switching events located by root finding: velocity zero
(stick/slip decision), theta0 crossings, hard stops, and breakaway of a stuck
plate. Shares no code with the plant core.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

TOL = dict(rtol=1e-11, atol=1e-13)
CAPTURE = 1e-4  # [rad/s] a plate crossing theta0 slower than this stays at theta0


class HybridReference:
    """Hybrid-automaton simulation of one throttle body (no disturbance inputs)."""

    def __init__(self, p, theta=None):
        self.p = p
        self.x = np.array([p.theta0 if theta is None else theta, 0.0, 0.0])
        self.stuck = True
        self.direction = 0.0

    def _tau(self, th, i):
        p = self.p
        return p.Kt * i - p.m1 * (th - p.theta0)

    def _leaves(self, th, i):
        """Net torque if a resting plate breaks away, else None."""
        p, tau = self.p, self._tau(th, i)
        if th >= p.theta_max - 1e-12:
            net = tau - p.D
            return net if net < -p.Fs else None
        if th <= p.theta_min + 1e-12:
            net = tau + p.D
            return net if net > p.Fs else None
        if abs(th - p.theta0) < 1e-12:
            return tau - math.copysign(p.D, tau) if abs(tau) > p.D + p.Fs else None
        net = tau - math.copysign(p.D, th - p.theta0)
        return net if abs(net) > p.Fs else None

    def advance(self, u: float, dt: float) -> None:
        p = self.p
        t, t_end = 0.0, dt
        while t_end - t > 1e-15:
            th, w, i = self.x
            if self.stuck:
                net = self._leaves(th, i)
                if net is None:

                    def rhs(_t, z):
                        return [(u - p.R * z[0]) / p.L]

                    def breakaway(_t, z):
                        tau = self._tau(th, z[0])
                        if th >= p.theta_max - 1e-12:
                            return (tau - p.D) + p.Fs
                        if th <= p.theta_min + 1e-12:
                            return (tau + p.D) - p.Fs
                        if abs(th - p.theta0) < 1e-12:
                            return abs(tau) - (p.D + p.Fs)
                        return abs(tau - math.copysign(p.D, th - p.theta0)) - p.Fs

                    breakaway.terminal = True
                    sol = solve_ivp(rhs, (t, t_end), [i], method="DOP853", events=breakaway, **TOL)
                    self.x[2] = sol.y[0, -1]
                    t = sol.t[-1]
                    if sol.status == 1:
                        self.x[2] = sol.y_events[0][0][0]
                        net = self._leaves(th, self.x[2] * (1 + 1e-12))
                        self.direction = math.copysign(
                            1.0, net if net is not None else -(th - p.theta0) or 1.0
                        )
                        self.stuck = False
                    continue
                self.stuck = False
                self.direction = math.copysign(1.0, net)
            s_w = math.copysign(1.0, w) if w != 0.0 else self.direction
            s_th = math.copysign(1.0, th - p.theta0) if th != p.theta0 else s_w

            def rhs(_t, z, s_w=s_w, s_th=s_th):
                return [
                    z[1],
                    (p.Kt * z[2] - p.B * z[1] - p.Fs * s_w - p.m1 * (z[0] - p.theta0) - p.D * s_th)
                    / p.J,
                    (u - p.R * z[2] - p.Kv * z[1]) / p.L,
                ]

            def stop_vel(_t, z):
                return z[1]

            stop_vel.terminal = True
            stop_vel.direction = -s_w

            def cross(_t, z):
                return z[0] - p.theta0

            cross.terminal = True
            cross.direction = -s_th

            def hit_max(_t, z):
                return z[0] - p.theta_max

            hit_max.terminal = True
            hit_max.direction = 1

            def hit_min(_t, z):
                return z[0] - p.theta_min

            hit_min.terminal = True
            hit_min.direction = -1
            sol = solve_ivp(
                rhs,
                (t, t_end),
                self.x,
                method="DOP853",
                events=[stop_vel, cross, hit_max, hit_min],
                **TOL,
            )
            t = sol.t[-1]
            self.x = sol.y[:, -1].copy()
            if sol.status != 1:
                continue
            which = next(k for k, ev in enumerate(sol.t_events) if len(ev))
            self.x = sol.y_events[which][0].copy()
            if which == 0:  # velocity zero: stick or reverse
                self.x[1] = 0.0
                self.stuck = True
            elif which == 1:  # theta0 crossing
                self.x[0] = p.theta0
                if abs(self.x[1]) < CAPTURE:
                    self.x[1] = 0.0
                    self.stuck = True
                else:
                    self.direction = math.copysign(1.0, self.x[1])
            else:  # a hard stop
                self.x[0] = p.theta_max if which == 2 else p.theta_min
                self.x[1] = 0.0
                self.stuck = True


def spring_return_time(p, i0: float, state: str, diode_drop: float = 0.7) -> float:
    """Time from the bridge leaving drive until a plate resting on the open stop with
    current ``i0`` first reaches theta0, with the bridge in ``state`` (``brake``: 0 V
    across the motor; ``off``: free-wheel at ``-(v_supply + 2 diode_drop)`` until the
    current is zero, then no current). Event-driven, independent of the plant core."""
    vc = p.v_supply + 2.0 * diode_drop
    u = 0.0 if state == "brake" else -vc
    # resting on the stop: i(t) = u/R + (i0 - u/R) exp(-R t / L) until the net torque
    # Kt i - m1 (theta_max - theta0) falls below the stop's band edge D - Fs
    i_b = (p.D - p.Fs + p.m1 * (p.theta_max - p.theta0)) / p.Kt
    i_inf = u / p.R
    if not (i_inf < i_b < i0):
        raise ValueError("the plate does not leave the stop")
    t = p.L / p.R * math.log((i0 - i_inf) / (i_b - i_inf))
    x = [p.theta_max, 0.0, i_b]

    def rhs(_t, z, u=u):
        return [
            z[1],
            (p.Kt * z[2] - p.B * z[1] + p.Fs - p.m1 * (z[0] - p.theta0) - p.D) / p.J,
            (u - p.R * z[2] - p.Kv * z[1]) / p.L,
        ]

    def at_theta0(_t, z):
        return z[0] - p.theta0

    def at_zero_current(_t, z):
        return z[2]

    def reversed_(_t, z):
        return z[1]

    at_theta0.terminal = at_zero_current.terminal = reversed_.terminal = True
    reversed_.direction = 1.0
    events = [at_theta0, reversed_] + ([at_zero_current] if state == "off" else [])
    sol = solve_ivp(rhs, (t, t + 10.0), x, method="DOP853", events=events, **TOL)
    if len(sol.t_events[0]):
        return float(sol.t_events[0][0])
    if len(sol.t_events[1]) or not (state == "off" and len(sol.t_events[2])):
        raise ValueError("the plate stopped before theta0")
    t, (th, w, _) = float(sol.t_events[2][0]), sol.y_events[2][0]
    assert abs(p.Kv * w) <= vc  # the diodes block from here on: i = 0

    def rhs_open(_t, z):
        return [z[1], (-p.B * z[1] + p.Fs - p.m1 * (z[0] - p.theta0) - p.D) / p.J]

    def stopped(_t, z):
        return z[1]

    stopped.terminal = True
    stopped.direction = 1.0
    sol = solve_ivp(
        rhs_open, (t, t + 10.0), [th, w], method="DOP853", events=[at_theta0, stopped], **TOL
    )
    if not len(sol.t_events[0]):
        raise ValueError("the plate stopped before theta0")
    return float(sol.t_events[0][0])
