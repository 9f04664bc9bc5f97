"""Writes the reference of the identification scenario, etv_bringup/scenarios/identify.csv.

Run from the repository root: ``python tools/identify_profile.py``. The profile (9.6 s) is
followed in closed loop, so the plate never meets a stop at speed; the fitted first 7.2 s
hold steps between operating points (saturated moves, both directions), a chirp
0.5 -> 6 Hz around 0.7 rad (1.4 s), a 2 Hz sine 0.01 .. 0.45 rad (through limp-home at
speed, both ways) and ramps (0.6 rad/s) down through limp-home to 0 and up (1 rad/s)
to 1.1 rad; the last 2.4 s (what etv-identify holds back for validation) hold the same
kinds of motion again.
"""

from __future__ import annotations

import math
from pathlib import Path

OUT = Path(__file__).resolve().parents[1] / "ros_ws/src/etv_bringup/etv_bringup/scenarios"
EDGE = 1e-3  # [s] a step is a 1 ms ramp in the linearly interpolated profile


def points() -> list[tuple[float, float]]:
    pts: list[tuple[float, float]] = []

    def step_to(t: float, angle: float) -> None:
        if pts:
            pts.append((t - EDGE, pts[-1][1]))
        pts.append((t, angle))

    for t, a in (
        (0.0, 0.3),
        (0.4, 0.9),
        (0.8, 0.5),
        (1.2, 1.4),
        (1.6, 0.2),
        (2.0, 1.0),
        (2.4, 0.05),
    ):
        step_to(t, a)
    t0, t1, f0, f1 = 2.8, 4.2, 0.5, 6.0
    step_to(t0, 0.7)
    for k in range(1, int(round((t1 - t0) / 2e-3)) + 1):
        s = k * 2e-3
        phase = 2 * math.pi * (f0 * s + (f1 - f0) / (2 * (t1 - t0)) * s * s)
        pts.append((t0 + s, 0.7 + 0.25 * math.sin(phase)))
    # through limp-home at speed, both ways: a plate crossing theta0 slowly is caught by
    # the detent, and one that only rests there tells theta0 from the spring alone
    t0, t1 = 4.25, 5.0
    step_to(t0, 0.45)
    for k in range(1, int(round((t1 - t0) / 2e-3)) + 1):
        s = k * 2e-3
        pts.append((t0 + s, 0.23 + 0.22 * math.cos(2 * math.pi * 2.0 * s)))
    step_to(5.05, 0.6)
    pts += [(6.05, 0.0), (7.15, 1.1)]
    for t, a in ((7.2, 1.2), (7.5, 0.3), (7.8, 0.8)):
        step_to(t, a)
    t0, t1 = 8.1, 8.85
    step_to(t0, 0.6)
    for k in range(1, int(round((t1 - t0) / 2e-3)) + 1):
        s = k * 2e-3
        pts.append((t0 + s, 0.6 + 0.2 * math.sin(2 * math.pi * 2.0 * s)))
    step_to(8.9, 0.4)
    pts.append((9.6, 0.05))
    return pts


def main() -> None:
    lines = ["time,angle"] + [f"{t:.4f},{a:.5f}" for t, a in points()]
    (OUT / "identify.csv").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
