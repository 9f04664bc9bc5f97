"""The closed-loop figures issue 4 asks for, from per-tick signals (pure numpy).

For each reference edge: settling time into a 2 % band (of the step), the
physical floor for that move (one-switch bang-bang at the supply,
:func:`etv_plant.min_time.min_move_time`), their ratio, and the overshoot;
the steady-state error (max ``|y_d - theta|`` over the last 20 % of each
segment of at least 0.5 s); recovery after the perturbation into 2 % of its amplitude; the
voltage range; the observer error. Signals are the truth angle, so sensor
noise is not counted as tracking error.
"""

from __future__ import annotations

import numpy as np

from etv_bringup.metrics import edge_responses, find_edges, recovery
from etv_core import contract
from etv_core.parameters import PhysicalParams
from etv_plant.min_time import min_move_time

MIN_STEADY_SEGMENT = 0.5
"""[s] segments shorter than this (e.g. a run that ends just after the perturbation)
have no steady state and are left out of the steady-state figure."""


def loop_figures(
    signals: dict,
    params: PhysicalParams,
    period: float,
    perturbation: tuple[float, float] | None = None,
    band: float = 0.02,
    floors: dict | None = None,
    band_abs: float = 0.0,
) -> dict:
    """Figures of one run; ``perturbation = (time, amplitude)`` or None. Settling band:
    ``band`` of each step or ``band_abs`` [rad], whichever is larger.

    ``floors`` caches the bang-bang floor per ``(before, after)`` edge across runs of
    the same ``params`` (it costs more than the run); filled in as they are computed.
    """
    ref = np.asarray(signals[contract.REFERENCE])
    theta = np.asarray(signals[contract.TRUTH_ANGLE])
    t = np.arange(ref.size) * period
    stops = () if perturbation is None else (perturbation[0],)
    floors = {} if floors is None else floors
    edges = []
    for r in edge_responses(t, theta, ref, band, stops=stops, band_abs=band_abs):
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
        bounds = np.union1d(bounds, [np.searchsorted(t, perturbation[0])])
    steady = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        tail = slice(a + int(0.8 * (b - a)), b)
        if (b - a) * period >= MIN_STEADY_SEGMENT:
            steady.append(float(np.max(np.abs(ref[tail] - theta[tail]))))
    out = {
        "edges": edges,
        "max_ratio": max((e["ratio"] for e in edges if e["ratio"] is not None), default=None),
        "unsettled": sum(e["ratio"] is None for e in edges),
        "max_overshoot_pct": max((e["overshoot_pct"] for e in edges), default=0.0),
        "steady_state_error_max": max(steady, default=None),
        "voltage_min": float(np.min(signals[contract.VOLTAGE])),
        "voltage_max": float(np.max(signals[contract.VOLTAGE])),
        "recovery": None,
    }
    for key, est, truth in (
        ("observer_angle", contract.ESTIMATE_ANGLE, contract.TRUTH_ANGLE),
        ("observer_velocity", contract.ESTIMATE_VELOCITY, contract.TRUTH_VELOCITY),
    ):
        err = np.asarray(signals[est]) - np.asarray(signals[truth])
        out[key + "_rms"] = float(np.sqrt(np.mean(err**2)))
        out[key + "_max"] = float(np.max(np.abs(err)))
    if perturbation is not None and perturbation[0] < t[-1]:
        later = t[find_edges(ref)]
        later = later[later > perturbation[0]]
        rec = recovery(
            t,
            ref - theta,
            perturbation[0],
            band * abs(perturbation[1]),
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
    lines += [
        f"  steady-state |error| max      {fig['steady_state_error_max']:.3g} rad",
        f"  perturbation recovery (2 %)   {recovered}",
        f"  voltage range                 [{fig['voltage_min']:.2f}, {fig['voltage_max']:.2f}] V",
        f"  observer angle error          RMS {fig['observer_angle_rms']:.3g}, "
        f"max {fig['observer_angle_max']:.3g} rad",
        f"  observer velocity error       RMS {fig['observer_velocity_rms']:.3g}, "
        f"max {fig['observer_velocity_max']:.3g} rad/s",
    ]
    return "\n".join(lines)
