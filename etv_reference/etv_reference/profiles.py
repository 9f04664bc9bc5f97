"""Reference signals y_d(t) for the plate angle: PWM, step, ramp, sine, CSV profile.

Pure core, no ROS. Every periodic or stepped signal moves between the low level
``offset`` and the high level ``offset + amplitude``; the default is the paper's
PWM between 0 and pi/2 rad at 0.2 Hz, starting high at t = 0. Every output is
clamped to ``[angle_min, angle_max]`` and :meth:`Reference.value` says whether it
was, so a request outside the plate's range is never passed on.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from etv_core.errors import ParameterError

KINDS = ("pwm", "step", "ramp", "sine", "csv")

EDGE_TOL = 1e-9
"""PWM edges are taken this many cycles early, so a sample time that is an edge
up to floating-point rounding (``k * period``) falls on the edge's later side."""


@dataclass(frozen=True)
class ReferenceConfig:
    """What reference to generate. Angles in rad, times in s, frequency in Hz."""

    kind: str = "pwm"  # one of KINDS
    amplitude: float = math.pi / 2  # high level - low level (pwm, sine, step, ramp) [rad]
    offset: float = 0.0  # low level, the value at t = 0 for sine, step, ramp [rad]
    frequency: float = 0.2  # pwm and sine frequency [Hz]
    duty: float = 0.5  # pwm fraction of the period spent high [-]
    phase: float = 0.0  # pwm and sine phase advance [rad]
    start_time: float = 1.0  # step and ramp start [s]
    rate: float = 0.5  # ramp slope magnitude [rad/s]
    csv_path: str = ""  # csv profile file (kind 'csv')
    angle_min: float = 0.0  # lower clamp [rad]
    angle_max: float = math.pi / 2  # upper clamp [rad]

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(f.default, str):
                if not isinstance(v, str):
                    raise ParameterError(f"{f.name} must be a string, got {v!r}")
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"{f.name} must be a finite number, got {v!r}")
        if self.kind not in KINDS:
            raise ParameterError(f"kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if not self.frequency > 0.0:
            raise ParameterError(f"frequency must be > 0, got {self.frequency!r}")
        if not 0.0 <= self.duty <= 1.0:
            raise ParameterError(f"duty must lie within [0, 1], got {self.duty!r}")
        if self.start_time < 0.0:
            raise ParameterError(f"start_time must be >= 0, got {self.start_time!r}")
        if not self.rate > 0.0:
            raise ParameterError(f"rate must be > 0, got {self.rate!r}")
        if not self.angle_min < self.angle_max:
            raise ParameterError(
                f"angle_min ({self.angle_min}) must be < angle_max ({self.angle_max})"
            )
        if self.kind == "csv" and not self.csv_path:
            raise ParameterError("csv_path must name a file when kind is 'csv'")


@dataclass(frozen=True, eq=False)
class Profile:
    """A sampled (time, angle) profile: non-decreasing times, finite values; two rows at
    one time are a step (the second angle holds from that time on)."""

    times: np.ndarray
    angles: np.ndarray

    def __call__(self, t: float) -> float:
        """Linear interpolation; the first value before the first time, the last after; at
        a step's time the later value (``np.interp`` takes the last row with time <= t:
        tests/test_reference.py pins it)."""
        return float(np.interp(t, self.times, self.angles))


def load_profile(path: str | Path) -> Profile:
    """Read a two-column ``time,angle`` CSV file with an optional header line.

    Blank lines are skipped; a first line without any number is the header.
    Raises :class:`ParameterError` naming the file, and the line where there is
    one, for a missing or unreadable file, no data rows, a wrong column count, a
    missing, non-numeric or non-finite value, a time that decreases, or a third row at
    one time (two rows at one time are a step).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ParameterError(f"csv profile {path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"csv profile {path}: cannot read: {exc}") from None
    rows: list[tuple[float, float]] = []
    seen_line = False
    for lineno, cells in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in cells]
        if not any(cells):
            continue
        is_header = not seen_line and not any(_is_number(c) for c in cells)
        seen_line = True
        if is_header:
            continue
        if len(cells) != 2:
            raise ParameterError(
                f"csv profile {path}, line {lineno}: expected 2 columns "
                f"(time, angle), got {len(cells)}"
            )
        if not all(cells):
            raise ParameterError(
                f"csv profile {path}, line {lineno}: missing value (truncated line?)"
            )
        try:
            t, a = float(cells[0]), float(cells[1])
        except ValueError:
            raise ParameterError(
                f"csv profile {path}, line {lineno}: non-numeric value in {','.join(cells)!r}"
            ) from None
        if not (math.isfinite(t) and math.isfinite(a)):
            raise ParameterError(f"csv profile {path}, line {lineno}: non-finite value")
        if rows and t < rows[-1][0]:
            raise ParameterError(
                f"csv profile {path}, line {lineno}: time {t} decreases (previous {rows[-1][0]})"
            )
        if len(rows) >= 2 and t == rows[-1][0] == rows[-2][0]:
            raise ParameterError(
                f"csv profile {path}, line {lineno}: a third row at time {t} "
                "(two rows at one time are a step)"
            )
        rows.append((t, a))
    if not rows:
        raise ParameterError(f"csv profile {path}: no data rows")
    data = np.array(rows, dtype=float)
    return Profile(times=data[:, 0], angles=data[:, 1])


MAX_ACCELERATION = 1.0e6
"""[rad/s^2] a profile's second derivative beyond this is no pedal trace: 700 times what the
dv-e5 plate can do at 12 V (1.46e3 rad/s^2), and more than any angle within the stops sampled
at 1 kHz can show (2 x 1.7 rad x (1 kHz)^2 = 3.4e6 needs a full-range jump every tick)."""


def check_profile(
    profile: Profile, path, lo: float, hi: float, max_acceleration: float = MAX_ACCELERATION
) -> None:
    """Raise :class:`ParameterError` (one line naming the file and the row) for an angle
    outside ``[lo, hi]`` or an acceleration (second difference on the profile's own time
    grid, between rows that are not a step) beyond ``max_acceleration``."""
    t, a = profile.times, profile.angles
    out = np.flatnonzero((a < lo) | (a > hi))
    if out.size:
        i = int(out[0])
        raise ParameterError(
            f"csv profile {path}: angle {a[i]:g} rad at t = {t[i]:g} s is outside the stops "
            f"[{lo:g}, {hi:g}] rad"
        )
    dt = np.diff(t)
    smooth = (dt[1:] > 0.0) & (dt[:-1] > 0.0)  # three rows, no step among them
    if not smooth.any():
        return
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.diff(a) / dt
        acc = np.where(smooth, 2.0 * np.diff(slope) / (t[2:] - t[:-2]), 0.0)
    i = int(np.argmax(np.abs(acc)))
    if abs(acc[i]) > max_acceleration:
        raise ParameterError(
            f"csv profile {path}: acceleration {acc[i]:.3g} rad/s^2 at t = {t[i + 1]:g} s "
            f"exceeds {max_acceleration:g} rad/s^2 (times in seconds? write a step as two "
            "rows at one time)"
        )


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


class Reference:
    """The reference signal of a :class:`ReferenceConfig`, clamped to its angle range.

    ``profile`` reuses an already loaded CSV profile (kind 'csv'); without it the
    file ``config.csv_path`` is read here.
    """

    def __init__(self, config: ReferenceConfig, profile: Profile | None = None):
        self.config = config
        self.profile = (profile or load_profile(config.csv_path)) if config.kind == "csv" else None

    def value(self, t: float) -> tuple[float, bool]:
        """``(angle, clamped)`` at time ``t >= 0``; ``clamped`` when the request was outside."""
        t = float(t)
        if not math.isfinite(t) or t < 0.0:
            raise ValueError(f"reference time must be finite and >= 0, got {t!r}")
        request = self.request(t)
        angle = min(max(request, self.config.angle_min), self.config.angle_max)
        return angle, angle != request

    def request(self, t: float) -> float:
        """The unclamped signal at ``t``."""
        c = self.config
        if c.kind == "pwm":
            cycle = c.frequency * t + c.phase / (2.0 * math.pi) + EDGE_TOL
            high = cycle - math.floor(cycle) < c.duty
            return c.offset + c.amplitude if high else c.offset
        if c.kind == "sine":
            angle = 2.0 * math.pi * c.frequency * t + c.phase
            return c.offset + c.amplitude * (1.0 - math.cos(angle)) / 2.0
        if c.kind == "step":
            return c.offset + c.amplitude if t >= c.start_time else c.offset
        if c.kind == "ramp":
            travel = min(c.rate * max(t - c.start_time, 0.0), abs(c.amplitude))
            return c.offset + math.copysign(travel, c.amplitude)
        if self.profile is None:  # only a csv reference gets here, and it has its profile
            raise ParameterError(f"reference kind {c.kind!r} has no profile")
        return self.profile(t)
