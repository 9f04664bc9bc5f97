"""Closed-loop performance figures from recorded signals (pure numpy; no ROS).

The array functions take plain time and value arrays; :func:`bag_metrics`
applies them to a :class:`etv_bag.bag_reader.Bag`.

The one definition of every figure (used by ``etv-bag metrics``, the loop
figures, the benchmarks, ``etv-report`` and the README):

* tracking error ``e = y_d - y`` (reference minus angle);
* **settling band** of an edge: :func:`settling_band`, 2 % of the step or
  :data:`SETTLING_BAND_MIN` (1 mrad), whichever is larger (2 % of a 0.02 rad step
  is 0.4 mrad, the sensor's resolution: no angle could be shown inside it);
  settling time runs from the edge until the angle enters, and then stays in, the
  band around the new reference, within the segment up to the next edge or until the
  reference leaves the edge's value (a ramp or a sine that follows it) (``None`` if it
  never does);
* overshoot: the excursion beyond the new reference, in percent of the step;
* **steady-state window**: :func:`steady_window`, the last third
  (:data:`STEADY_FRACTION`) of a hold (segment between edges) of at least
  :data:`MIN_HOLD` (0.3 s); steady-state error is ``e`` over it (mean, max);
* **recovery band** after a perturbation: :data:`RECOVERY_BAND`, absolute,
  4 mrad (independent of the last step: a 2 % band of a pi/2 step would be 31 mrad).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from etv_core import contract

SETTLING_BAND_FRACTION = 0.02
"""Settling band as a fraction of the step."""
SETTLING_BAND_MIN = 1e-3
"""[rad] the smallest settling band (sensor resolution 0.4 mrad, noise 0.2 mrad)."""
RECOVERY_BAND = 4e-3
"""[rad] |e| within which the plate counts as recovered from a perturbation."""
STEADY_FRACTION = 1.0 / 3.0
"""The steady-state window is this last fraction of a hold."""
HELD = 1e-9
"""[rad] a reference within this of an edge's value still holds it (rounding of an
interpolated profile)."""
MIN_HOLD = 0.3
"""[s] holds shorter than this have no steady-state window."""


def settling_band(step: float, fraction: float = SETTLING_BAND_FRACTION) -> float:
    """Half-width [rad] of the settling band of an edge of size ``step``."""
    return max(fraction * abs(step), SETTLING_BAND_MIN)


def steady_window(a: int, b: int, period: float) -> slice | None:
    """Sample window of the steady state of the hold ``[a, b)`` (None if too short)."""
    if (b - a) * period < MIN_HOLD - 1e-9:
        return None
    return slice(b - max(1, int(round((b - a) * STEADY_FRACTION))), b)


class MetricsError(ValueError):
    """The signals cannot yield the requested figure (empty, mismatched, bad parameter)."""


@dataclass(frozen=True)
class EdgeResponse:
    """The angle's response to one reference edge."""

    time: float  # edge time [s]
    before: float  # reference before the edge [rad]
    after: float  # reference after the edge [rad]
    settling_time: float | None  # [s] after the edge; None: not settled before the next edge
    overshoot_pct: float  # [% of the step]
    steady_state_error: float  # mean y_d - y over the segment's last third [rad]
    band: float = SETTLING_BAND_MIN  # settling band half-width [rad]

    @property
    def step(self) -> float:
        return self.after - self.before


def _check(t: np.ndarray, *values: np.ndarray) -> None:
    if t.ndim != 1 or t.size == 0:
        raise MetricsError("empty time array")
    for v in values:
        if v.shape != t.shape:
            raise MetricsError(f"array of shape {v.shape} does not match time shape {t.shape}")


def hold(t_src, v_src, t_dst) -> np.ndarray:
    """Zero-order hold: the last ``v_src`` sample at or before each ``t_dst`` (else the first)."""
    t_src, v_src, t_dst = np.asarray(t_src), np.asarray(v_src), np.asarray(t_dst)
    if t_src.size == 0:
        raise MetricsError("cannot hold an empty signal")
    idx = np.searchsorted(t_src, t_dst, side="right") - 1
    return v_src[np.clip(idx, 0, t_src.size - 1)]


def find_edges(ref, min_step: float | None = None) -> np.ndarray:
    """Indices ``i`` where ``ref`` jumps by more than ``min_step`` from sample ``i-1`` to ``i``.

    The default threshold is 5 % of the reference's range, so ramps and sines
    sampled at the loop rate have no edges and square waves have one per flank.
    """
    ref = np.asarray(ref, dtype=float)
    if ref.size < 2:
        return np.empty(0, dtype=int)
    span = float(np.ptp(ref))
    threshold = 0.05 * span if min_step is None else float(min_step)
    if threshold <= 0.0 or span == 0.0:
        return np.empty(0, dtype=int)
    return np.flatnonzero(np.abs(np.diff(ref)) > threshold) + 1


def step_response(
    t, y, t_edge: float, before: float, after: float, band: float = SETTLING_BAND_FRACTION
) -> EdgeResponse:
    """Settling time, overshoot and steady-state error of ``y`` over one segment.

    ``t``/``y`` are the samples from the edge to the end of the segment; the band
    is :func:`settling_band` with ``band`` as the fraction of the step.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    _check(t, y)
    if not 0.0 < band < 1.0:
        raise MetricsError(f"band must be in (0, 1), got {band!r}")
    step = after - before
    if step == 0.0:
        raise MetricsError("a step response needs a non-zero step")
    half = settling_band(step, band)
    outside = np.abs(y - after) > half
    if not outside.any():
        settling = float(t[0] - t_edge)
    elif outside[-1]:
        settling = None
    else:
        settling = float(t[np.flatnonzero(outside)[-1] + 1] - t_edge)
    overshoot = max(0.0, float(np.max(np.sign(step) * (y - after)))) / abs(step) * 100.0
    tail = y[-max(1, int(round(y.size * STEADY_FRACTION))) :]
    return EdgeResponse(
        float(t_edge),
        float(before),
        float(after),
        settling,
        overshoot,
        float(np.mean(after - tail)),
        half,
    )


def edge_responses(
    t, y, ref, band: float = SETTLING_BAND_FRACTION, min_step: float | None = None, stops=()
) -> list[EdgeResponse]:
    """One :class:`EdgeResponse` per reference edge (``y`` and ``ref`` on the same ``t``).

    Each segment runs to the next edge, to the next time in ``stops`` (e.g. a
    perturbation) or to the first sample where the reference leaves the edge's value,
    whichever comes first.
    """
    t, y, ref = (np.asarray(a, dtype=float) for a in (t, y, ref))
    _check(t, y, ref)
    edges = find_edges(ref, min_step)
    ends = np.union1d(np.append(edges, t.size), np.searchsorted(t, np.asarray(stops, float)))
    out = []
    for i in edges:
        j = int(ends[np.searchsorted(ends, i, side="right")])
        moves = np.flatnonzero(np.abs(ref[i:j] - ref[i]) > HELD)
        j = i + int(moves[0]) if moves.size else j
        out.append(step_response(t[i:j], y[i:j], t[i], ref[i - 1], ref[i], band))
    return out


def integral_errors(t, e) -> tuple[float, float]:
    """``(IAE, ISE)``: trapezoidal integrals of ``|e|`` and ``e**2`` over ``t``."""
    t, e = np.asarray(t, dtype=float), np.asarray(e, dtype=float)
    _check(t, e)
    return float(np.trapezoid(np.abs(e), t)), float(np.trapezoid(e * e, t))


def error_stats(x_true, x_hat) -> dict:
    """RMS and maximum absolute value of ``x_hat - x_true`` over the samples that have an
    estimate: a NaN ``x_hat`` is none (the observer before its first measurement, or
    withholding its estimates), counted in ``without_estimate``; RMS and maximum are None
    when no sample has one."""
    x_hat, x_true = np.asarray(x_hat, dtype=float), np.asarray(x_true, dtype=float)
    if x_hat.size == 0:
        raise MetricsError("no samples to compare")
    has = ~np.isnan(x_hat)
    err = x_hat[has] - x_true[has]
    if err.size == 0:
        return {"rms": None, "max_abs": None, "without_estimate": int(x_hat.size)}
    return {
        "rms": float(np.sqrt(np.mean(err * err))),
        "max_abs": float(np.max(np.abs(err))),
        "without_estimate": int(x_hat.size - err.size),
    }


def detect_step(t, d, window: int = 20, k_sigma: float = 8.0) -> float | None:
    """Time of the first step in a noisy signal, or None.

    ``d`` is smoothed with a trailing ``window``-sample moving average; the
    step is reported at the last sample of the first window whose mean leaves
    the baseline (median of the first 10 %) by more than ``k_sigma`` robust
    standard deviations of that baseline: exactly at a clean step, a few
    samples after it in noise.
    """
    t, d = np.asarray(t, dtype=float), np.asarray(d, dtype=float)
    _check(t, d)
    window = max(1, min(int(window), d.size))
    smooth = np.convolve(d, np.ones(window) / window, mode="valid")
    base = smooth[: max(1, smooth.size // 10)]
    level = float(np.median(base))
    sigma = 1.4826 * float(np.median(np.abs(base - level)))
    threshold = max(k_sigma * sigma, 1e-9 * max(1.0, abs(level)))
    beyond = np.flatnonzero(np.abs(smooth - level) > threshold)
    if beyond.size == 0:
        return None
    return float(t[beyond[0] + window - 1])


def recovery(
    t, e, t_perturbation: float, band_abs: float = RECOVERY_BAND, t_end: float | None = None
) -> dict:
    """Peak ``|e|`` after ``t_perturbation`` and the time until ``|e|`` stays within ``band_abs``.

    Looks at ``[t_perturbation, t_end)``; ``recovery_time`` is None if ``|e|``
    is still outside the band at the end.
    """
    t, e = np.asarray(t, dtype=float), np.asarray(e, dtype=float)
    _check(t, e)
    if not band_abs > 0.0:
        raise MetricsError(f"recovery band must be > 0, got {band_abs!r}")
    end = np.inf if t_end is None else t_end
    seg = (t >= t_perturbation) & (t < end)
    if not seg.any():
        raise MetricsError(f"no samples after the perturbation at t = {t_perturbation} s")
    ts, es = t[seg], np.abs(e[seg])
    outside = es > band_abs
    if not outside.any():
        rec = 0.0
    elif outside[-1]:
        rec = None
    else:
        rec = float(ts[np.flatnonzero(outside)[-1] + 1] - t_perturbation)
    return {
        "time": float(t_perturbation),
        "band": float(band_abs),
        "peak_abs_error": float(np.max(es)),
        "recovery_time": rec,
    }


def period_stats(times_ns) -> dict | None:
    """Mean, standard deviation and maximum of the intervals between timestamps [s]."""
    times = np.asarray(times_ns, dtype=np.int64)
    if times.size < 2:
        return None
    dt = np.diff(times) * 1e-9
    return {
        "mean": float(np.mean(dt)),
        "std": float(np.std(dt)),
        "max": float(np.max(dt)),
        "min": float(np.min(dt)),
    }


# --- whole-bag figures ---

ANGLE_TOPICS = (contract.REFERENCE, contract.ANGLE)


TIME_BASES = ("auto", "index", "publish", "log")
WALL_BASES = ("publish", "log")
"""Time bases on the wall clock (realtime runs)."""


def time_base(bag, base: str = "auto") -> str:
    """``index`` (tick k at k/rate), ``publish`` (each message's publish_time: when its
    node sent it) or ``log`` (log_time: when the recorder received it). ``auto``: index
    when log_time is simulated (lockstep), else publish when every message has one (a
    starved recorder receives in bursts, which log_time would take for the loop's
    timing), else log."""
    if base not in TIME_BASES:
        raise MetricsError(f"time base must be one of {', '.join(TIME_BASES)}, got {base!r}")
    if base != "auto":
        return base
    if bag.custom_data.get("log_time_clock") == "ros_time_sim":
        return "index"
    stamped = all(
        d.count and int(d.publish_time.min()) > 0
        for d in bag.topics.values()
        if d.values is not None and d.count
    )
    return "publish" if stamped else "log"


def _stamps(d, base: str) -> np.ndarray:
    return d.publish_time if base == "publish" else d.log_time


def sample_period(log_time_ns) -> float | None:
    """Mean interval between samples [s] (robust to a recorder that stamps in batches)."""
    times = np.asarray(log_time_ns, dtype=np.int64)
    if times.size < 2 or times[-1] == times[0]:
        return None
    return float((times[-1] - times[0]) * 1e-9 / (times.size - 1))


def _period(bag) -> float:
    """The loop period: ``loop_rate_hz`` from custom_data if the run recorded it, else the
    angle's mean log-time interval, else the contract's."""
    try:
        return 1.0 / float(bag.custom_data["loop_rate_hz"])
    except (KeyError, ValueError, ZeroDivisionError):
        pass
    angle = bag.topics.get(contract.ANGLE)
    period = sample_period(angle.log_time) if angle is not None else None
    return period if period is not None else 1.0 / contract.LOOP_RATE_HZ


def aligned_signals(bag, base: str = "auto") -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Every Float64 topic on one time axis ``t`` [s], the measured angle's.

    ``index``: sample k of every topic is tick k, ``t = k * period`` (see
    :func:`_period`), truncated to the shortest topic. ``publish`` / ``log``: ``t`` is
    the angle's publish / log time from the first one of any topic; other topics are
    held (zero-order) onto it.
    """
    base = time_base(bag, base)
    series = {n: d for n, d in bag.topics.items() if d.values is not None and d.count}
    if contract.ANGLE not in series:
        raise MetricsError(f"bag has no samples on {contract.ANGLE}")
    if base == "index":
        n = min(d.count for d in series.values())
        t = np.arange(n) * _period(bag)
        return t, {name: d.values[:n] for name, d in series.items()}
    t0 = min(int(_stamps(d, base)[0]) for d in series.values())
    t = (_stamps(series[contract.ANGLE], base) - t0) * 1e-9
    return t, {
        name: hold((_stamps(d, base) - t0) * 1e-9, d.values, t) for name, d in series.items()
    }


def _message_figures(bag, base: str) -> dict:
    period = _period(bag)
    data = [bag.topics[n] for n in contract.DATA_TOPICS if n in bag.topics]
    most = max((d.count for d in data), default=0)
    out = {}
    for name, d in bag.topics.items():
        entry = {"type": d.type, "count": d.count}
        if name in contract.DATA_TOPICS and d.count == 0:
            entry.update(expected=None, missing=None, gaps=None, publish_period=None)
        elif name in contract.DATA_TOPICS:
            if base == "index":
                expected = most
            else:
                stamps = _stamps(d, base)
                span = (stamps[-1] - stamps[0]) * 1e-9 if d.count else 0.0
                expected = int(round(span / period)) + 1 if d.count else 0
            entry["expected"] = expected
            entry["missing"] = max(0, expected - d.count)
            gaps = np.diff(_stamps(d, base)) * 1e-9 if d.count > 1 else np.empty(0)
            entry["gaps"] = int(np.sum(gaps > 1.5 * period)) if base in WALL_BASES else None
            entry["publish_period"] = period_stats(d.publish_time)
        out[name] = entry
    return out


def _recorder_lost(bag) -> dict | None:
    try:
        return json.loads(bag.custom_data["lost_messages"])
    except (KeyError, ValueError):
        return None


def _diagnostics(bag) -> dict:
    diag = bag.topics.get(contract.DIAGNOSTICS)
    if diag is None or not diag.messages:
        return {}
    last = {}
    for msg in diag.messages:
        for status in msg.status:
            last[status.name] = {
                "level": int(status.level),
                "message": status.message,
                "values": {kv.key: kv.value for kv in status.values},
            }
    return last


def find_perturbation(
    bag, t, sig, given: float | None = None, base: str = "index"
) -> tuple[float | None, str]:
    """The perturbation time on ``t`` and where it came from: ``given``, ``recorded`` by
    ``etv-run`` in the bag's custom_data, or ``detected`` as a step in
    ``/etv/truth/disturbance`` (only for bags ``etv-run`` did not write).

    A recorded time is the plant's (its tick times the period); on a wall-clock base it
    becomes the time of the plant's angle sample of that tick, which a starved realtime
    plant reaches later than the wall clock does.
    """
    if given is not None:
        return given, "given"
    if "perturbation_time" in bag.custom_data:
        tp = float(bag.custom_data["perturbation_time"])
        if base in WALL_BASES:
            k = int(round(tp / _period(bag)))
            return (float(t[k]), "recorded") if k < t.size else (None, "after the run")
        return (tp, "recorded") if t.size and tp < t[-1] else (None, "after the run")
    if "scenario" not in bag.custom_data and contract.TRUTH_DISTURBANCE in sig:
        return detect_step(t, sig[contract.TRUTH_DISTURBANCE]), "detected"
    return None, "none"


def bag_metrics(
    bag,
    band: float = SETTLING_BAND_FRACTION,
    perturbation_time: float | None = None,
    base: str = "auto",
    min_step: float | None = None,
) -> dict:
    """Every figure of one bag, as a JSON-ready dict (``None`` where a topic is missing)."""
    base = time_base(bag, base)
    t, sig = aligned_signals(bag, base)
    # The plate's true angle where the plant recorded it (a simulation), else the sensor's.
    angle_topic = contract.TRUTH_ANGLE if contract.TRUTH_ANGLE in sig else contract.ANGLE
    y = sig[angle_topic]
    result = {
        "bag": str(bag.path),
        "complete": bag.complete,
        "time_base": base,
        "angle_topic": angle_topic,
        "duration_s": float(t[-1] - t[0]) if t.size else 0.0,
        "messages": _message_figures(bag, base),
        "lost_reported_by_recorder": _recorder_lost(bag),
        "tracking": None,
        "edges": [],
        "settling": None,
        "voltage": None,
        "observer": None,
        "perturbation": None,
        "loop_timing": None,
        "diagnostics": _diagnostics(bag),
    }
    ref = sig.get(contract.REFERENCE)
    tp, source = find_perturbation(bag, t, sig, perturbation_time, base)
    edges = []
    if ref is not None:
        e = ref - y
        iae, ise = integral_errors(t, e)
        result["tracking"] = {
            "iae": iae,
            "ise": ise,
            "rms_error": float(np.sqrt(np.mean(e * e))),
            "max_abs_error": float(np.max(np.abs(e))),
        }
        edges = edge_responses(t, y, ref, band, min_step, stops=() if tp is None else (tp,))
        result["edges"] = [dict(asdict(r), step=r.step) for r in edges]
        if edges:
            settled = [r.settling_time for r in edges if r.settling_time is not None]
            result["settling"] = {
                "band": band,
                "band_min": SETTLING_BAND_MIN,
                "edges": len(edges),
                "unsettled": len(edges) - len(settled),
                "mean_time": float(np.mean(settled)) if settled else None,
                "max_time": float(np.max(settled)) if settled else None,
                "max_overshoot_pct": float(max(r.overshoot_pct for r in edges)),
                "mean_abs_steady_state_error": float(
                    np.mean([abs(r.steady_state_error) for r in edges])
                ),
            }
        if tp is not None:
            later = [r.time for r in edges if r.time > tp]
            rec = recovery(t, e, tp, RECOVERY_BAND, later[0] if later else None)
            result["perturbation"] = dict(rec, source=source)
    volts = {}
    for key, topic in (("command", contract.VOLTAGE), ("applied", contract.TRUTH_VOLTAGE_APPLIED)):
        if topic in sig:
            volts[f"{key}_min"] = float(np.min(sig[topic]))
            volts[f"{key}_max"] = float(np.max(sig[topic]))
    result["voltage"] = volts or None
    obs = {}
    for key, est, truth in (
        ("angle", contract.ESTIMATE_ANGLE, contract.TRUTH_ANGLE),
        ("velocity", contract.ESTIMATE_VELOCITY, contract.TRUTH_VELOCITY),
    ):
        if est in sig and truth in sig:
            obs[key] = error_stats(sig[truth], sig[est])
    result["observer"] = obs or None
    pubs = {n: bag.topics[n].publish_time for n in contract.DATA_TOPICS if n in bag.topics}
    if pubs:
        wall = [int(p[-1] - p[0]) for p in pubs.values() if p.size > 1]
        timing: dict[str, Any] = {"wall_duration_s": max(wall) * 1e-9 if wall else 0.0}
        if base == "index" and wall and max(wall) > 0:
            timing["realtime_factor"] = result["duration_s"] / (max(wall) * 1e-9)
        angle = bag.topics[contract.ANGLE]
        timing["angle_publish_period"] = period_stats(angle.publish_time)
        if base in WALL_BASES and bag.custom_data.get("log_time_clock", "system") == "system":
            lat = (angle.log_time - angle.publish_time) * 1e-9
            timing["angle_latency_mean_s"] = float(np.mean(lat))
            timing["angle_latency_max_s"] = float(np.max(lat))
        result["loop_timing"] = timing
    return result
