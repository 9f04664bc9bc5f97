"""The report's overlay figures of every strategy (``docs/figures/``)."""

from __future__ import annotations

from pathlib import Path

from etv_bringup.report_claims import LABELS, OWN_OBSERVER
from etv_bringup.report_measure import Measured
from etv_core import contract


def write_figures(ms: dict[str, Measured], fig_dir: Path) -> list[Path]:
    """Overlay figures of every strategy (the three of ``plots.plot_compare`` and four more)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from etv_bag.bag_reader import read_bag
    from etv_bringup.metrics import aligned_signals
    from etv_bringup.plots import plot_compare

    fig_dir.mkdir(parents=True, exist_ok=True)
    bags = [read_bag(m.bag) for m in ms.values()]
    labels = [LABELS[k] for k in ms]
    paths = plot_compare(bags, labels, fig_dir)
    runs = [aligned_signals(b) for b in bags]

    styles = {
        "ts-pdc": {"lw": 1.6, "zorder": 3},
        "switched-uio": {"lw": 1.0, "ls": "--"},
        "pid": {"lw": 1.0, "ls": "-."},
    }

    def panel(name, title, ylabel, pick, window=None, ref=False, only=None):
        fig, ax = plt.subplots(figsize=(8, 4), dpi=100)
        ax.set_title(title)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        for key, (t, sig), label in zip(ms, runs, labels):
            if only is not None and key not in only:
                continue
            sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
            v = pick(sig)
            if v is not None:
                ax.plot(t[sel], v[sel], label=label, **styles.get(key, {"lw": 1.0}))
        if ref:
            t, sig = runs[0]
            sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
            ax.plot(t[sel], sig[contract.REFERENCE][sel], "k--", lw=0.8, label="reference")
        if ax.lines:
            ax.legend(loc="best", fontsize="small")
        fig.tight_layout()
        path = fig_dir / name
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)

    def truth(sig):
        return sig.get(contract.TRUTH_ANGLE, sig[contract.ANGLE])

    panel(
        "compare_velocity.png",
        "plate angular velocity (true)",
        "velocity [rad/s]",
        lambda s: s.get(contract.TRUTH_VELOCITY),
    )
    panel(
        "compare_observer_error.png",
        r"velocity estimate error $\hat\omega - \omega$",
        "error [rad/s]",
        lambda s: (
            (s[contract.ESTIMATE_VELOCITY] - s[contract.TRUTH_VELOCITY])
            if contract.TRUTH_VELOCITY in s
            else None
        ),
        only=OWN_OBSERVER,
    )
    dur = min(r[0][-1] for r in runs) if runs else 0.0
    edges = [e["time"] for e in next(iter(ms.values())).edges if not e.get("initial")]
    t_edge = edges[0] if edges else 0.0
    panel(
        "compare_edge_zoom.png",
        f"response to the reference edge at t = {t_edge:g} s (true angle)",
        "angle [rad]",
        truth,
        (t_edge - 0.02, min(t_edge + 0.25, dur)),
        ref=True,
    )
    tp = next((m.perturbation["time"] for m in ms.values() if m.perturbation), None)
    if tp is not None:
        panel(
            "compare_perturbation.png",
            f"step perturbation at t = {tp:g} s (true angle)",
            "angle [rad]",
            truth,
            (tp - 0.02, min(tp + 0.2, dur)),
            ref=True,
        )
    return paths
