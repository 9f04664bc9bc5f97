"""The closed-loop figures issue 4 asks for, from per-tick signals (pure numpy).

For each reference edge: settling time into the settling band, the physical
floor for that move (one-switch bang-bang at the supply,
:func:`etv_plant.min_time.min_move_time`), their ratio, and the overshoot;
the steady-state error (mean and max ``|y_d - theta|`` over the steady-state
window of every hold); recovery after the perturbation into the absolute
recovery band; the voltage range; the observer error. Every band and window is
defined once, in :mod:`etv_bringup.metrics`. Signals are the truth angle, so
sensor noise is not counted as tracking error.
"""

from __future__ import annotations

import numpy as np

from etv_bringup.metrics import (
    RECOVERY_BAND,
    SETTLING_BAND_FRACTION,
    edge_responses,
    find_edges,
    recovery,
    steady_window,
)
from etv_core import contract
from etv_core.parameters import PhysicalParams
from etv_plant.min_time import min_move_time


def loop_figures(
    signals: dict,
    params: PhysicalParams,
    period: float,
    perturbation: float | None = None,
    band: float = SETTLING_BAND_FRACTION,
    floors: dict | None = None,
) -> dict:
    """Figures of one run; ``perturbation`` is its time [s] or None.

    ``floors`` caches the bang-bang floor per ``(before, after)`` edge across runs of
    the same ``params`` (it costs more than the run); filled in as they are computed.
    """
    ref = np.asarray(signals[contract.REFERENCE])
    theta = np.asarray(signals[contract.TRUTH_ANGLE])
    t = np.arange(ref.size) * period
    stops = () if perturbation is None else (perturbation,)
    floors = {} if floors is None else floors
    edges = []
    for r in edge_responses(t, theta, ref, band, stops=stops):
        key = (r.before, r.after)
        if key not in floors:
            floors[key] = min_move_time(params, r.before, r.after)
        floor = floors[key]
        ratio = None if r.settling_time is None else r.settling_time / floor
        edges.append(
            {
                "time": r.time,
                "before": r.before,
                "after": r.after,
                "settling_time": r.settling_time,
                "floor": floor,
                "ratio": ratio,
                "overshoot_pct": r.overshoot_pct,
            }
        )
    bounds = np.concatenate([[0], find_edges(ref), [ref.size]])
    if perturbation is not None:
        bounds = np.union1d(bounds, [np.searchsorted(t, perturbation)])
    steady = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        window = steady_window(int(a), int(b), period)
        if window is not None:
            steady.append(np.abs(ref[window] - theta[window]))
    out = {
        "edges": edges,
        "max_ratio": max((e["ratio"] for e in edges if e["ratio"] is not None), default=None),
        "unsettled": sum(e["ratio"] is None for e in edges),
        "max_overshoot_pct": max((e["overshoot_pct"] for e in edges), default=0.0),
        "steady_state_error_mean": float(np.mean(np.concatenate(steady))) if steady else None,
        "steady_state_error_max": float(max(np.max(w) for w in steady)) if steady else None,
        "voltage_min": float(np.min(signals[contract.VOLTAGE])),
        "voltage_max": float(np.max(signals[contract.VOLTAGE])),
        "recovery": None,
    }
    for name, est, truth in (
        ("observer_angle", contract.ESTIMATE_ANGLE, contract.TRUTH_ANGLE),
        ("observer_velocity", contract.ESTIMATE_VELOCITY, contract.TRUTH_VELOCITY),
    ):
        err = np.asarray(signals[est]) - np.asarray(signals[truth])
        out[name + "_rms"] = float(np.sqrt(np.mean(err**2)))
        out[name + "_max"] = float(np.max(np.abs(err)))
    if perturbation is not None and perturbation < t[-1]:
        later = t[find_edges(ref)]
        later = later[later > perturbation]
        rec = recovery(
            t,
            ref - theta,
            perturbation,
            RECOVERY_BAND,
            float(later[0]) if later.size else None,
        )
        out["recovery"] = rec
    return out


def format_figures(fig: dict) -> str:
    """A short human-readable table of :func:`loop_figures`."""
    lines = ["  edge [s]  move [rad]        settling [ms]  floor [ms]  ratio  overshoot [%]"]
    for e in fig["edges"]:
        st = "-" if e["settling_time"] is None else f"{1e3 * e['settling_time']:.1f}"
        ratio = "-" if e["ratio"] is None else f"{e['ratio']:.3f}"
        lines.append(
            f"  {e['time']:7.3f}  {e['before']:5.3f} -> {e['after']:5.3f}  {st:>13}"
            f"  {1e3 * e['floor']:10.1f}  {ratio:>5}  {e['overshoot_pct']:13.3f}"
        )
    rec = fig["recovery"]
    if rec is None:
        recovered = "-"
    else:
        when = (
            "not recovered"
            if rec["recovery_time"] is None
            else f"{1e3 * rec['recovery_time']:.1f} ms"
        )
        recovered = f"{when} (band {rec['band']:.3g} rad, peak {rec['peak_abs_error']:.3g} rad)"
    mean, peak = fig["steady_state_error_mean"], fig["steady_state_error_max"]
    steady = "-" if peak is None else f"mean {mean:.3g}, max {peak:.3g} rad"
    lines += [
        f"  steady-state |error|          {steady}",
        f"  perturbation recovery         {recovered}",
        f"  voltage range                 [{fig['voltage_min']:.2f}, {fig['voltage_max']:.2f}] V",
        f"  observer angle error          RMS {fig['observer_angle_rms']:.3g}, "
        f"max {fig['observer_angle_max']:.3g} rad",
        f"  observer velocity error       RMS {fig['observer_velocity_rms']:.3g}, "
        f"max {fig['observer_velocity_max']:.3g} rad/s",
    ]
    return "\n".join(lines)
