"""PNG figures of a run, after the paper's figures 3-8 (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from etv_bringup.metrics import aligned_signals, find_perturbation
from etv_core import contract

_LABELS = {
    contract.REFERENCE: r"reference $y_d$",
    contract.ANGLE: r"measured angle $y$",
    contract.TRUTH_ANGLE: r"true angle $\theta$",
    contract.ESTIMATE_ANGLE: r"estimate $\hat{\theta}$",
    contract.VOLTAGE: r"command $u$",
    contract.TRUTH_VOLTAGE_APPLIED: "applied (after saturation)",
    contract.TRUTH_VELOCITY: r"true velocity $\omega$",
    contract.ESTIMATE_VELOCITY: r"estimate $\hat{\omega}$",
    contract.TRUTH_DISTURBANCE: r"unknown input $d(t)$",
}


def _figure(title: str, ylabel: str):
    fig, ax = plt.subplots(figsize=(8, 4), dpi=100)
    ax.set_title(title)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _lines(ax, t, sig, topics, styles=None) -> bool:
    drawn = False
    for topic in topics:
        if topic in sig:
            style = (styles or {}).get(topic, {})
            ax.plot(t, sig[topic], label=_LABELS.get(topic, topic), lw=1.0, **style)
            drawn = True
    if drawn:
        ax.legend(loc="best", fontsize="small")
    else:
        ax.text(0.5, 0.5, "no data recorded", ha="center", va="center", transform=ax.transAxes)
    return drawn


def plot_bag(
    bag, out_dir, base: str = "auto", perturbation_time: float | None = None, label: str = ""
) -> list[Path]:
    """Write fig3..fig8 PNGs of ``bag`` into ``out_dir``; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t, sig = aligned_signals(bag, base)
    suffix = f" ({label})" if label else ""
    ref_style = {contract.REFERENCE: {"ls": "--", "color": "k"}}
    paths = []

    fig, ax = _figure("Fig. 3: unknown input (noise)" + suffix, "d(t) [-]")
    _lines(ax, t, sig, [contract.TRUTH_DISTURBANCE])
    paths.append(_save(fig, out / "fig3_noise.png"))

    fig, ax = _figure("Fig. 4: throttle plate angle" + suffix, "angle [rad]")
    _lines(
        ax,
        t,
        sig,
        [contract.REFERENCE, contract.ANGLE, contract.TRUTH_ANGLE, contract.ESTIMATE_ANGLE],
        ref_style,
    )
    paths.append(_save(fig, out / "fig4_angle.png"))

    fig, ax = _figure(r"Fig. 5: tracking error $e = y_d - y$" + suffix, "error [rad]")
    if contract.REFERENCE in sig:
        ax.plot(t, sig[contract.REFERENCE] - sig[contract.ANGLE], lw=1.0, label="e")
        ax.legend(loc="best", fontsize="small")
    else:
        _lines(ax, t, sig, [])
    paths.append(_save(fig, out / "fig5_tracking_error.png"))

    fig, ax = _figure("Fig. 6: control voltage" + suffix, "voltage [V]")
    _lines(ax, t, sig, [contract.VOLTAGE, contract.TRUTH_VOLTAGE_APPLIED])
    paths.append(_save(fig, out / "fig6_voltage.png"))

    fig, ax = _figure("Fig. 7: plate angular velocity" + suffix, "velocity [rad/s]")
    _lines(ax, t, sig, [contract.TRUTH_VELOCITY, contract.ESTIMATE_VELOCITY])
    paths.append(_save(fig, out / "fig7_velocity.png"))

    tp, _ = find_perturbation(bag, t, sig, perturbation_time)
    fig, ax = _figure("Fig. 8: response to the step perturbation" + suffix, "angle [rad]")
    _lines(ax, t, sig, [contract.REFERENCE, contract.ANGLE, contract.TRUTH_ANGLE], ref_style)
    if tp is not None:
        ax.axvline(tp, color="r", lw=0.8, ls=":", label=f"perturbation, t = {tp:.3f} s")
        ax.set_xlim(tp - 0.05, tp + 0.25)  # zoom on the knock and the recovery
        window = (t >= tp - 0.05) & (t <= tp + 0.25)
        if window.any() and contract.TRUTH_ANGLE in sig:
            seg = sig[contract.TRUTH_ANGLE][window]
            pad = 0.1 * (np.ptp(seg) or 0.01)
            ax.set_ylim(seg.min() - pad, seg.max() + pad)
        ax.legend(loc="best", fontsize="small")
    else:
        ax.set_title(ax.get_title() + " - no perturbation found")
    paths.append(_save(fig, out / "fig8_perturbation.png"))
    return paths


def plot_compare(bags: list, labels: list[str], out_dir, base: str = "auto") -> list[Path]:
    """Overlay angle, tracking error and voltage of several bags; return the PNG paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = [aligned_signals(bag, base) for bag in bags]
    panels = [
        ("angle vs reference", "angle [rad]", "compare_angle.png", lambda sig: sig[contract.ANGLE]),
        (
            r"tracking error $e = y_d - y$",
            "error [rad]",
            "compare_tracking_error.png",
            lambda sig: (
                sig[contract.REFERENCE] - sig[contract.ANGLE] if contract.REFERENCE in sig else None
            ),
        ),
        (
            "control voltage",
            "voltage [V]",
            "compare_voltage.png",
            lambda sig: sig.get(contract.VOLTAGE),
        ),
    ]
    paths = []
    for title, ylabel, name, pick in panels:
        fig, ax = _figure(title, ylabel)
        for (t, sig), label in zip(runs, labels):
            values = pick(sig)
            if values is not None:
                ax.plot(t, values, lw=1.0, label=label)
        if name == "compare_angle.png":
            t, sig = runs[0]
            if contract.REFERENCE in sig:
                ax.plot(t, sig[contract.REFERENCE], "k--", lw=0.8, label=f"reference ({labels[0]})")
        if ax.lines:
            ax.legend(loc="best", fontsize="small")
        paths.append(_save(fig, out / name))
    return paths
