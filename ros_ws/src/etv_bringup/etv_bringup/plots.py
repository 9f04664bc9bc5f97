"""PNG figures of a run (after the paper's figures 3-8, and the observer error) and overlays.

Every figure names the run (bag directory), the controller and the scenario in
its title; traces are drawn so none hides another (truth wide and pale
underneath, measured thin, estimates dotted or dashed on top, the reference
dashed black); the settling band and each edge's settling instant come from
:mod:`etv_bringup.metrics`, the supply limits from the run's parameter set.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from etv_bringup.metrics import aligned_signals, bag_metrics, settling_band
from etv_core import contract

_STYLES = {  # zorder: what is drawn on top of what
    contract.REFERENCE: dict(color="k", ls="--", lw=1.0, zorder=5, label=r"reference $y_d$"),
    contract.ANGLE: dict(color="0.45", lw=0.6, zorder=3, label=r"measured $y$ (sensor)"),
    contract.TRUTH_ANGLE: dict(color="C0", lw=3.0, alpha=0.45, zorder=2, label=r"truth $\theta$"),
    contract.ESTIMATE_ANGLE: dict(
        color="C1", ls=":", lw=1.6, zorder=4, label=r"estimate $\hat\theta$ (observer)"
    ),
    contract.VOLTAGE: dict(
        color="C0", lw=3.0, alpha=0.45, zorder=2, label=r"command $u$ (controller)"
    ),
    contract.TRUTH_VOLTAGE_APPLIED: dict(
        color="C3", ls="--", lw=1.0, zorder=3, label="truth: applied (after supply saturation)"
    ),
    contract.TRUTH_VELOCITY: dict(
        color="C0", lw=3.0, alpha=0.45, zorder=2, label=r"truth $\omega$"
    ),
    contract.ESTIMATE_VELOCITY: dict(
        color="C1", ls="--", lw=1.0, zorder=3, label=r"estimate $\hat\omega$ (observer)"
    ),
    contract.TRUTH_DISTURBANCE: dict(color="C0", lw=0.6, zorder=2, label=r"truth $d(t)$"),
}
_BAND = dict(color="C2", alpha=0.25, lw=0, zorder=0)
_SETTLED = dict(color="C2", ls="-.", lw=0.9, zorder=1)
_RUN_STYLES = [
    dict(color="C0", lw=2.6, alpha=0.55, zorder=2),
    dict(color="C3", ls="--", lw=1.1, zorder=3),
    dict(color="C2", ls="-.", lw=1.0, zorder=4),
    dict(color="C4", ls=":", lw=1.2, zorder=5),
]
SYMLOG_LINTHRESH = 1e-4
"""[rad] the tracking error axis is linear within +-this, logarithmic beyond."""


def run_id(bag) -> str:
    """The run's name: its bag directory."""
    path = Path(bag.path)
    return path.parent.name if path.is_file() else path.name


def run_line(bag) -> str:
    """``run <id> | controller <c> | scenario <s>`` from the bag's custom_data."""
    from etv_controller.strategies import CLI_NAMES

    custom = bag.custom_data
    strategy = custom.get("controller")
    names = {v: k for k, v in CLI_NAMES.items()}
    controller = names.get(strategy, strategy) if strategy else "none recorded"
    scenario = custom.get("scenario", "none recorded")
    return f"run {run_id(bag)} | controller {controller} | scenario {scenario}"


def supply_voltage(bag) -> float | None:
    """The supply voltage [V] of the run's parameter set, or None if it is unknown."""
    from etv_core.errors import ParameterError
    from etv_core.parameters import as_parameter_set

    name = bag.custom_data.get("params")
    if not name:
        return None
    try:
        return float(as_parameter_set(name).v_supply)
    except (ParameterError, OSError, ValueError, AttributeError):
        return None


def _axes(rows: int, title: str, info: str, height: float = 4.2):
    fig, axes = plt.subplots(rows, 1, figsize=(9, height * rows**0.8), dpi=100, squeeze=False)
    axes = list(axes[:, 0])
    axes[0].set_title(f"{title}\n{info}", fontsize=10)
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    return fig, axes


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _lines(ax, t, sig, topics, sel=slice(None)) -> None:
    drawn = False
    for topic in topics:
        if topic in sig:
            ax.plot(t[sel], sig[topic][sel], **_STYLES[topic])
            drawn = True
    if not drawn:
        ax.text(0.5, 0.5, "no data recorded", ha="center", va="center", transform=ax.transAxes)


def _legend(ax, **kw) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc=kw.pop("loc", "best"), fontsize="small", **kw)


def _segments(m: dict, t_end: float) -> list[tuple[dict, float, float]]:
    """``(edge, segment end, band half-width)`` per edge of the metrics dict ``m``."""
    tp = m["perturbation"]["time"] if m["perturbation"] else np.inf
    band = m["settling"]["band"] if m["settling"] else 0.02
    ends = [e["time"] for e in m["edges"]][1:] + [t_end]
    return [
        (e, min(end, tp) if e["time"] < tp else end, settling_band(e["step"], band))
        for e, end in zip(m["edges"], ends)
    ]


def _mark_settling(ax, segs, around_reference: bool, shade: bool = True) -> None:
    """Shade each edge's settling band (around the new reference, or around 0 for an
    error) until the segment's end and mark the instant it settled for good."""
    labelled = set()

    def once(key: str, text: str) -> str | None:  # one legend entry per kind of mark
        first = key not in labelled
        labelled.add(key)
        return text if first else None

    for e, end, hw in segs:
        centre = e["after"] if around_reference else 0.0
        if shade:
            ax.fill_between(
                [e["time"], end],
                centre - hw,
                centre + hw,
                label=once(
                    "band", f"settling band (±{hw:.3g} rad after a {abs(e['step']):.3g} rad step)"
                ),
                **_BAND,
            )
        if e["settling_time"] is not None:
            ax.axvline(
                e["time"] + e["settling_time"],
                label=once("settled", "settled (in the band from here on)"),
                **_SETTLED,
            )


def _zoom_edge(segs) -> tuple[dict, float, float] | None:
    """The segment whose edge took longest to settle (an unsettled one first)."""
    if not segs:
        return None
    return max(
        segs, key=lambda s: np.inf if s[0]["settling_time"] is None else s[0]["settling_time"]
    )


def plot_bag(
    bag,
    out_dir,
    base: str = "auto",
    perturbation_time: float | None = None,
    label: str = "",
    band: float = 0.02,
) -> list[Path]:
    """Write fig3..fig9 PNGs of ``bag`` into ``out_dir``; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t, sig = aligned_signals(bag, base)
    m = bag_metrics(bag, band=band, perturbation_time=perturbation_time, base=base)
    info = run_line(bag) + (f" ({label})" if label else "")
    segs = _segments(m, float(t[-1]))
    truth = m["angle_topic"]
    paths = [
        _fig_disturbance(t, sig, bag, info, out),
        _fig_angle(t, sig, segs, info, out),
        _fig_error(t, sig, m, segs, truth, info, out),
        _fig_voltage(t, sig, supply_voltage(bag), info, out),
    ]
    fig, (ax,) = _axes(1, "Fig. 7: plate angular velocity", info)
    ax.set_ylabel("velocity [rad/s]")
    _lines(ax, t, sig, [contract.TRUTH_VELOCITY, contract.ESTIMATE_VELOCITY])
    _legend(ax)
    paths.append(_save(fig, out / "fig7_velocity.png"))
    paths.append(_fig_perturbation(t, sig, m, info, out))
    paths.append(_fig_observer(t, sig, m, info, out))
    return paths


def _fig_disturbance(t, sig, bag, info, out) -> Path:
    try:
        d1, d2 = (float(v) for v in bag.custom_data.get("d_direction", "").split(","))
    except ValueError:
        d1 = d2 = 0.0
    title = "Fig. 3: unknown input d(t) (white noise, held per tick)"
    fig, (ax,) = _axes(1, title + (f", enters as D d, D = [{d1:g}; {d2:g}]" if d1 else ""), info)
    ax.set_ylabel("d(t) [1] (dimensionless)")
    _lines(ax, t, sig, [contract.TRUTH_DISTURBANCE])
    if d1:
        sec = ax.secondary_yaxis("right", functions=(lambda d: d * d1, lambda v: v / d1))
        sec.set_ylabel(r"$D_1 d$ [rad/s] (angle-rate input)")
    _legend(ax, loc="upper left")
    return _save(fig, out / "fig3_noise.png")


def _fig_angle(t, sig, segs, info, out) -> Path:
    order = [contract.REFERENCE, contract.ANGLE, contract.TRUTH_ANGLE, contract.ESTIMATE_ANGLE]
    fig, (ax, zoom) = _axes(2, "Fig. 4: throttle plate angle", info)
    for a in (ax, zoom):
        a.set_ylabel("angle [rad]")
        _lines(a, t, sig, order)
        _mark_settling(a, segs, True)
    slowest = _zoom_edge(segs)
    if slowest is None:
        zoom.set_title("no reference edge to zoom on", fontsize=9)
    else:
        edge, _, hw = slowest
        ts = edge["settling_time"]
        span = max(0.1, 2.0 * ts) if ts is not None else 0.3
        zoom.set_xlim(edge["time"], edge["time"] + span)
        zoom.set_ylim(edge["after"] - 4 * hw, edge["after"] + 4 * hw)
        settled = "not settled" if ts is None else f"settled after {1e3 * ts:.1f} ms"
        zoom.set_title(
            f"zoom on the arrival after the slowest edge (t = {edge['time']:.3f} s, "
            f"{edge['before']:.3f} -> {edge['after']:.3f} rad): {settled}",
            fontsize=9,
        )
    _legend(ax, loc="center right", ncol=2)
    return _save(fig, out / "fig4_angle.png")


def _fig_error(t, sig, m, segs, truth, info, out) -> Path:
    fig, (ax, zoom) = _axes(
        2, r"Fig. 5: tracking error $e = y_d - \theta$ (and $y_d - y$ of the sensor)", info
    )
    if contract.REFERENCE not in sig:
        _lines(ax, t, sig, [])
        return _save(fig, out / "fig5_tracking_error.png")
    e = sig[contract.REFERENCE] - sig[truth]
    named = "truth" if truth == contract.TRUTH_ANGLE else "measured"
    for a in (ax, zoom):
        if truth != contract.ANGLE:
            a.plot(
                t,
                sig[contract.REFERENCE] - sig[contract.ANGLE],
                color="0.7",
                lw=0.4,
                zorder=2,
                label=r"measured $y_d - y$ (sensor noise, quantisation)",
            )
        a.plot(t, e, color="C0", lw=1.1, zorder=3, label=rf"{named} $y_d - \theta$")
    _mark_settling(ax, segs, False)
    _mark_settling(zoom, segs, False, shade=False)
    ax.set_yscale("symlog", linthresh=SYMLOG_LINTHRESH)
    ax.set_ylabel(f"error [rad] (symlog, linear within ±{SYMLOG_LINTHRESH:g})")
    # the zoom's limits: the error over the second half of each settled segment
    steady = np.zeros(t.size, dtype=bool)
    for edge, end, _ in segs:
        if edge["settling_time"] is not None:
            start = max(edge["time"] + edge["settling_time"], (edge["time"] + end) / 2)
            steady |= (t >= start) & (t < end)
    limit = 1.5 * float(np.max(np.abs(e[steady]))) if steady.any() else 1e-3
    limit = max(limit, SYMLOG_LINTHRESH)
    zoom.set_ylim(-limit, limit)
    zoom.set_ylabel("error [rad] (zoom on the steady state)")
    sse = m["settling"]["mean_abs_steady_state_error"] if m["settling"] else None
    if sse is not None:
        zoom.set_title(
            f"zoom: steady-state |e| mean {sse:.2e} rad (last 10 % of each segment); "
            "dash-dot: settling instants",
            fontsize=9,
        )
    _legend(ax, loc="upper right", ncol=2)
    return _save(fig, out / "fig5_tracking_error.png")


def _fig_voltage(t, sig, v_supply, info, out) -> Path:
    fig, (ax,) = _axes(1, "Fig. 6: armature voltage", info)
    ax.set_ylabel("voltage [V]")
    _lines(ax, t, sig, [contract.VOLTAGE, contract.TRUTH_VOLTAGE_APPLIED])
    if v_supply is not None:
        for i, v in enumerate((v_supply, -v_supply)):
            ax.axhline(
                v,
                color="C4",
                ls=(0, (6, 3)),
                lw=1.2,
                zorder=1,
                label=f"supply limits ±{v_supply:g} V" if i == 0 else None,
            )
    else:
        ax.set_title(ax.get_title() + " (supply voltage unknown)", fontsize=10)
    _legend(ax, loc="upper right")
    return _save(fig, out / "fig6_voltage.png")


def _fig_perturbation(t, sig, m, info, out) -> Path:
    fig, (ax,) = _axes(1, "Fig. 8: response to the step perturbation", info)
    ax.set_ylabel("angle [rad]")
    rec = m["perturbation"]
    if rec is None:
        _lines(ax, t, sig, [contract.REFERENCE, contract.ANGLE, contract.TRUTH_ANGLE])
        ax.set_title(ax.get_title().replace("\n", " - no perturbation found\n"), fontsize=10)
        _legend(ax)
        return _save(fig, out / "fig8_perturbation.png")
    tp = rec["time"]
    window = (t >= tp - 0.05) & (t <= tp + 0.25)
    order = [contract.REFERENCE, contract.ANGLE, contract.TRUTH_ANGLE, contract.ESTIMATE_ANGLE]
    _lines(ax, t, sig, order, window)
    ax.axvline(tp, color="r", lw=0.8, ls=":", label=f"perturbation, t = {tp:.3f} s")
    if contract.REFERENCE in sig and window.any():
        ref = sig[contract.REFERENCE][window]
        ax.fill_between(
            t[window],
            ref - rec["band"],
            ref + rec["band"],
            label=f"recovery band ±{rec['band']:.3g} rad",
            **_BAND,
        )
    if rec["recovery_time"] is not None:
        ax.axvline(
            tp + rec["recovery_time"],
            label=f"recovered after {1e3 * rec['recovery_time']:.1f} ms",
            **_SETTLED,
        )
    ax.set_xlim(tp - 0.05, tp + 0.25)
    if window.any() and m["angle_topic"] in sig:
        seg = sig[m["angle_topic"]][window]
        pad = 0.1 * (np.ptp(seg) or 0.01)
        ax.set_ylim(seg.min() - pad, seg.max() + pad)
    _legend(ax, loc="lower right")
    return _save(fig, out / "fig8_perturbation.png")


def _fig_observer(t, sig, m, info, out) -> Path:
    fig, axes = _axes(2, "Fig. 9: observer error (estimate - truth)", info)
    pairs = (
        ("angle", contract.ESTIMATE_ANGLE, contract.TRUTH_ANGLE, r"$\hat\theta - \theta$", "rad"),
        (
            "velocity",
            contract.ESTIMATE_VELOCITY,
            contract.TRUTH_VELOCITY,
            r"$\hat\omega - \omega$",
            "rad/s",
        ),
    )
    for ax, (key, est, truth, name, unit) in zip(axes, pairs):
        ax.set_ylabel(f"{key} error [{unit}]")
        if est not in sig or truth not in sig:
            ax.text(
                0.5,
                0.5,
                f"no {est} or {truth} recorded",
                ha="center",
                va="center",
                transform=ax.transAxes,
            )
            continue
        stats = (m["observer"] or {}).get(key, {})
        rms, peak = (stats.get(k) for k in ("rms", "max_abs"))  # None: no estimate at all
        ax.plot(
            t,
            sig[est] - sig[truth],
            color="C1",
            lw=0.8,
            label=f"{name}: RMS {float('nan') if rms is None else rms:.2g}, "
            f"max |.| {float('nan') if peak is None else peak:.2g} {unit}",
        )
        ax.axhline(0.0, color="k", lw=0.6)
        _legend(ax, loc="upper right")
    return _save(fig, out / "fig9_observer_error.png")


def plot_compare(bags: list, labels: list[str], out_dir, base: str = "auto") -> list[Path]:
    """Overlay angle, tracking error and voltage of several bags; return the PNG paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = [aligned_signals(bag, base) for bag in bags]
    info = "\n".join(f"{label}: {run_line(bag)}" for bag, label in zip(bags, labels))
    styles = [_RUN_STYLES[i % len(_RUN_STYLES)] for i in range(len(bags))]

    def angle(sig):
        return sig.get(contract.TRUTH_ANGLE, sig[contract.ANGLE])

    def error(sig):
        return sig[contract.REFERENCE] - angle(sig) if contract.REFERENCE in sig else None

    panels = [
        ("angle vs reference (truth where recorded)", "angle [rad]", "compare_angle.png", angle),
        (
            r"tracking error $e = y_d - \theta$",
            "error [rad] (symlog)",
            "compare_tracking_error.png",
            error,
        ),
        (
            "armature voltage command",
            "voltage [V]",
            "compare_voltage.png",
            lambda sig: sig.get(contract.VOLTAGE),
        ),
    ]
    paths = []
    for title, ylabel, name, pick in panels:
        fig, (ax,) = _axes(1, f"Overlay: {title}", info, height=4.2 + 0.2 * len(bags))
        ax.set_ylabel(ylabel)
        for (t, sig), label, style in zip(runs, labels, styles):
            values = pick(sig)
            if values is not None:
                ax.plot(t, values, label=label, **style)
        if name == "compare_angle.png":
            t, sig = runs[0]
            if contract.REFERENCE in sig:
                ax.plot(
                    t,
                    sig[contract.REFERENCE],
                    "k:",
                    lw=0.9,
                    zorder=6,
                    label=f"reference ({labels[0]})",
                )
        if name == "compare_tracking_error.png":
            ax.set_yscale("symlog", linthresh=SYMLOG_LINTHRESH)
        if name == "compare_voltage.png":
            supplies = {v for v in (supply_voltage(b) for b in bags) if v is not None}
            for v in supplies:
                ax.axhline(
                    v, color="C4", ls=(0, (6, 3)), lw=1.2, zorder=1, label=f"supply limits ±{v:g} V"
                )
                ax.axhline(-v, color="C4", ls=(0, (6, 3)), lw=1.2, zorder=1)
        _legend(ax, loc="upper right")
        paths.append(_save(fig, out / name))
    return paths
